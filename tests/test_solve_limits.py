"""Hard limits of a solve and impossible targets: refused or reported, never ground through.

Checked: bad solve controls (``tol``, ``max_iter``, caps) raise InputError naming the control;
the cap on iterations over all continuation stages and the wall-time cap stop a solve (asserted
through iteration counts and messages, never through timings); targets outside a parameter's
domain are refused when they are set; surfaces that fold are detected after a solve.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import shapeparam as sp
from shapeparam.constraints.angle import Angle
from shapeparam.constraints.area import EnclosedArea
from shapeparam.constraints.distance import Distance
from shapeparam.constraints.surface_area import SurfaceArea
from shapeparam.constraints.volume import EnclosedVolume
from shapeparam.core.orientation import FoldCheck
from shapeparam.errors import InputError, SolveError
from shapeparam.geometry import Geometry


def body(subdivisions: int = 1) -> Geometry:
    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    return Geometry(m.vertices * np.array([1.0, 0.6, 0.4]), faces=m.faces, name="ellipsoid")


def volume_model(**kw) -> tuple[sp.ShapeModel, sp.PilotPoint]:
    g = body(1)
    model = sp.ShapeModel(g, sp.Lattice.around(g, shape=(4, 4, 4)), energy="elastic", **kw)
    model.add(EnclosedVolume.of(g), name="vol")
    nose = model.add(sp.PilotPoint(g.nearest((1, 0, 0))), name="nose")
    return model, nose


# ---------------------------------------------------------------------- controls
@pytest.mark.parametrize(
    "control, value, message",
    [
        ("max_iter", -5, "`max_iter` must be a positive integer"),
        ("max_iter", 0, "`max_iter` must be a positive integer"),
        ("max_iter", 2.5, "`max_iter` must be a positive integer"),
        ("max_iter", True, "`max_iter` must be a positive integer"),
        ("tol", float("nan"), "`tol` must be a positive finite number"),
        ("tol", 0.0, "`tol` must be a positive finite number"),
        ("tol", -1e-8, "`tol` must be a positive finite number"),
        ("tol", float("inf"), "`tol` must be a positive finite number"),
        ("tol", "tight", "`tol` must be a positive finite number"),
        ("max_total_iter", 0, "`max_total_iter` must be a positive integer"),
        ("max_time", -1.0, "`max_time` must be a positive number of seconds"),
        ("max_time", float("nan"), "`max_time` must be a positive number of seconds"),
    ],
)
def test_bad_controls_are_refused_by_the_model_and_by_solve(control, value, message):
    g = body(1)
    with pytest.raises(InputError, match=message):
        sp.ShapeModel(g, sp.Lattice.around(g, shape=(3, 3, 3)), **{control: value})
    model, nose = volume_model()
    before = model.points
    with pytest.raises(InputError, match=message):
        model.solve({nose: [1.2, 0.0, 0.0]}, **{control: value})
    assert np.array_equal(model.points, before) and model.result is None


def test_bad_flips_option_is_refused():
    g = body(1)
    with pytest.raises(InputError, match="`flips` must be 'raise' or 'report'"):
        sp.ShapeModel(g, sp.Lattice.around(g, shape=(3, 3, 3)), flips="ignore")


# ---------------------------------------------------------------------- caps
def test_the_total_iteration_cap_holds_over_all_continuation_stages():
    """Before the cap, ``max_iter`` bounded each of up to 24 stages; now the whole solve."""
    model, nose = volume_model()
    before = (model.points, model.D)
    with pytest.raises(SolveError, match="cap of 5 iterations per solve") as info:
        model.solve({nose: [2.5, 0.0, 1.0]}, max_iter=3, max_total_iter=5)
    assert 1 <= len(info.value.history) <= 5
    assert set(info.value.residuals) == {"vol", "nose"}
    assert np.array_equal(model.points, before[0]) and np.array_equal(model.D, before[1])
    # the default cap is 4 × max_iter, and without the cap the same solve converges
    assert model.max_total_iter == 4 * model.max_iter
    res = model.solve({nose: [2.5, 0.0, 1.0]})
    assert res.converged and res.iterations <= model.max_total_iter


def test_the_default_total_cap_follows_an_overridden_max_iter():
    model, nose = volume_model()
    with pytest.raises(SolveError, match="cap of 4 iterations per solve"):
        model.solve({nose: [2.5, 0.0, 1.0]}, max_iter=1)


def test_the_time_cap_stops_a_solve():
    """A limit already over when the first iteration starts: the solve stops there."""
    model, nose = volume_model(max_time=1e-9)
    with pytest.raises(SolveError, match="time limit of 1e-09 s per solve") as info:
        model.solve({nose: [1.5, 0.0, 0.2]})
    assert info.value.history == []
    assert model.solve({nose: [1.5, 0.0, 0.2]}, max_time=600).converged


# ---------------------------------------------------------------------- impossible targets
def foil_params() -> tuple[sp.ShapeModel, dict]:
    foil = sp.airfoil.naca4("0012", n=41)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="elastic")
    iu, il = sp.airfoil.station(foil, 0.4)
    return model, {"area": EnclosedArea.of(foil), "t": Distance(iu, il)}


@pytest.mark.parametrize(
    "which, target, fragment",
    [
        ("area", -0.05, "an area of zero or less"),
        ("area", 0.0, "an area of zero or less"),
        ("t", -0.05, "a distance is positive, and at 0 it has no derivative"),
        ("t", 0.0, "a distance is positive, and at 0 it has no derivative"),
    ],
)
def test_impossible_2d_targets_are_refused_when_set(which, target, fragment):
    model, params = foil_params()
    p = model.add(params[which], name=which)
    before = model.points
    for attempt in (lambda: model.solve({p: target}), lambda: model.set_targets({p: target})):
        with pytest.raises(InputError, match=rf"parameter '{which}'.*impossible.*> 0.*{fragment}"):
            attempt()
    assert np.array_equal(model.points, before)
    model2, params2 = foil_params()
    with pytest.raises(InputError, match="impossible"):
        model2.add(params2[which], name=which, target=target)
    assert which not in model2


@pytest.mark.parametrize(
    "make, target, fragment",
    [
        (lambda g: EnclosedVolume.of(g), -0.24, "a volume of zero or less"),
        (lambda g: EnclosedVolume.of(g), 0.0, "a volume of zero or less"),
        (lambda g: SurfaceArea.of(g), -1.0, "a surface area is positive"),
        (lambda g: Angle((0, 1), (0, 2)), 4.0, "strictly between 0 and pi"),
        (lambda g: Angle((0, 1), (0, 2)), 0.0, "strictly between 0 and pi"),
    ],
)
def test_impossible_3d_targets_are_refused_when_set(make, target, fragment):
    g = body(1)
    model = sp.ShapeModel(g, sp.Lattice.around(g, shape=(3, 3, 3)), energy="elastic")
    p = model.add(make(g), name="p")
    with pytest.raises(InputError, match=f"parameter 'p'.*impossible.*{fragment}"):
        model.solve({p: target})
    assert model.result is None


def test_a_signed_angle_takes_any_target():
    foil = sp.airfoil.naca4("0012", n=41)
    n = foil.n_points
    a = Angle((0, 3), (n - 1, n - 4))
    a.bind(foil)
    assert a.target_domain is None
    assert a.check_target(-4.0).tolist() == [-4.0]


# ---------------------------------------------------------------------- folds
def line_model(flips: str = "raise") -> sp.ShapeModel:
    """A wavy open polyline in a fine lattice (folds are refused unless ``flips="report"``)."""
    x = np.linspace(0.0, 1.0, 11)
    g = Geometry(np.stack([x, 0.05 * np.sin(3 * x)], axis=1), name="line")
    return sp.ShapeModel(g, sp.Lattice.around(g, shape=(12, 4)), flips=flips)


def test_a_solve_that_folds_the_surface_raises_and_leaves_the_model():
    model = line_model()
    g = model.geometry
    p5 = model.add(sp.PilotPoint(5), name="p5")
    model.add(sp.PilotPoint(6), name="p6")  # held where it is
    first = model.solve({p5: [0.55, g.points[5, 1]]})  # a small move: no fold
    assert first.flipped.size == 0
    before = (model.points, model.D)
    with pytest.raises(SolveError, match=r"turned \d+ of 10 segments over \(segments .*4.*5"):
        model.solve({p5: [0.9, g.points[5, 1]]})  # dragged past its held neighbour
    assert np.array_equal(model.points, before[0]) and np.array_equal(model.D, before[1])
    assert model.result is first
    report = line_model("report")
    assert sp.ShapeModel(report.geometry, sp.Lattice.around(report.geometry, 4)).flips == "report"
    q5 = report.add(sp.PilotPoint(5), name="p5")
    report.add(sp.PilotPoint(6), name="p6")
    res = report.solve({q5: [0.9, g.points[5, 1]]})
    assert {4, 5} <= set(res.flipped.tolist())
    # the fold is real: segment 4 points forward, segment 5 backward
    assert res.points[4, 0] < res.points[5, 0] > res.points[6, 0]


def test_fold_check_on_a_closed_surface():
    g = body(2)
    check = FoldCheck.of(g)
    assert check.word == "face" and len(check.pairs) == 3 * len(g.faces) // 2
    assert check.folded(g.points).size == 0
    # a rigid half-turn and a large smooth stretch are not folds
    R = np.array([[-1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]])
    assert check.folded(g.points @ R.T).size == 0
    assert check.folded(g.points * np.array([3.0, 0.5, 1.0])).size == 0
    # one vertex pushed through the body to the other side folds the faces around it
    v = g.nearest((1, 0, 0))
    P = np.array(g.points)
    P[v] = [-0.9, 0.0, 0.0]
    folded = check.folded(P)
    around = np.flatnonzero((g.faces == v).any(axis=1))
    assert folded.size and set(folded.tolist()) <= set(
        np.flatnonzero(np.isin(g.faces, g.faces[around]).any(axis=1)).tolist()
    )

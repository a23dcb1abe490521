"""Geometric constraints: values against independent references, gradients against central
differences through the whole chain x → D → point sets → support points → g."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam import geomcon as gc
from shapeparam.dv import DesignProblem
from shapeparam.errors import InputError
from shapeparam.wing.baseline import straight_wing


def _fd_check(problem: DesignProblem, name: str, x: np.ndarray, h: float = 1e-6) -> float:
    J = problem.constraint_jacobian(x, name)
    fd = np.zeros_like(J)
    for k in range(x.size):
        e = np.zeros(x.size)
        e[k] = h
        gp = problem.constraint_values(x + e, [name])[name]
        gm = problem.constraint_values(x - e, [name])[name]
        fd[:, k] = (gp - gm) / (2 * h)
    scale = max(np.abs(fd).max(), 1e-8)
    return float(np.abs(fd - J).max() / scale)


@pytest.fixture(scope="module")
def foil_problem() -> DesignProblem:
    foil = sp.airfoil.naca4("0012", n=81)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
    model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    model.add(sp.PilotPoint(foil.nearest((0.6, -0.05))), name="bot")
    problem = DesignProblem(model)
    problem.add_parameter_dv("top")
    problem.add_parameter_dv("bot")
    problem.add_local_dv("local", ranges=[(1, 4), (0, 4)], axis=("x", "y"))
    problem.add_point_set("probe", [[0.3, 0.09], [0.5, 0.1]])
    problem.add_constraint("t", gc.Thickness(foil, (0.05, 0), (0.9, 0), n_chord=6))
    problem.add_constraint("tc", gc.ThicknessToChord(foil, (0.05, 0), (0.9, 0), n_chord=4))
    problem.add_constraint("loft", gc.LoftedVolume(foil, (0.05, 0), (0.9, 0), n_chord=6))
    problem.add_constraint("area", gc.EnclosedVolume(foil))
    problem.add_constraint("ler", gc.LeadingEdgeRadius(foil, (0.01, 0), (1, 0)))
    problem.add_constraint("proj", gc.ProjectedArea(foil, (0.3, 1.0)))
    problem.add_constraint("curv", gc.SectionCurvature(foil, np.arange(10, 30)))
    problem.add_constraint(
        "curv-int", gc.SectionCurvature(foil, np.arange(10, 30), aggregate="integral")
    )
    problem.add_constraint("dist", gc.ParameterValue(sp.Distance(3, 70), foil))
    problem.add_constraint(
        "clearance", gc.PointSetDistance(problem.point_set("probe"), problem.point_set("surface"))
    )
    return problem


@pytest.fixture(scope="module")
def wing_problem() -> DesignProblem:
    wing = straight_wing("0012", semispan=2.0, n_span=9, n_chord=40)
    model = sp.ShapeModel(wing, sp.Lattice.around(wing, shape=(4, 4, 3)), energy="laplacian")
    model.add(sp.PilotPoint(wing.nearest((0.3, 1.0, 0.06)), components="z"), name="top")
    model.add(sp.PilotPoint(wing.nearest((0.0, 2.0, 0.0))), name="tip-le")
    problem = DesignProblem(model)
    problem.add_parameter_dv("top")
    problem.add_parameter_dv("tip-le")
    problem.add_local_dv("local", ranges=[(1, 3), None, (2, 3)], axis="z")
    le, te = [[0.02, 0.1, 0], [0.02, 1.9, 0]], [[0.9, 0.1, 0], [0.9, 1.9, 0]]
    problem.add_constraint("t", gc.Thickness(wing, le, te, n_chord=5, n_span=3))
    problem.add_constraint("tc", gc.ThicknessToChord(wing, le, te, n_chord=3, n_span=2))
    problem.add_constraint("loft", gc.LoftedVolume(wing, le, te, n_chord=5, n_span=3))
    problem.add_constraint("volume", gc.EnclosedVolume(wing))
    problem.add_constraint(
        "ler",
        gc.LeadingEdgeRadius(
            wing, [[0.01, 0.1, 0], [0.01, 1.9, 0]], [[1, 0.1, 0], [1, 1.9, 0]], n_span=3
        ),
    )
    problem.add_constraint("planform", gc.ProjectedArea(wing, (0, 0.2, 1)))
    problem.add_constraint("frontal", gc.ProjectedArea(wing, (1, 0, 0)))
    problem.add_constraint(
        "curv",
        gc.SectionCurvature(wing, wing.sections["station-4"], closed=True, aggregate="integral"),
    )
    return problem


NAMES_2D = ["t", "tc", "loft", "area", "ler", "proj", "curv", "curv-int", "dist", "clearance"]
NAMES_3D = ["t", "tc", "loft", "volume", "ler", "planform", "frontal", "curv"]


@pytest.mark.parametrize("name", NAMES_2D)
def test_gradients_2d_match_central_differences(foil_problem, name):
    rng = np.random.default_rng(1)
    x = foil_problem.dv.x0 + 0.004 * rng.standard_normal(foil_problem.dv.size)
    assert _fd_check(foil_problem, name, x) < 1e-6


@pytest.mark.parametrize("name", NAMES_3D)
def test_gradients_3d_match_central_differences(wing_problem, name):
    rng = np.random.default_rng(2)
    x = wing_problem.dv.x0 + 0.004 * rng.standard_normal(wing_problem.dv.size)
    assert _fd_check(wing_problem, name, x) < 1e-6


@pytest.mark.parametrize("name", ["t", "loft", "volume"])
def test_jvp_and_vjp_agree_with_the_jacobian(wing_problem, name):
    rng = np.random.default_rng(3)
    x = wing_problem.dv.x0 + 0.003 * rng.standard_normal(wing_problem.dv.size)
    J = wing_problem.constraint_jacobian(x, name)
    dx = rng.standard_normal(x.size)
    w = rng.standard_normal(J.shape[0])
    np.testing.assert_allclose(wing_problem.constraint_jvp(dx, x, name), J @ dx, atol=1e-12)
    np.testing.assert_allclose(wing_problem.constraint_vjp(w, x, name), J.T @ w, atol=1e-12)


def test_baseline_values_match_independent_references():
    """Thickness of a NACA 0012 against its closed-form half-thickness; planform and frontal
    area against chord × span and trimesh; enclosed volume against trimesh; curvature of a
    circle; leading-edge radius against the NACA formula 1.1019 t²."""
    foil = sp.airfoil.naca4("0012", n=401)
    x = np.array([0.1, 0.3, 0.5, 0.7])
    yt = (
        5
        * 0.12
        * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1015 * x**4)
    )
    t = gc.Thickness(foil, (0.1, 0), (0.7, 0), n_chord=4, scaled=False)
    P0 = np.asarray(t.sources[0][1] @ foil.points)
    np.testing.assert_allclose(t.raw_value(P0), 2 * yt, rtol=2e-4)

    ler = gc.LeadingEdgeRadius(foil, (0.002, 0), (1, 0), scaled=False)
    r = ler.raw_value(np.asarray(ler.sources[0][1] @ foil.points))[0]
    assert r == pytest.approx(1.1019 * 0.12**2, rel=0.15)  # three-point circle, fine mesh

    wing = straight_wing("0012", semispan=2.0, n_span=5, n_chord=60)
    mesh = wing.to_trimesh()
    vol = gc.EnclosedVolume(wing, scaled=False)
    assert vol.raw_value(wing.points)[0] == pytest.approx(abs(mesh.volume), rel=1e-12)
    plan = gc.ProjectedArea(wing, (0, 0, 1))
    assert plan.raw_value(wing.points)[0] == pytest.approx(
        2.0 * np.ptp(wing.points[:, 0]), rel=1e-12
    )

    theta = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    circle = sp.Geometry(np.c_[3 * np.cos(theta), 3 * np.sin(theta)], closed=True)
    curv = gc.SectionCurvature(circle, np.arange(200), closed=True)
    np.testing.assert_allclose(curv.raw_value(circle.points), 1 / 3, rtol=1e-12)
    area = gc.EnclosedVolume(circle, scaled=False)
    assert area.raw_value(circle.points)[0] == pytest.approx(
        0.5 * 200 * 9 * np.sin(2 * np.pi / 200), rel=1e-12
    )


def test_lofted_volume_of_a_box_is_exact():
    """Stations inside a rectangular box: the loft spans exactly the box between them."""
    box = sp.Geometry(
        np.array(
            [
                [0, 0, 0],
                [1, 0, 0],
                [1, 1, 0],
                [0, 1, 0],
                [0, 0, 0.2],
                [1, 0, 0.2],
                [1, 1, 0.2],
                [0, 1, 0.2],
            ],
            dtype=float,
        )
        * [2, 3, 1]
        - [0, 0, 0.1],
        faces=[
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ],
    )
    loft = gc.LoftedVolume(
        box,
        [[0.5, 0.5, 0], [0.5, 2.5, 0]],
        [[1.5, 0.5, 0], [1.5, 2.5, 0]],
        n_chord=3,
        n_span=4,
        scaled=False,
    )
    P0 = np.asarray(loft.sources[0][1] @ box.points)
    assert loft.raw_value(P0)[0] == pytest.approx(1.0 * 2.0 * 0.2, rel=1e-12)


def test_a_station_that_misses_the_surface_is_named():
    foil = sp.airfoil.naca4("0012", n=81)
    with pytest.raises(InputError, match="station 0 at"):
        gc.Thickness(foil, (-0.5, 0), (0.9, 0), n_chord=3)
    with pytest.raises(InputError, match="n_span"):
        gc.Thickness(
            straight_wing(n_span=3, n_chord=20), [[0.1, 1, 0]], [[0.9, 1, 0]], n_chord=3, n_span=2
        )
    with pytest.raises(InputError, match="direction"):
        gc.Thickness(foil, (0.1, 0), (0.9, 0), n_chord=3, direction=(0, 0))


def test_constraint_names_and_point_sets_are_checked(foil_problem):
    foil = foil_problem.model.geometry
    with pytest.raises(InputError, match="'t' already exists"):
        foil_problem.add_constraint("t", gc.EnclosedVolume(foil))
    with pytest.raises(InputError, match="unknown point set 'nope'"):
        foil_problem.add_constraint("x", gc.EnclosedVolume(foil, source="nope"))
    with pytest.raises(InputError, match="unknown constraint 'zzz'"):
        foil_problem.constraint_jacobian(None, "zzz")


def test_held_and_reported_constraints_on_one_case():
    """The wing case holds its volume through the (nonlinear) parameterization; a thickness grid
    and a second volume measure are reported to the optimizer on the same case."""
    from pathlib import Path

    from shapeparam.case import load_case

    case = load_case(Path(__file__).resolve().parents[1] / "examples" / "cases" / "wing.toml")
    problem = DesignProblem.from_case(case)
    wing = case.model.geometry
    lo, hi = wing.points.min(0), wing.points.max(0)
    span = [lo[1] + 0.1 * (hi[1] - lo[1]), lo[1] + 0.9 * (hi[1] - lo[1])]
    le = [[lo[0] + 0.05, s, 0.0] for s in span]
    te = [[lo[0] + 0.8 * (hi[0] - lo[0]), s, 0.0] for s in span]
    problem.add_constraint("t", gc.Thickness(wing, le, te, n_chord=3, n_span=2), lower=0.9)
    problem.add_constraint("volume", gc.EnclosedVolume(wing))
    x = problem.dv.from_dict({"tip.tz": 0.15, "tip.ry": 0.04})
    held = [p for p in case.model.parameters if p.kind == "volume"]
    assert held, "the wing case holds its volume"
    vol = problem.constraint_values(x, ["volume"])["volume"][0]
    assert vol == pytest.approx(1.0, abs=1e-8)  # held by the solve, seen by the optimizer
    assert np.abs(problem.constraint_jacobian(x, "volume")).max() < 1e-6
    assert _fd_check(problem, "t", x) < 1e-5


def test_bad_constraint_bounds_name_the_constraint():
    foil = sp.airfoil.naca4("0012", n=41)
    problem = DesignProblem(sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4))))
    with pytest.raises(InputError, match="constraint 't': `lower` needs 3 values, got 2"):
        problem.add_constraint(
            "t", gc.Thickness(foil, (0.1, 0), (0.8, 0), n_chord=3), lower=[1.0, 1.0]
        )
    with pytest.raises(InputError, match="constraint 'a': lower 2.0 > upper 1.0"):
        problem.add_constraint("a", gc.EnclosedVolume(foil), lower=2.0, upper=1.0)
    assert problem.constraints == {}


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_random_station_grids_have_exact_gradients(seed):
    """Random reference lines, station counts, projection tilts and design points on a wing:
    thickness, t/c and lofted volume against central differences."""
    rng = np.random.default_rng(seed)
    problem = _random_wing_problem(rng)
    wing = problem.model.geometry
    y0, y1 = np.sort(rng.uniform(0.15, 1.85, 2))
    if y1 - y0 < 0.2:
        y1 = y0 + 0.2
    x0, x1 = rng.uniform(0.05, 0.2), rng.uniform(0.6, 0.85)
    le, te = [[x0, y0, 0.0], [x0, y1, 0.0]], [[x1, y0, 0.0], [x1, y1, 0.0]]
    tilt = (rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), 1.0)
    nc, ns = int(rng.integers(2, 5)), int(rng.integers(2, 4))
    for name, con in [
        ("t", gc.Thickness(wing, le, te, n_chord=nc, n_span=ns, direction=tilt)),
        ("tc", gc.ThicknessToChord(wing, le, te, n_chord=nc, n_span=ns, direction=tilt)),
        ("loft", gc.LoftedVolume(wing, le, te, n_chord=nc, n_span=ns, direction=tilt)),
    ]:
        problem.add_constraint(name, con)
    x = problem.dv.x0 + 0.003 * rng.standard_normal(problem.dv.size)
    for name in ("t", "tc", "loft"):
        assert _fd_check(problem, name, x) < 1e-6


def _random_wing_problem(rng: np.random.Generator) -> DesignProblem:
    wing = _WING
    model = sp.ShapeModel(wing, sp.Lattice.around(wing, shape=(4, 4, 3)), energy="laplacian")
    verts = rng.choice(wing.n_points, size=2, replace=False)
    for i, v in enumerate(verts):
        model.add(sp.PilotPoint(int(v)), name=f"p{i}")
    problem = DesignProblem(model)
    for i in range(2):
        problem.add_parameter_dv(f"p{i}")
    problem.add_local_dv("local", ranges=[(1, 3), (1, 3), (2, 3)], axis="z")
    return problem


_WING = straight_wing("0012", semispan=2.0, n_span=7, n_chord=30)

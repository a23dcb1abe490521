"""Design vectors, point sets and local design variables: exact derivatives (central
differences, forward against reverse), stateless evaluation, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.case import load_case
from shapeparam.core.design import Design, LinearMap
from shapeparam.dv import DesignProblem
from shapeparam.errors import EmbeddingError, InputError

CASES = Path(__file__).resolve().parents[1] / "examples" / "cases"


def _foil_problem(**options) -> DesignProblem:
    foil = sp.airfoil.naca4("0012", n=61)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
    model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    model.add(sp.PilotPoint(foil.nearest((0.0, 0.0))), name="le")
    problem = DesignProblem(model, **options)
    problem.add_parameter_dv("top", lower=0.0, upper=0.2, scale=10.0)
    problem.add_parameter_dv("le", lower=-0.1, upper=0.1)
    return problem


def _fd_points(problem, x, of, h=1e-6):
    cols = []
    for k in range(x.size):
        e = np.zeros(x.size)
        e[k] = h
        cols.append((problem.points(x + e, of) - problem.points(x - e, of)).ravel() / (2 * h))
    return np.stack(cols, axis=1)


def test_flat_arrays_and_dictionaries():
    problem = _foil_problem()
    dv = problem.dv
    assert dv.names == ["top", "le"]
    assert dv.labels() == ["top.y", "le.x", "le.y"]
    np.testing.assert_array_equal(dv.lower, [0.0, -0.1, -0.1])
    np.testing.assert_array_equal(dv.upper, [0.2, 0.1, 0.1])
    np.testing.assert_array_equal(dv.scale, [10.0, 1.0, 1.0])
    model = problem.model
    np.testing.assert_array_equal(
        dv.x0, np.concatenate([model.targets["top"], model.targets["le"]])
    )
    x = dv.from_dict({"top": 0.08})
    assert dv.to_dict(x)["top"][0] == 0.08
    T = problem.set_x(x)
    assert T[model["top"].vertices[0], 1] == pytest.approx(0.08, abs=1e-12)
    np.testing.assert_array_equal(problem.x, x)


def test_point_sets_jacobian_jvp_vjp_are_exact():
    problem = _foil_problem()
    problem.add_local_dv("local", ranges=[(2, 4), (0, 4)], axis=("x", "y"))
    rng = np.random.default_rng(0)
    problem.add_point_set("probe", np.c_[rng.uniform(0.1, 0.9, 20), rng.uniform(-0.05, 0.05, 20)])
    x = problem.dv.x0 + 0.01 * rng.standard_normal(problem.dv.size)
    for of in ("surface", "probe"):
        J = problem.jacobian(x, of)
        np.testing.assert_allclose(J, _fd_points(problem, x, of), atol=1e-8)
        G = rng.standard_normal(problem.points(x, of).shape)
        dx = rng.standard_normal(x.size)
        np.testing.assert_allclose(problem.vjp(G, x, of), J.T @ G.ravel(), atol=1e-12)
        np.testing.assert_allclose(problem.jvp(dx, x, of).ravel(), J @ dx, atol=1e-12)
        Js = problem.jacobian(x, of, sparse=True)
        np.testing.assert_allclose(Js.toarray(), J, atol=1e-13)
        assert Js.nnz < J.size  # 'top' moves y only: its x rows are not stored


def test_local_design_variables_move_exactly_their_controls():
    foil = sp.airfoil.naca4("0012", n=61)
    lat = sp.Lattice.around(foil, shape=(6, 4))
    model = sp.ShapeModel(foil, lat, energy="laplacian")
    problem = DesignProblem(model)
    var = problem.add_local_dv(
        "lower-row", ranges=[None, (0, 1)], axis="y", lower=-0.05, upper=0.05
    )
    assert var.size == 6 and var.labels[0] == "lower-row.c0.y"
    x = np.full(6, 0.01)
    D = problem.evaluate(x).D
    expected = np.zeros((lat.n_control, 2))
    expected[np.arange(0, lat.n_control, 4), 1] = 0.01
    np.testing.assert_array_equal(D, expected)
    np.testing.assert_allclose(problem.points(x), lat.deform(foil.points, expected), atol=1e-14)
    p2 = DesignProblem(sp.ShapeModel(foil, lat))
    region = p2.add_local_dv("front", region=([-1, -1], [0.3, 1]), axis=("x", "y"))
    cp = lat.control_points
    assert region.size == 2 * int((cp[:, 0] <= 0.3).sum())
    with pytest.raises(InputError, match="no control point"):
        p2.add_local_dv("none", region=([5, 5], [6, 6]))
    with pytest.raises(InputError, match="axis"):
        p2.add_local_dv("bad-axis", axis="z")
    with pytest.raises(InputError, match="outside 0..23"):
        p2.add_local_dv("bad-index", indices=[3, 24])


def test_evaluation_is_stateless_for_a_nonlinear_case():
    """The wing case (volume held: nonlinear; a Design drives the tip section): answers at x
    do not depend on which x came before."""
    case = load_case(CASES / "wing.toml")
    problem = DesignProblem.from_case(case)
    assert {"tip.tz", "tip.ry"} <= set(problem.dv.names)
    xa = problem.dv.from_dict({"tip.tz": 0.2, "tip.ry": 0.03})
    xb = problem.dv.from_dict({"tip.tz": -0.1, "tip.ry": -0.02})
    Ta = problem.points(xa)
    Ja = problem.jacobian(xa)
    problem.points(xb)
    problem.jacobian(xb)
    np.testing.assert_allclose(problem.points(xa), Ta, atol=1e-10)
    np.testing.assert_allclose(problem.jacobian(xa), Ja, atol=1e-8)
    fd = _fd_points(problem, xa, "surface", h=1e-6)
    np.testing.assert_allclose(Ja, fd, atol=1e-6 * np.abs(fd).max())


def test_design_variables_of_a_design_layer():
    foil = sp.airfoil.naca4("0012", n=61)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
    up, lo = sp.airfoil.station(foil, 0.3)
    model.add(sp.PilotPoint(up, components="y"), name="up")
    model.add(sp.PilotPoint(lo, components="y"), name="lo")
    y0 = foil.points[[up, lo], 1]
    design = Design(model)
    design.add(LinearMap(["t"], [("up", 1), ("lo", 1)], [[0.5], [-0.5]], offset=y0))
    problem = DesignProblem(model, design)
    problem.add_design_dv("t", lower=-0.05, upper=0.05)
    with pytest.raises(InputError, match="driven by the design maps"):
        problem.add_parameter_dv("up")
    T = problem.points([0.02])
    np.testing.assert_allclose(T[[up, lo], 1], y0 + [0.01, -0.01], atol=1e-12)
    J = problem.jacobian([0.02])
    np.testing.assert_allclose(J, _fd_points(problem, np.array([0.02]), "surface"), atol=1e-8)


def test_bad_input_is_refused_and_leaves_the_model_unchanged():
    problem = _foil_problem()
    model = problem.model
    x = problem.dv.from_dict({"top": 0.09})
    problem.set_x(x)
    before = model.points
    for bad, match in [
        (np.zeros(2), "must have 3 entries"),
        ([0.08, np.nan, 0.0], "'le.x' is nan"),
        ([0.5, 0.0, 0.0], r"'top.y' = 0.5 is outside its bounds \[0.0, 0.2\]"),
    ]:
        with pytest.raises(InputError, match=match):
            problem.evaluate(bad)
        np.testing.assert_array_equal(model.points, before)
    with pytest.raises(InputError, match="unknown design variable 'tip'"):
        problem.dv.from_dict({"tip": 1.0})
    with pytest.raises(InputError, match="no parameter named 'nope'"):
        _foil_problem().add_parameter_dv("nope")
    with pytest.raises(InputError, match="'top' is already a design variable"):
        problem_b = _foil_problem()
        problem_b.add_parameter_dv("top", dv_name="top2")
    with pytest.raises(InputError, match="point set 'late' added after a solve"):
        problem.add_point_set("late", [[0.5, 0.0]])
    fresh = _foil_problem()
    fresh.add_point_set("probe", [[0.5, 0.0]])
    with pytest.raises(InputError, match="point set named 'probe' already exists"):
        fresh.add_point_set("probe", [[0.4, 0.0]])
    with pytest.raises(EmbeddingError, match="point set 'far'"):
        fresh.add_point_set("far", [[5.0, 0.0]])
    late = _foil_problem()
    late.model.add(sp.PilotPoint(5, components="y"), name="late-param")
    with pytest.raises(InputError, match="parameters changed after the design problem was made"):
        late.evaluate()
    with pytest.raises(InputError, match="parameters changed"):
        late.add_parameter_dv("late-param")
    clip = _foil_problem(bounds="clip")
    T = clip.points([0.5, 0.0, 0.0])
    assert T[clip.model["top"].vertices[0], 1] == pytest.approx(0.2, abs=1e-12)


def test_outside_points_follow_the_lattice_policy():
    foil = sp.airfoil.naca4("0012", n=61)
    lat = sp.Lattice.around(foil, shape=(6, 4), outside="ignore")
    model = sp.ShapeModel(foil, lat, energy="laplacian")
    model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    problem = DesignProblem(model)
    problem.add_parameter_dv("top")
    problem.add_point_set("mixed", [[5.0, 5.0], [0.4, 0.0]])
    P = problem.points([0.1], of="mixed")
    np.testing.assert_array_equal(P[0], [5.0, 5.0])
    assert P[1, 1] != 0.0


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n_dv=st.integers(1, 4))
def test_random_problems_vjp_is_the_transpose_of_jvp(seed, n_dv):
    """Random pilot-point design variables on a random lattice: ⟨vjp(G), dx⟩ = ⟨G, jvp(dx)⟩
    and the jacobian equals central differences."""
    rng = np.random.default_rng(seed)
    foil = sp.airfoil.naca4("0012", n=41)
    shape = (int(rng.integers(4, 8)), int(rng.integers(3, 6)))
    model = sp.ShapeModel(
        foil,
        sp.Lattice.around(foil, shape=shape),
        energy=str(rng.choice(["laplacian", "elastic", "least-squares"])),
    )
    verts = rng.choice(foil.n_points, size=n_dv, replace=False)
    for i, v in enumerate(verts):
        model.add(sp.PilotPoint(int(v)), name=f"p{i}")
    problem = DesignProblem(model)
    for i in range(n_dv):
        problem.add_parameter_dv(f"p{i}")
    x = problem.dv.x0 + 0.01 * rng.standard_normal(problem.dv.size)
    G = rng.standard_normal((foil.n_points, 2))
    dx = rng.standard_normal(x.size)
    lhs = problem.vjp(G, x) @ dx
    rhs = np.sum(G * problem.jvp(dx, x))
    assert lhs == pytest.approx(rhs, rel=1e-10, abs=1e-12)
    np.testing.assert_allclose(problem.jacobian(x), _fd_points(problem, x, "surface"), atol=1e-7)


def test_batches_in_any_order_and_across_processes():
    """A problem pickles (without its caches) and answers a batch the same whether it runs in
    order, reversed, or in worker processes."""
    import pickle

    from shapeparam.dv.parallel import evaluate_many

    problem = _foil_problem()
    rng = np.random.default_rng(5)
    xs = [problem.dv.x0 + [0.01 * k, 0.002 * rng.standard_normal(), 0.0] for k in range(4)]
    serial = evaluate_many(problem, xs, executor="serial")
    reverse = evaluate_many(problem, xs[::-1], executor="serial")[::-1]
    clone = pickle.loads(pickle.dumps(problem))
    pooled = evaluate_many(clone, xs, max_workers=2)
    for a, b, c, x in zip(serial, reverse, pooled, xs):
        np.testing.assert_array_equal(a["surface"], b["surface"])
        np.testing.assert_allclose(c["surface"], a["surface"], atol=1e-14)
        np.testing.assert_array_equal(a["surface"], problem.points(x))
    with pytest.raises(InputError, match="must have 3 entries"):
        evaluate_many(problem, [np.zeros(2)], executor="serial")

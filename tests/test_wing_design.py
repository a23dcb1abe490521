"""Derived design variables (core/design.py): chain rule, graph rules, sensitivities."""

from __future__ import annotations

import numpy as np
import pytest

import shapeparam as sp
from shapeparam.core.design import Design, DesignMap, LinearMap
from shapeparam.errors import InputError


class Square(DesignMap):
    """y = (a², a·b) — a small nonlinear map."""

    inputs = ("a", "b")
    outputs = (("u", 1), ("v", 1))

    def defaults(self):
        return {"a": 0.1, "b": -0.2}

    def evaluate(self, x):
        return np.array([x[0] ** 2, x[0] * x[1]])

    def jacobian(self, x):
        return np.array([[2 * x[0], 0.0], [x[1], x[0]]])


@pytest.fixture
def setup():
    foil = sp.airfoil.naca4("0012", n=61)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(7, 4)), energy="laplacian")
    up, lo = sp.airfoil.station(foil, 0.4)
    model.add(sp.PilotPoint(up, components="y"), name="up")
    model.add(sp.PilotPoint(lo, components="y"), name="lo")
    model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    model.add(sp.PilotPoint(foil.nearest((1, 0))), name="te")
    y0 = foil.points[[up, lo], 1]
    design = Design(model)
    design.add(Square())
    design.add(LinearMap(["u", "v"], [("up", 1), ("lo", 1)], [[1.0, 0.5], [-1.0, 2.0]], offset=y0))
    return design, y0


def _solve_points(design, values):
    return design.solve(values).points.copy()


def test_free_variables_and_defaults(setup):
    design, _ = setup
    assert design.variables == ["a", "b"]
    assert design.values == {"a": 0.1, "b": -0.2}
    assert design.driven() == ["up", "lo"]


def test_targets_compose_the_maps(setup):
    design, y0 = setup
    t = design.targets({"a": 0.2, "b": 0.3})
    u, v = 0.04, 0.06
    np.testing.assert_allclose(t["up"], [y0[0] + u + 0.5 * v])
    np.testing.assert_allclose(t["lo"], [y0[1] - u + 2.0 * v])


def test_jacobian_is_the_chain_rule_and_matches_finite_differences(setup):
    design, _ = setup
    x = {"a": 0.2, "b": 0.3}
    J = design.jacobian(values=x)
    assert J.shape == (design.model.n_values, 2)
    h = 1e-6
    for i, name in enumerate(design.variables):
        xp, xm = dict(x), dict(x)
        xp[name] += h
        xm[name] -= h
        Xp = np.concatenate(
            [design.quantities(xp).get(n, design.model.targets[n]) for n in design.model.names]
        )
        Xm = np.concatenate(
            [design.quantities(xm).get(n, design.model.targets[n]) for n in design.model.names]
        )
        np.testing.assert_allclose(J[:, i], (Xp - Xm) / (2 * h), atol=1e-8)
    # undriven parameters have zero rows
    sl = design.model.slices()
    assert not J[sl["le"]].any() and not J[sl["te"]].any()


def test_surface_sensitivities_equal_finite_differences(setup):
    design, _ = setup
    x = {"a": 0.2, "b": 0.3}
    design.solve(x)
    S = design.sensitivities()
    h = 1e-6
    for i, name in enumerate(design.variables):
        xp, xm = dict(x), dict(x)
        xp[name] += h
        xm[name] -= h
        fd = (_solve_points(design, xp) - _solve_points(design, xm)).reshape(-1) / (2 * h)
        np.testing.assert_allclose(S[:, i], fd, atol=1e-7)
    design.solve(x)
    # the documented identity dT/dθ = dT/dX · dX/dθ
    np.testing.assert_allclose(S, design.model.sensitivities() @ design.jacobian(), atol=1e-12)
    rows = design.sensitivities(["b"], vertices=[3, 7])
    np.testing.assert_allclose(rows[:, 0], S.reshape(-1, 2, 2)[[3, 7], :, 1].reshape(-1))


def test_vjp_is_the_transpose_product(setup):
    design, _ = setup
    design.solve({"a": -0.1, "b": 0.25})
    G = np.random.default_rng(0).normal(size=design.model.points.shape)
    np.testing.assert_allclose(design.vjp(G), design.sensitivities().T @ G.reshape(-1), atol=1e-12)


def test_graph_rules(setup):
    design, _ = setup
    with pytest.raises(InputError, match="written by two maps"):
        design.add(LinearMap(["a"], [("u", 1)], [[1.0]]))
    with pytest.raises(InputError, match="cycle"):
        design.add(LinearMap(["u"], [("a", 1)], [[1.0]]))
    with pytest.raises(InputError, match="not a parameter"):
        design.add(LinearMap(["a"], [("w", 2)], [[1.0], [1.0]]))
    with pytest.raises(InputError, match="has 1 values"):
        design.add(LinearMap(["a"], [("le", 1)], [[1.0]]))
    with pytest.raises(InputError, match="derived"):
        design.solve({"u": 1.0})
    with pytest.raises(InputError, match="unknown design variable"):
        design.solve({"zz": 1.0})


def test_an_output_can_take_over_a_free_variable():
    foil = sp.airfoil.naca4("0012", n=31)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(5, 4)))
    model.add(sp.PilotPoint(3, components="y"), name="p")
    design = Design(model)
    design.add(LinearMap(["s"], [("p", 1)], [[1.0]]))
    assert design.variables == ["s"]
    design.add(LinearMap(["t"], [("s", 1)], [[2.0]]))  # s becomes derived from t
    assert design.variables == ["t"]
    np.testing.assert_allclose(design.targets({"t": 0.25})["p"], [0.5])


def test_failed_solve_keeps_the_values(setup):
    design, _ = setup
    before = design.values
    with pytest.raises(InputError):
        design.solve({"a": float("nan")})
    assert design.values == before

"""Exact sensitivities at converged nonlinear solutions (implicit-function theorem).

``model.sensitivities()`` and ``model.vjp()`` are compared with central finite differences of
re-solves (each re-solve converged to 1e-13; Richardson-extrapolated where the solution curves
strongly): they must agree to 1e-6 relative, column by column,
on airfoil (area, angle, distance) and closed-body (volume, surface area, collinearity) problems,
with the dense and the sparse factorization.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import shapeparam as sp
from shapeparam.constraints.angle import Angle
from shapeparam.constraints.area import EnclosedArea
from shapeparam.constraints.collinear import Collinearity
from shapeparam.constraints.distance import Distance
from shapeparam.constraints.surface_area import SurfaceArea
from shapeparam.constraints.volume import EnclosedVolume
from shapeparam.geometry import Geometry


def fd_sensitivities(
    model: sp.ShapeModel,
    h: float = 1e-6,
    *,
    richardson: bool = False,
    columns: list[int] | None = None,
) -> np.ndarray:
    """dT/dX by central differences of full re-solves, ``(n d, m)`` (or the given columns).

    With ``richardson``, ``(4 D(h/2) − D(h)) / 3`` cancels the ``h²`` term of the central
    difference ``D(h)``: some solutions curve strongly with their targets (a chain's offsets
    near zero).
    """
    base = model.targets
    where = [(name, k) for name, s in model.slices().items() for k in range(s.stop - s.start)]
    if columns is not None:
        where = [where[c] for c in columns]

    def central(name: str, k: int, step: float) -> np.ndarray:
        pts = []
        for sign in (1, -1):
            t = dict(base)
            t[name] = base[name].copy()
            t[name][k] += sign * step
            pts.append(model.solve(t).points)
        return (pts[0] - pts[1]).reshape(-1) / (2 * step)

    cols = []
    for name, k in where:
        d = central(name, k, h)
        cols.append((4 * central(name, k, h / 2) - d) / 3 if richardson else d)
    model.solve(base)
    return np.stack(cols, axis=1)


def assert_columns_close(S: np.ndarray, ref: np.ndarray, labels: list[str], rtol: float) -> None:
    for c, label in enumerate(labels):
        scale = max(np.abs(ref[:, c]).max(), 1e-12)
        err = np.abs(S[:, c] - ref[:, c]).max() / scale
        assert err <= rtol, f"{label}: relative error {err:.2e}"


def airfoil_model(solver: str = "auto") -> sp.ShapeModel:
    foil = sp.airfoil.naca4("0012", n=81)
    model = sp.ShapeModel(
        foil, sp.Lattice.around(foil, shape=(8, 4)), energy="elastic", solver=solver, tol=1e-13
    )
    n = foil.n_points
    model.add(EnclosedArea.of(foil), name="area")
    model.add(Angle((0, 3), (n - 1, n - 4)), name="wedge")
    model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    iu, il = sp.airfoil.station(foil, 0.3)
    model.add(Distance(iu, il), name="t30")
    ju, _ = sp.airfoil.station(foil, 0.6)
    up = model.add(sp.PilotPoint(ju, components="y"), name="up")
    model.solve({up: foil.points[ju, 1] + 0.03, "t30": 0.14, "area": 0.09})
    return model


def body_model(solver: str = "auto") -> sp.ShapeModel:
    m = trimesh.creation.icosphere(subdivisions=1)
    g = Geometry(m.vertices * np.array([1.0, 0.6, 0.4]), faces=m.faces)
    model = sp.ShapeModel(
        g, sp.Lattice.around(g, shape=(4, 4, 4)), energy="elastic", solver=solver, tol=1e-13
    )
    vol = model.add(EnclosedVolume.of(g), name="vol")
    model.add(SurfaceArea(g.faces[:6]), name="patch")
    nose = model.add(sp.PilotPoint(g.nearest((1, 0, 0))), name="nose")
    model.add(sp.PilotPoint(g.nearest((-1, 0, 0))), name="tail")
    model.solve({nose: [1.3, 0.1, 0.2], vol: 1.05 * model.targets["vol"]})
    return model


@pytest.mark.parametrize("solver", ["dense", "sparse"])
def test_airfoil_sensitivities_match_finite_differences_of_re_solves(solver):
    model = airfoil_model(solver)
    S = model.sensitivities()
    assert S.shape == (model.points.size, model.n_values)
    assert_columns_close(S, fd_sensitivities(model), model.labels(), 1e-6)


@pytest.mark.parametrize("solver", ["dense", "sparse"])
def test_body_sensitivities_match_finite_differences_of_re_solves(solver):
    model = body_model(solver)
    assert_columns_close(model.sensitivities(), fd_sensitivities(model), model.labels(), 1e-6)


def test_collinearity_sensitivities():
    foil = sp.airfoil.naca4("0012", n=61)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(8, 4)), energy="elastic", tol=1e-13)
    model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    model.add(sp.PilotPoint(0), name="te")
    chain = foil.sections["upper"][8:14]
    model.add(Collinearity(chain), name="flat", target=0.0)
    model.solve()
    assert np.abs(model.values()["flat"]).max() <= 1e-12
    # the solution curves strongly with the offsets: a smaller step for the reference
    assert_columns_close(
        model.sensitivities(), fd_sensitivities(model, 2e-6, richardson=True), model.labels(), 1e-6
    )


def test_vjp_and_selected_columns_and_rows_agree_with_the_full_matrix():
    model = airfoil_model()
    S = model.sensitivities()
    rng = np.random.default_rng(0)
    G = rng.normal(size=model.points.shape)
    assert np.allclose(model.vjp(G), S.T @ G.reshape(-1), rtol=1e-12, atol=1e-12)
    cols = model.slices()["wedge"]
    assert np.allclose(
        model.vjp(G, params=["wedge"]), S[:, cols].T @ G.reshape(-1), rtol=1e-12, atol=1e-12
    )
    rows = np.array([3, 17])
    sub = model.sensitivities(["area", "t30"], vertices=rows)
    d = model.geometry.dim
    idx = (rows[:, None] * d + np.arange(d)).reshape(-1)
    sl = model.slices()
    keep = np.r_[
        np.arange(sl["area"].start, sl["area"].stop), np.arange(sl["t30"].start, sl["t30"].stop)
    ]
    assert np.allclose(sub, S[np.ix_(idx, keep)], rtol=1e-12, atol=1e-14)


def test_sensitivities_keep_the_constraints_to_first_order():
    """dF/dX = I at the solution: moving one target moves that value only (chain rule)."""
    model = body_model()
    stacked = model.stacked()
    JT = stacked.jacobian.toarray()  # dF/dT on the vertices read
    d = model.geometry.dim
    rows = (stacked.vertices[:, None] * d + np.arange(d)).reshape(-1)
    dFdX = JT @ model.sensitivities()[rows]
    assert np.allclose(dFdX, np.eye(model.n_values), atol=1e-9)


def test_gain_is_refreshed_after_each_solve():
    model = airfoil_model()
    g1 = model.gain().copy()
    model.solve({"up": model.targets["up"] + 0.02})
    g2 = model.gain()
    assert np.abs(g1 - g2).max() > 1e-6  # nonlinear: the derivative moved with the shape
    cols = [0, 1, 4]  # area, wedge, t30
    assert_columns_close(
        model.sensitivities()[:, cols],
        fd_sensitivities(model, columns=cols),
        [model.labels()[c] for c in cols],
        1e-6,
    )

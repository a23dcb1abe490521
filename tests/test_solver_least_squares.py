"""Both factorizations give the same least-squares best fit; nonsense is reported, not returned.

The fit is checked against an independent reference: the lexicographic least-squares problem
solved directly with a pseudo-inverse and a null-space projection in dense linear algebra.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sps
from hypothesis import example, given
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.core.solver import DenseNullSpace, SparseKKT
from shapeparam.errors import SolveError


def reference_step(K: np.ndarray, J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``argmin ΔᵀKΔ`` over the least-squares fits of ``JΔ = r`` (K positive definite)."""
    dp = sla.pinv(J, rtol=1e-10) @ r
    Z = sla.null_space(J, rcond=1e-10)
    if Z.shape[1] == 0:
        return dp
    z = -np.linalg.solve(Z.T @ K @ Z, Z.T @ K @ dp)
    return dp + Z @ z


def random_problem(seed: int, n_dof: int, n_rows: int, rank: int, repeats: int):
    """A sparse SPD ``K`` and a rank-deficient ``J`` with some exactly repeated rows."""
    rng = np.random.default_rng(seed)
    B = sps.random(n_dof, n_dof, density=0.3, random_state=rng)
    K = (B.T @ B + sps.eye(n_dof)).toarray()
    basis = rng.normal(size=(rank, n_dof)) * (rng.random((rank, n_dof)) < 0.5)
    basis[np.arange(rank), rng.integers(0, n_dof, rank)] += 1.0
    J = rng.normal(size=(n_rows, rank)) @ basis
    if repeats:
        J = np.vstack([J, J[rng.integers(0, n_rows, repeats)]])
    r = rng.normal(size=J.shape[0])  # contradictory: not in the range of J
    return K, J, r


@given(
    seed=st.integers(0, 2**31 - 1),
    n_dof=st.integers(4, 30),
    extra=st.integers(1, 12),
    deficiency=st.integers(0, 3),
    repeats=st.integers(0, 4),
)
@example(seed=0, n_dof=8, extra=32, deficiency=0, repeats=0)  # the 2×2-lattice shape of issue 11
def test_sparse_equals_dense_on_overconstrained_problems(seed, n_dof, extra, deficiency, repeats):
    rank = max(1, min(n_dof, n_dof - deficiency))
    n_rows = rank + extra
    K, J, r = random_problem(seed, n_dof, n_rows, rank, repeats)
    ref = reference_step(K, J, r)
    dense = DenseNullSpace(sps.csr_array(K), sps.csr_array(J))
    sparse = SparseKKT(sps.csr_array(K), sps.csr_array(J))
    scale = max(1.0, np.abs(ref).max())
    for fac in (dense, sparse):
        step = fac.solve(r)
        np.testing.assert_allclose(step, ref, atol=1e-10 * scale, rtol=0)
        # the fit is the projection of r on the range of J
        np.testing.assert_allclose(J @ step, J @ (sla.pinv(J) @ r), atol=1e-10 * scale)
    np.testing.assert_allclose(sparse.gain(), dense.gain(), atol=1e-9 * scale)
    assert sparse.rank == dense.rank == np.linalg.matrix_rank(J)


def test_sparse_merges_repeats_with_least_squares_weights():
    """A row given twice counts twice in the fit, as in the dense solver."""
    K = np.eye(2)
    J = np.array([[1.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    r = np.array([1.0, 1.0, 0.0])
    ref = reference_step(K, J, r)
    for cls in (DenseNullSpace, SparseKKT):
        np.testing.assert_allclose(
            cls(sps.csr_array(K), sps.csr_array(J)).solve(r), ref, atol=1e-14
        )


def pulled_onto_circle(solver: str) -> sp.SolveResult:
    """Issue 11: 20 pilot points of a NACA 0012 on a 2×2 lattice pulled onto a circle."""
    foil = sp.airfoil.naca4("0012", n=201)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(2, 2)), solver=solver)
    idx = np.linspace(0, 199, 20).astype(int)
    angles = np.linspace(0, 2 * np.pi, 20, endpoint=False)
    targets = {}
    for k, (i, t) in enumerate(zip(idx, angles)):
        p = model.add(sp.PilotPoint(int(i)), name=f"p{k}")
        targets[p] = [0.5 + 0.5 * np.cos(t), 0.5 * np.sin(t)]
    return model.solve(targets)


def test_issue_11_circle_case_same_fit():
    dense, sparse = pulled_onto_circle("dense"), pulled_onto_circle("sparse")
    assert sparse.max_residual == pytest.approx(dense.max_residual, rel=1e-10)
    np.testing.assert_allclose(sparse.points, dense.points, atol=1e-10)
    assert sparse.energy == pytest.approx(dense.energy, rel=1e-10)
    assert dense.max_residual < 0.5  # the best bilinear fit, not the 10.1 of the old sparse solve


def near_duplicate_model(solver: str, gap: float) -> tuple[sp.ShapeModel, list]:
    """Two pilot points ``gap`` apart asked to move in opposite directions."""
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [0.5 + gap, 0.5]])
    geo = sp.Geometry(pts)
    model = sp.ShapeModel(geo, sp.Lattice.around(geo, shape=(3, 3)), solver=solver)
    a = model.add(sp.PilotPoint(4), name="a")
    b = model.add(sp.PilotPoint(5), name="b")
    return model, [a, b]


@pytest.mark.parametrize("solver", ["dense", "sparse"])
def test_badly_conditioned_system_is_reported(solver):
    model, (a, b) = near_duplicate_model(solver, 1e-9)
    before = (model.D, model.points, model.targets)
    with pytest.raises(SolveError, match="nearly dependent.*condition number"):
        model.solve({a: [0.5, 0.6], b: [0.5, 0.4]})
    np.testing.assert_array_equal(model.D, before[0])
    np.testing.assert_array_equal(model.points, before[1])
    assert model.targets.keys() == before[2].keys()
    # consistent targets on the same system are fine
    res = model.solve({a: [0.5, 0.5], b: [0.5 + 1e-9, 0.5]})
    assert np.isfinite(res.energy) and res.max_residual < 1e-12


@pytest.mark.parametrize("value", [1e300, 1e20])
def test_absurd_target_is_reported_not_returned(value):
    foil = sp.airfoil.naca4("0012", n=61)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
    top = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    with pytest.raises(SolveError, match="geometry's size|not finite"):
        model.solve({top: value})
    assert model.result is None
    np.testing.assert_array_equal(model.points, foil.points)


def test_displacement_limit_can_be_lifted():
    foil = sp.airfoil.naca4("0012", n=61)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
    top = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    model.displacement_limit = float("inf")
    res = model.solve({top: 1e6})
    assert res.values["top"][0] == pytest.approx(1e6, rel=1e-12)


def test_singular_kkt_is_refused_before_any_solve():
    """K with a null space the parameters do not fix: the sparse LU is refused, not used."""
    K = sps.csr_array(np.diag([1.0, 1.0, 0.0, 0.0]))
    J = sps.csr_array(np.array([[1.0, 0.0, 0.0, 0.0]]))
    with pytest.raises(SolveError, match="singular"):
        SparseKKT(K, J)

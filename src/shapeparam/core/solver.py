r"""Factorizations of the constrained energy minimisation (paper Eq. 3 and Eq. 8).

Each step of the solve is the quadratic programme

.. math::  \min_{Δ}\; (D^k + Δ)^T K (D^k + Δ) - 2 b^T (D^k + Δ)
           \quad\text{s.t.}\quad J Δ = r,

with ``J = dF/dD`` ``(m, N)``, ``r = X − F(D^k)`` the change of the parameter values, ``K`` the energy
``(N, N)`` and ``b`` the linear term of a local–global energy (zero for quadratic energies).  For
linear parameters and a quadratic energy one step from ``D = 0`` is the exact solution.

Over- or inconsistently constrained systems are handled as the paper asks: the targets are first
met in the least-squares sense (``J Δ`` is the projection of ``r`` on the range of ``J``), then,
among all those best fits, the energy-minimal one is chosen, and among energy-minimal ones the
smallest (this last tie-break only matters where ``K`` has a null space that the parameters do not
fix, e.g. a Laplacian energy with a single pilot point).  Redundant parameters (a pilot point
given twice) are rank deficiency and cost nothing.

Two implementations share one interface (:class:`KKTFactorization`):

:class:`DenseNullSpace`
    SVD of ``J``; the energy is minimised on the null space of ``J``.  Exact and robust for any
    rank; ``O(N³)`` set-up, so for lattice- and RBF-sized problems (``N`` up to a few thousand).
    After set-up a solve is two small matrix–vector products.
:class:`SparseKKT`
    Sparse LU of the saddle-point matrix ``[[K, Jᵀ], [J, 0]]`` (Eq. 8), for surface-based
    backends whose ``N`` grows with the surface.  Exactly repeated parameter rows are merged
    (their targets averaged, which is their least-squares fit).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from ..errors import SolveError
from .kkt import KKTFactorization
from .rowspace import ROW_SPACE_LIMIT, _row_space  # noqa: F401 - ROW_SPACE_LIMIT re-exported

__all__ = ["DENSE_LIMIT", "DenseNullSpace", "KKTFactorization", "SparseKKT", "factorize"]

#: Above this many unknowns ``N`` the sparse KKT factorization is used by default.
DENSE_LIMIT = 4000


class DenseNullSpace(KKTFactorization):
    """Null-space method on a dense SVD of ``J``.

    Parameters
    ----------
    K : (N, N) sparse or ndarray
        Symmetric positive semi-definite energy matrix.
    J : (m, N) sparse or ndarray
        Parameter jacobian ``dF/dD``.
    rcond : float
        Singular values of ``J`` below ``rcond * max(σ)`` count as zero (redundant rows), and
        likewise for the reduced energy ``Zᵀ K Z``.
    """

    def __init__(self, K, J, *, rcond: float = 1e-10) -> None:
        Jd = J.toarray() if sps.issparse(J) else np.asarray(J, dtype=np.float64)
        Kd = sps.csr_array(K) if sps.issparse(K) else np.asarray(K, dtype=np.float64)
        m, N = Jd.shape
        self.n_rows, self.n_dof = m, N
        if m:
            U, s, Vt = sla.svd(Jd, full_matrices=True, lapack_driver="gesdd")
            tol = rcond * (s[0] if s.size else 0.0)
            k = int(np.sum(s > tol)) if s.size and s[0] > 0 else 0
        else:
            U = np.zeros((0, 0))
            s = np.zeros(0)
            Vt = np.eye(N)
            k = 0
        self.rank = k
        self.condition = float(s[0] / s[k - 1]) if k else 1.0
        self._rcond = rcond
        Vk = Vt[:k].T  # (N, k) row space of J
        self._Z = Vt[k:].T  # (N, N-k) null space of J
        # particular solution: pseudo-inverse J⁺ = V_k Σ⁻¹ U_kᵀ
        self._Jpinv = (Vk / s[:k]) @ U[:, :k].T if k else np.zeros((N, m))
        self._set_energy(Kd)

    def _set_energy(self, Kd) -> None:
        # reduced energy on the null space
        Z = self._Z
        H = Z.T @ np.asarray(Kd @ Z)
        H = 0.5 * (H + H.T)
        self._Hsolve = _sym_solver(H, self._rcond)
        self._K = Kd
        # dΔ/dr, evaluated right to left: O(N² m), so a solve from rest is one product
        self._gain = self._Jpinv - self._Z @ self._Hsolve(Z.T @ np.asarray(Kd @ self._Jpinv))

    def with_energy(self, K) -> DenseNullSpace:
        """The same ``J`` with another energy ``K`` ``(N, N)``: reuses the SVD of ``J``.

        The nonlinear solve tries several Newton models on one linearisation of the
        parameters; each costs the reduced energy's factorization, not a new SVD.
        """
        new = object.__new__(DenseNullSpace)
        new.n_rows, new.n_dof, new.rank = self.n_rows, self.n_dof, self.rank
        new.condition = self.condition
        new._rcond, new._Z, new._Jpinv = self._rcond, self._Z, self._Jpinv
        new._set_energy(sps.csr_array(K) if sps.issparse(K) else np.asarray(K, dtype=np.float64))
        return new

    def solve(self, r: NDArray, g: NDArray | None = None) -> NDArray:
        r = np.asarray(r, dtype=np.float64)
        if g is None:
            return self._gain @ r
        dp = self._Jpinv @ r
        rhs = np.asarray(self._K @ dp)
        if g is not None:
            rhs = rhs + g
        z = -self._Hsolve(self._Z.T @ rhs)
        return dp + self._Z @ z

    def gain(self) -> NDArray:
        return self._gain

    def multipliers(self, grad: NDArray) -> NDArray:
        # Jᵀ λ = −grad in least squares: λ = −(J⁺)ᵀ grad
        return -(self._Jpinv.T @ grad)


def _sym_solver(H: NDArray, rcond: float):
    """``b ↦ H⁺ b`` for a symmetric ``H`` (eigenvalues below ``rcond·max|w|`` dropped).

    The common case — ``H`` well-conditioned positive definite — is a Cholesky factorization;
    only a (near-)singular or indefinite ``H`` pays for the eigendecomposition.
    """
    if H.size == 0:
        return lambda b: np.zeros_like(b)
    try:
        c, low = sla.cho_factor(H, lower=True, check_finite=False)
        piv = np.diag(c) ** 2
        if piv.min() > rcond * piv.max():
            return lambda b: sla.cho_solve((c, low), b, check_finite=False)
    except sla.LinAlgError:
        pass
    w, V = sla.eigh(H)
    wmax = float(np.abs(w).max())
    keep = np.abs(w) > rcond * wmax if wmax > 0 else np.zeros_like(w, dtype=bool)
    Vk, wk = V[:, keep], w[keep]
    if wk.ndim:
        return lambda b: Vk @ ((Vk.T @ b) / (wk if np.ndim(b) == 1 else wk[:, None]))
    return lambda b: np.zeros_like(b)


class SparseKKT(KKTFactorization):
    """Sparse LU of the saddle-point matrix ``[[K, Jᵀ], [J, 0]]`` (paper Eq. 8).

    Exactly repeated rows of ``J`` are merged first (their targets averaged).  ``K`` must be
    positive definite on the null space of the remaining ``J``, otherwise :class:`SolveError`.
    """

    def __init__(self, K, J, *, rcond: float = 1e-10) -> None:
        K = sps.csc_array(K)
        J = sps.csr_array(J)
        m, N = J.shape
        self.n_rows, self.n_dof = m, N
        keep, inverse = _unique_rows(J)
        reduction = _row_space(J, rcond) if m else None
        #: ``σ_max / σ_min`` of ``J`` over its rank (``nan`` when too large to check)
        self.condition = 1.0 if not m else (np.nan if reduction is None else reduction[2])
        if reduction is not None and reduction[0].shape[0] < keep.size:
            # rank-deficient rows that are not exact repeats (over-constrained or contradictory
            # targets): constrain the orthonormal row space instead, C = V_kᵀ, with the right-hand
            # side Σ_k⁻¹ U_kᵀ r — the projection of r on the range of J, as the dense solver does
            C, self._merge = reduction[:2]
        else:
            merge = sps.csr_array((np.ones(m), (inverse, np.arange(m))), shape=(keep.size, m))
            counts = np.asarray(merge.sum(axis=1)).ravel()
            self._merge = sps.csr_array(sps.diags(1.0 / counts) @ merge)
            C = sps.csr_array(J[keep])
        self.rank = C.shape[0]
        self._J = C
        A = sps.bmat([[K, C.T], [C, None]], format="csc")
        try:
            self._lu = spla.splu(A)
        except RuntimeError as exc:
            raise SolveError(
                "the KKT matrix is singular: the energy does not fix the deformation on the "
                "parameters' null space, or the parameters are dependent; add parameters, "
                f"choose another energy, or use the dense solver ({exc})"
            ) from exc
        self._A = A
        self._N = N
        self._mu = C.shape[0]
        self._gain: NDArray | None = None
        self._check_factorization()

    def _check_factorization(self) -> None:
        """Refuse a numerically singular factorization before it is used for any solve.

        SuperLU factorizes a singular saddle-point matrix without complaint when round-off
        hides the zero pivots; its solves are then meaningless.  A random right-hand side
        solved and multiplied back tells: the relative residual of a sound factorization is
        round-off sized.
        """
        rng = np.random.default_rng(12345)
        rhs = rng.standard_normal(self._N + self._mu)
        sol = self._lu.solve(rhs)
        scale = float(np.abs(self._A).max()) * float(np.abs(sol).max()) + float(np.abs(rhs).max())
        err = float(np.abs(self._A @ sol - rhs).max()) if np.isfinite(sol).all() else np.inf
        if not err <= 1e-8 * scale:
            raise SolveError(
                "the KKT matrix is numerically singular (relative residual "
                f"{err / scale if np.isfinite(err) else float('inf'):.1e} of a test solve): the "
                "energy does not fix the deformation on the parameters' null space; add "
                "parameters, choose another energy, or use solver='dense'"
            )

    def _refined(self, rhs: NDArray) -> NDArray:
        """LU solve plus one step of iterative refinement (recovers digits the pivoting lost
        on stiff energies such as the surface biharmonic)."""
        sol = self._lu.solve(rhs)
        return sol + self._lu.solve(rhs - self._A @ sol)

    def _solve_full(self, r: NDArray, g: NDArray | None) -> tuple[NDArray, NDArray]:
        ru = self._merge @ r
        top = np.zeros(self._N) if g is None else -np.asarray(g, dtype=np.float64)
        sol = self._refined(np.concatenate([top, ru]))
        return sol[: self._N], sol[self._N :]

    def solve(self, r: NDArray, g: NDArray | None = None) -> NDArray:
        return self._solve_full(np.asarray(r, dtype=np.float64), g)[0]

    def gain(self) -> NDArray:
        if self._gain is None:
            rhs = np.zeros((self._N + self._mu, self._mu))
            rhs[self._N :] = np.eye(self._mu)
            self._gain = self._refined(rhs)[: self._N] @ self._merge.toarray()
        return self._gain

    def multipliers(self, grad: NDArray) -> NDArray:
        # [[K, Jᵀ], [J, 0]] [x; λ] = [−grad; 0]: at a KKT point grad ∈ range(Jᵀ), so x = 0 and λ
        # is exact (through the factorization already made, not an iterative least squares)
        sol = self._refined(
            np.concatenate([-np.asarray(grad, dtype=np.float64), np.zeros(self._mu)])
        )
        return self._merge.T @ sol[self._N :]


def _unique_rows(J: sps.csr_array) -> tuple[NDArray, NDArray]:
    keys = {}
    keep = []
    inverse = np.empty(J.shape[0], dtype=np.int64)
    for i in range(J.shape[0]):
        a, b = J.indptr[i], J.indptr[i + 1]
        key = (J.indices[a:b].tobytes(), J.data[a:b].tobytes())
        j = keys.get(key)
        if j is None:
            j = keys[key] = len(keep)
            keep.append(i)
        inverse[i] = j
    return np.array(keep, dtype=np.int64), inverse


def factorize(
    K,
    J,
    *,
    method: str = "auto",
    rcond: float = 1e-10,
    semidefinite: bool = False,
    ordering: NDArray | None = None,
) -> KKTFactorization:
    """Factorize the constrained minimisation for ``K`` ``(N, N)`` and ``J`` ``(m, N)``.

    Parameters
    ----------
    method : {"auto", "dense", "sparse"}
        ``"auto"`` picks dense up to :data:`DENSE_LIMIT` unknowns.
    semidefinite : bool
        The caller guarantees ``K`` is symmetric positive semi-definite (an energy matrix, not
        a damped Lagrangian Hessian): the sparse method then factorizes ``K + ρJᵀJ``
        symmetrically with a Schur complement on the rows of ``J`` and precomputes the gain
        (:class:`~shapeparam.core.schur.SchurKKT`), falling back to the saddle-point LU when
        the parameters do not fix the energy's null space.
    ordering : (N,) ndarray of int, optional
        A fill-reducing permutation of the unknowns for the symmetric factorization (the
        deformer's :meth:`~shapeparam.core.deformer.Deformer.dof_ordering`).
    """
    N = J.shape[1]
    if method == "auto":
        method = "dense" if N <= DENSE_LIMIT else "sparse"
    if method == "dense":
        return DenseNullSpace(K, J, rcond=rcond)
    if method == "sparse":
        if semidefinite:
            from .schur import NotDefinite, SchurKKT

            try:
                return SchurKKT(K, J, rcond=rcond, ordering=ordering)
            except NotDefinite:
                pass
        return SparseKKT(K, J, rcond=rcond)
    from ..errors import InputError

    raise InputError(f"unknown solver method {method!r}; choose 'auto', 'dense' or 'sparse'")

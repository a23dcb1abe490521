r"""Sparse constrained minimisation through a Schur complement on the constraint rows.

For large lattices (``N`` = ``d · n_control`` in the tens of thousands) with a few hundred
constraint rows ``m``, the saddle-point system of Eq. 8 is best solved in two parts: a sparse
symmetric factorization of an ``(N, N)`` matrix, and a dense ``(m, m)`` Schur complement.

``K`` alone is only semi-definite (rigid motions cost no elastic energy; a Laplacian does not see
affine fields), so the factorized matrix is the *augmented* energy

.. math::  M = K + ρ\, J^T J,

positive definite whenever the parameters fix the energy's null space — the condition for a
unique energy-minimal deformation at all.  On the feasible set ``J Δ = r`` the added term is the
constant ``ρ |r|²``, so minimising with ``M`` or ``K`` is the same problem.  With
``Y = M⁻¹ Jᵀ`` ``(N, m)`` and the Schur complement ``S = J Y`` ``(m, m)``:

.. math::  Δ = -M^{-1} g + Y S^{+} (r + J M^{-1} g),
           \qquad λ = -S^{+} J M^{-1} g \quad (r = 0),

and from rest (``g = 0``) the exact gain ``dΔ/dr = Y S⁺``, precomputed once, so a deformation
costs one ``(N, m)`` matrix–vector product.  ``S⁺`` is the pseudo-inverse by eigenvalues
(``rcond``): contradictory or redundant rows are met in the least-squares sense — ``J Δ`` is the
projection of ``r`` on the range of ``J``, as :mod:`shapeparam.core.solver` promises.

The sparse factorization is SuperLU with a symmetric ordering (minimum degree on ``M + Mᵀ``) and
no off-diagonal pivoting — a Cholesky-like ``L U`` of a symmetric positive definite matrix.
A (near-)singular ``M`` (parameters that do not fix the energy's null space) is reported by
:class:`NotDefinite` so that the caller can fall back to the general saddle-point LU.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from ..errors import SolveError
from .kkt import KKTFactorization

__all__ = ["NotDefinite", "SchurKKT"]

#: columns of ``Jᵀ`` solved for at once (bounds the dense right-hand side of the sparse solve)
SOLVE_BLOCK = 256


class NotDefinite(SolveError):
    """The augmented energy ``K + ρ JᵀJ`` is singular: the parameters leave part of the
    energy's null space free (the caller falls back to the saddle-point factorization)."""


class SchurKKT(KKTFactorization):
    """Symmetric factorization of ``K + ρ JᵀJ`` and a dense Schur complement on ``J``'s rows.

    Parameters
    ----------
    K : (N, N) sparse array
        Symmetric positive semi-definite energy matrix.
    J : (m, N) sparse array
        Parameter jacobian ``dF/dD``.
    rcond : float
        Eigenvalues of ``S`` below ``rcond · max`` count as zero (redundant or contradictory
        rows); pivots of ``M`` below ``pivot_tol · max`` mean ``M`` is singular.
    pivot_tol : float
        See ``rcond``.

    Raises
    ------
    NotDefinite
        ``M`` is (numerically) singular.

    Examples
    --------
    >>> K = sps.diags([2.0, 1.0, 1.0]).tocsr()
    >>> J = sps.csr_array(np.array([[1.0, 1.0, 0.0]]))
    >>> fac = SchurKKT(K, J)
    >>> np.round(fac.solve(np.array([3.0])), 12).tolist()   # min ΔᵀKΔ with Δ0 + Δ1 = 3
    [1.0, 2.0, 0.0]
    """

    def __init__(self, K, J, *, rcond: float = 1e-10, pivot_tol: float = 1e-12) -> None:
        K = sps.csc_array(K)
        J = sps.csr_array(J)
        m, N = J.shape
        self.n_rows, self.n_dof = m, N
        self._J = J
        JtJ = sps.csc_array(J.T @ J)
        kmax = float(np.abs(K.diagonal()).max()) if K.nnz else 0.0
        jmax = float(np.abs(JtJ.diagonal()).max()) if JtJ.nnz else 0.0
        self.rho = kmax / jmax if jmax > 0 and kmax > 0 else 1.0
        M = sps.csc_array(K + self.rho * JtJ)
        M.sort_indices()
        try:
            lu = spla.splu(
                M,
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
        except RuntimeError as exc:
            raise NotDefinite(f"K + ρJᵀJ is singular ({exc})") from exc
        piv = np.abs(lu.U.diagonal())
        if piv.size and (not np.isfinite(piv).all() or piv.min() <= pivot_tol * piv.max()):
            raise NotDefinite(
                "K + ρJᵀJ is numerically singular: the parameters do not fix the energy's "
                f"null space (smallest pivot {piv.min():.3g} of {piv.max():.3g})"
            )
        self._lu = lu
        self._M = M
        self._rcond = rcond
        gain = self._solve_many(J.T)  # Y = M⁻¹ Jᵀ, (N, m)
        S = np.asarray(J @ gain)
        S = 0.5 * (S + S.T)
        self._Spinv = _pinv_sym(S, rcond)
        # gain = Y S⁺, in place by row blocks (one (N, m) array alive)
        for a in range(0, N, 8192):
            gain[a : a + 8192] = gain[a : a + 8192] @ self._Spinv
        self._gain = gain

    def _solve_many(self, B) -> NDArray:
        """``M⁻¹ B`` ``(N, k)`` for a sparse or dense ``B``, in column blocks, refined once."""
        N, k = B.shape
        out = np.empty((N, k))
        B = sps.csc_array(B) if sps.issparse(B) else np.asarray(B)
        for a in range(0, k, SOLVE_BLOCK):
            blk = B[:, a : a + SOLVE_BLOCK]
            rhs = blk.toarray() if sps.issparse(blk) else np.array(blk, dtype=np.float64)
            out[:, a : a + SOLVE_BLOCK] = self._refined(rhs)
        return out

    def _refined(self, rhs: NDArray) -> NDArray:
        sol = self._lu.solve(rhs)
        return sol + self._lu.solve(rhs - self._M @ sol)

    def solve(self, r: NDArray, g: NDArray | None = None) -> NDArray:
        r = np.asarray(r, dtype=np.float64)
        if g is None:
            return self._gain @ r
        Mg = self._refined(np.asarray(g, dtype=np.float64))
        return self._gain @ (r + self._J @ Mg) - Mg

    def gain(self) -> NDArray:
        return self._gain

    def multipliers(self, grad: NDArray) -> NDArray:
        Mg = self._refined(np.asarray(grad, dtype=np.float64))
        return -(self._Spinv @ (self._J @ Mg))


def _pinv_sym(S: NDArray, rcond: float) -> NDArray:
    """Pseudo-inverse of a symmetric positive semi-definite ``S`` ``(m, m)``."""
    if S.size == 0:
        return np.zeros_like(S)
    try:
        c, low = sla.cho_factor(S, lower=True, check_finite=False)
        piv = np.diag(c) ** 2
        if piv.min() > rcond * piv.max():
            return sla.cho_solve((c, low), np.eye(S.shape[0]), check_finite=False)
    except sla.LinAlgError:
        pass
    w, V = sla.eigh(S)
    wmax = float(np.abs(w).max())
    keep = w > rcond * wmax if wmax > 0 else np.zeros_like(w, dtype=bool)
    Vk = V[:, keep]
    return (Vk / w[keep]) @ Vk.T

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

and from rest (``g = 0``) the exact gain ``dΔ/dr = Y S⁻¹``, so a deformation costs one
``(N, m)`` matrix–vector product (``Y`` and ``S⁻¹`` are kept; the product ``Y S⁻¹`` is formed
when the gain itself is asked for, for sensitivities).

The rank of ``J`` is decided on ``J``: rows that are independent and well conditioned
(``σ_1/σ_m ≤ 10⁴``, read off the eigenvalues of the small ``J Jᵀ``) are used as they are — sparse
right-hand sides, a cheap ``S = J Y``; otherwise on the orthonormal row space of ``J`` (its SVD),
so that contradictory or redundant rows are met in the least-squares sense — ``J Δ`` is the
projection of ``r`` on the range of ``J``, as :mod:`shapeparam.core.solver` promises.  ``Y`` is
solved without iterative refinement (a third of the cost): ``S`` is formed from the same ``Y``,
so ``J Δ = S S⁻¹ r`` is met to rounding whatever ``Y``'s error, which only moves ``Δ`` off the
energy minimum by as much (relative residual ~1e-12).

The sparse factorization is :func:`~shapeparam.core.spd.factor_augmented`: MKL PARDISO's
``LDLᵀ`` of the quasi-definite ``[[K, Jᵀ], [J, -I/ρ]]`` where installed (``M`` is never formed,
and its factor is much sparser: ``JᵀJ`` would couple whole B-spline windows), SuperLU in
symmetric mode on ``M`` otherwise (ordered by the deformer's fill-reducing ``ordering``, e.g.
nested dissection of a lattice).  A (near-)singular ``M`` (parameters that
do not fix the energy's null space) is reported by :class:`NotDefinite` so that the caller can
fall back to the general saddle-point LU.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
from numpy.typing import NDArray

from .kkt import KKTFactorization
from .rowspace import _row_space, well_conditioned
from .spd import NotDefinite, factor_augmented

__all__ = ["NotDefinite", "SchurKKT"]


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
    ordering : (N,) ndarray of int, optional
        Fill-reducing permutation of the unknowns for SuperLU (a deformer's
        :meth:`~shapeparam.core.deformer.Deformer.dof_ordering`).
    backend : {"auto", "pardiso", "superlu"}
        The sparse factorization (:func:`~shapeparam.core.spd.factor_augmented`).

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

    def __init__(
        self,
        K,
        J,
        *,
        rcond: float = 1e-10,
        pivot_tol: float = 1e-12,
        ordering: NDArray | None = None,
        backend: str = "auto",
    ) -> None:
        K = sps.csr_array(K)
        J = sps.csr_array(J)
        if not J.has_canonical_format:  # duplicates summed (the squares below are of entries)
            J = J.copy()
            J.sum_duplicates()
        m, N = J.shape
        self.n_rows, self.n_dof = m, N
        self._J = J
        kmax = float(np.abs(K.diagonal()).max()) if K.nnz else 0.0
        # the largest diagonal entry of JᵀJ (a column's sum of squares), JᵀJ not formed
        jmax = float(np.bincount(J.indices, J.data**2, minlength=N).max()) if J.nnz else 0.0
        self.rho = kmax / jmax if jmax > 0 and kmax > 0 else 1.0
        try:
            self._fac = factor_augmented(
                K, J, self.rho, ordering=ordering, backend=backend, pivot_tol=pivot_tol
            )
        except NotDefinite as exc:
            raise NotDefinite(
                f"K + ρJᵀJ is not positive definite: the parameters do not fix the energy's "
                f"null space ({exc})"
            ) from exc
        #: the sparse factorization's backend, ``"pardiso"`` or ``"superlu"``
        self.backend = self._fac.backend
        self._rcond = rcond
        # the rank of J decided on J itself, as the dense solver does (not on S, whose
        # eigenvalues square J's condition).  Independent, well-conditioned rows (cond ≤ 1e4,
        # told by the eigenvalues of the small J Jᵀ) are kept as they are: sparse right-hand
        # sides and a cheap S = J Y.  Otherwise the Schur complement is taken on the orthonormal
        # row space C = V_kᵀ with right-hand side T r = Σ_k⁻¹ U_kᵀ r (solver._row_space).
        cond = well_conditioned(J)
        if cond is not None:
            C, T, full_rank = J, None, True
        else:
            reduction = _row_space(J, rcond)
            full_rank = reduction is not None
            C, T, cond = (J, None, np.nan) if reduction is None else reduction
        self._C, self._T = C, T
        #: ``σ_max / σ_min`` of ``J`` over its rank (``nan`` when too large to check)
        self.condition = cond
        self.rank = self._C.shape[0]
        # Y = M⁻¹ Cᵀ (N, k) without iterative refinement: S is formed from the same Y, so
        # C Δ = S S⁻¹ r holds to rounding whatever Y's error; that error (relative residual
        # ~1e-12) only moves Δ off the energy minimum by as much
        Y = self._fac.solve_columns(self._C.T, refine=False)
        S = np.asarray(self._C @ Y)
        if full_rank:  # C has independent rows and M is definite: S is invertible
            self._Spinv = _inverse(S)
        else:
            self._Spinv = _pinv_sym(0.5 * (S + S.T), rcond)
        self._Y = Y
        self._folded = False  # whether _Y holds Y S⁻¹ (after the first gain())
        self._gain = None

    def _refined(self, rhs: NDArray) -> NDArray:
        return self._fac.solve(rhs)

    def _apply_gain_rows(self, rc: NDArray) -> NDArray:
        """``Y S⁻¹ rc`` ``(N,)`` or ``(N, j)`` for ``rc`` ``(k,)`` or ``(k, j)``."""
        return self._Y @ rc if self._folded else self._Y @ (self._Spinv @ rc)

    def solve(self, r: NDArray, g: NDArray | None = None) -> NDArray:
        r = np.asarray(r, dtype=np.float64)
        rc = r if self._T is None else self._T @ r
        if g is None:
            return self._apply_gain_rows(rc)
        Mg = self._refined(np.asarray(g, dtype=np.float64))
        return self._apply_gain_rows(rc + self._C @ Mg) - Mg

    def gain(self) -> NDArray:
        if self._gain is None:
            if not self._folded:  # Y ← Y S⁻¹ in place by row blocks (one (N, k) array alive)
                Y = self._Y
                for a in range(0, Y.shape[0], 8192):
                    Y[a : a + 8192] = Y[a : a + 8192] @ self._Spinv
                self._folded = True
            self._gain = self._Y if self._T is None else np.asarray(self._Y @ self._T.toarray())
        return self._gain

    def multipliers(self, grad: NDArray) -> NDArray:
        Mg = self._refined(np.asarray(grad, dtype=np.float64))
        mu = -(self._Spinv @ (self._C @ Mg))
        return mu if self._T is None else self._T.T @ mu


def _inverse(S: NDArray) -> NDArray:
    """``S⁻¹`` of an invertible ``S`` ``(k, k)`` by LU (``S`` need not be exactly symmetric)."""
    if S.size == 0:
        return np.zeros_like(S)
    return sla.lu_solve(sla.lu_factor(S, check_finite=False), np.eye(S.shape[0]))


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

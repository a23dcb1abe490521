r"""The RBF interpolation system of a set of centres, factorized once.

For centres ``c`` ``(m, d)``, a kernel ``φ`` and polynomial degree ``k`` the interpolation matrix is

.. math::  M = \begin{bmatrix} \Phi & P \\ P^T & 0 \end{bmatrix}, \qquad
           \Phi_{ij} = \varphi(\lVert c_i - c_j \rVert), \quad P = [\,1 \;\; \hat c\,]

(``P`` has ``p = 0``, ``1`` or ``d + 1`` columns for ``k = -1, 0, 1``; ``ĉ`` are the centres
shifted and scaled to unit size, which only changes the polynomial basis, not the interpolant).
Interpolating centre values ``F`` ``(m, q)`` means solving ``M [λ; a] = [F; 0]``; the value at a
point ``x`` is then ``φ(x, c) λ + P(x) a``.  So the map from centre values to point values is

.. math::  W(x) = [\,\varphi(x, c) \;\; P(x)\,]\; M^{-1} \begin{bmatrix} I \\ 0 \end{bmatrix}.

For a global kernel ``M`` is dense and factorized by a dense LU; for a compactly
supported kernel ``Φ`` is sparse and ``M`` is factorized by a sparse LU, so nothing of size
``n × m`` is ever formed.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from shapeparam.errors import InputError

from .kernels import Kernel

__all__ = ["Interpolation", "kernel_matrix", "polynomial_matrix", "polynomial_size"]


def polynomial_size(degree: int, dim: int) -> int:
    """Number of polynomial columns ``p`` for ``degree`` in {-1, 0, 1}."""
    return {-1: 0, 0: 1, 1: dim + 1}[degree]


def polynomial_matrix(x: NDArray, degree: int, origin: NDArray, scale: float) -> NDArray:
    """Polynomial basis ``P(x)`` ``(n, p)``: ``[1, (x - origin) / scale]`` truncated to ``degree``."""
    n = x.shape[0]
    if degree < 0:
        return np.zeros((n, 0))
    if degree == 0:
        return np.ones((n, 1))
    return np.hstack([np.ones((n, 1)), (x - origin) / scale])


def kernel_matrix(
    kernel: Kernel, x: NDArray, centres: NDArray, length_scale: float | None
) -> NDArray | sps.csr_array:
    """``Φ(x, c)`` ``(n, m)``: dense for a global kernel, ``csr_array`` for a compact one."""
    if kernel.compact:
        pairs = cKDTree(x).sparse_distance_matrix(
            cKDTree(centres), length_scale, output_type="ndarray"
        )
        vals = kernel(pairs["v"], length_scale)
        keep = vals != 0.0
        return sps.csr_array(
            (vals[keep], (pairs["i"][keep], pairs["j"][keep])), shape=(x.shape[0], centres.shape[0])
        )
    return kernel(cdist(x, centres), length_scale)


class Interpolation:
    """The factorized interpolation system of fixed centres.

    Parameters
    ----------
    centres : (m, d) ndarray
        Distinct centres.
    kernel : Kernel
    degree : int
        Polynomial degree, ``kernel.min_degree <= degree <= 1``.
    length_scale : float or None
        Support radius / shape length of a scaled kernel.

    Raises
    ------
    InputError
        Coincident centres, too few centres for the polynomial, centres on a line/plane with
        ``degree=1`` (the polynomial part is then not determined), or a singular system.
    """

    def __init__(
        self, centres: NDArray, kernel: Kernel, degree: int, length_scale: float | None
    ) -> None:
        self.centres = centres
        self.kernel = kernel
        self.degree = degree
        self.length_scale = length_scale
        m, d = centres.shape
        self.n_centres = m
        self.origin = centres.mean(axis=0)
        self.scale = max(float(np.abs(centres - self.origin).max()), 1e-300)
        self.n_poly = polynomial_size(degree, d)
        _check_centres(centres, self.n_poly, degree)
        self.Phi = kernel_matrix(kernel, centres, centres, length_scale)
        self.P = polynomial_matrix(centres, degree, self.origin, self.scale)
        p = self.n_poly
        if kernel.compact:
            if p:
                M = sps.bmat(
                    [[self.Phi, sps.csc_array(self.P)], [sps.csc_array(self.P.T), None]],
                    format="csc",
                )
            else:
                M = sps.csc_array(self.Phi)
            try:
                self._lu = spla.splu(M)
            except RuntimeError as exc:
                raise InputError(
                    f"the RBF interpolation matrix of the centres is singular ({exc})"
                ) from exc
        else:
            M = np.block([[self.Phi, self.P], [self.P.T, np.zeros((p, p))]])
            try:
                self._lu_dense = sla.lu_factor(M, check_finite=True)
            except (sla.LinAlgError, ValueError) as exc:
                raise InputError(
                    f"the RBF interpolation matrix of the centres is singular ({exc})"
                ) from exc
            if (
                not np.isfinite(self._lu_dense[0]).all()
                or np.abs(np.diag(self._lu_dense[0])).min() == 0.0
            ):
                raise InputError("the RBF interpolation matrix of the centres is singular")
        self._maps: tuple[NDArray, NDArray] | None = None

    def points_matrices(self, x: NDArray) -> tuple[NDArray | sps.csr_array, NDArray]:
        """``Φ(x, c)`` and ``P(x)`` for points ``x`` ``(n, d)``."""
        return (
            kernel_matrix(self.kernel, x, self.centres, self.length_scale),
            polynomial_matrix(x, self.degree, self.origin, self.scale),
        )

    def solve(self, rhs: NDArray) -> NDArray:
        """``M⁻¹ rhs`` for ``rhs`` ``(m + p, q)`` (``M`` is symmetric, so also ``M⁻ᵀ rhs``)."""
        rhs = np.asarray(rhs, dtype=np.float64)
        if self.kernel.compact:
            return self._lu.solve(rhs)
        return sla.lu_solve(self._lu_dense, rhs)

    def coefficients(self, values: NDArray) -> NDArray:
        """``[λ; a]`` ``(m + p, q)`` interpolating centre values ``(m, q)``."""
        values = np.asarray(values, dtype=np.float64)
        rhs = np.vstack([values, np.zeros((self.n_poly, values.shape[1]))])
        return self.solve(rhs)

    def maps(self) -> tuple[NDArray, NDArray]:
        """``(A, B)``: ``λ = A F`` ``(m, m)`` and ``a = B F`` ``(p, m)`` for centre values ``F``.

        ``A`` is the top-left block of ``M⁻¹``, symmetric positive semi-definite for every kernel
        of the table (it equals ``Aᵀ Φ A``, the native form of the interpolant).
        """
        if self._maps is None:
            m = self.n_centres
            full = self.solve(np.vstack([np.eye(m), np.zeros((self.n_poly, m))]))
            A = full[:m]
            self._maps = (0.5 * (A + A.T), full[m:])
        return self._maps


def _check_centres(centres: NDArray, n_poly: int, degree: int) -> None:
    m, d = centres.shape
    if m < max(n_poly, 1):
        raise InputError(
            f"an RBF of polynomial degree {degree} needs at least {n_poly} centres, got {m}"
        )
    if m > 1:
        dist, idx = cKDTree(centres).query(centres, k=2)
        scale = float(np.abs(centres - centres.mean(axis=0)).max()) or 1.0
        dup = np.flatnonzero(dist[:, 1] <= 1e-12 * scale)
        if dup.size:
            i = int(dup[0])
            raise InputError(
                f"RBF centres {i} and {int(idx[i, 1])} coincide at {centres[i].tolist()}"
            )
    if degree >= 1:
        rank = np.linalg.matrix_rank(centres - centres.mean(axis=0))
        if rank < d:
            raise InputError(
                f"the RBF centres span only {rank} of {d} dimensions, so the affine part is not "
                "determined: spread the centres (e.g. `centres='grid'`) or use `degree=0`"
            )

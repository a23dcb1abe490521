r"""Energies on the centre displacements of an RBF deformer.

Both are quadratic forms ``E(D) = Dᵀ K D`` on the flattened centre displacements (centre major),
``K = K_s ⊗ I_d`` with a scalar ``K_s`` ``(m, m)``.  (The minimum-norm energy ``"least-squares"``
of the core applies to the RBF deformer unchanged.)

Native (bending) energy — ``"rbf-bending"``
    The interpolant of centre values ``F`` has coefficients ``λ = A F`` with ``A`` the top-left
    block of the inverse interpolation matrix; its native-space semi-norm is ``λᵀΦλ = Fᵀ A F``
    (because ``Φ A + P B = I`` and ``Pᵀ A = 0``).  So ``K_s = c A``, with ``c`` the kernel's
    :meth:`~shapeparam_rbf.kernels.Kernel.energy_constant`: for the thin-plate kernel in 2D and the
    biharmonic kernel in 3D, ``Dᵀ K D`` *is* the bending energy ``∫ ‖D² u‖²_F`` of the
    displacement field over the whole plane/space.  Affine motions cost exactly zero.  ``K_s`` is
    dense (even for the compact Wendland kernel, whose ``A`` is a dense inverse).

Centre graph Laplacian — ``"rbf-laplacian"``
    ``K_s = LᵀL`` with ``L_ii = -1``, ``L_ij = 1/|N(i)|`` over a neighbour graph of the centres:
    the 9-/27-point index stencil of :func:`shapeparam.lattice.energies.lattice_laplacian` when the
    centres are a grid, else the symmetrized ``k``-nearest-neighbour graph (``k = 3^d - 1`` by
    default).  Sparse; translations cost zero.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from shapeparam.core.deformer import Deformer
from shapeparam.core.energy import Energy
from shapeparam.errors import EnergyNotApplicableError, InputError

from .deformer import RBFDeformer

__all__ = ["BendingEnergy", "CentreLaplacianEnergy", "knn_laplacian"]


def _require_rbf(deformer: Deformer, energy: str) -> RBFDeformer:
    if not isinstance(deformer, RBFDeformer):
        raise EnergyNotApplicableError(
            f"energy {energy!r} is defined on RBF centres; deformer "
            f"{getattr(deformer, 'name', type(deformer).__name__)!r} is not an RBF deformer"
        )
    return deformer


def knn_laplacian(points: NDArray, k: int) -> sps.csr_array:
    """Uniform graph Laplacian ``L`` ``(m, m)`` of the symmetrized ``k``-nearest-neighbour graph.

    ``L_ii = -1`` and ``L_ij = 1/deg(i)`` for the neighbours ``j`` of ``i`` (``j`` among the ``k``
    nearest of ``i`` or ``i`` among those of ``j``); every row sums to zero.
    """
    m = points.shape[0]
    k = min(int(k), m - 1)
    if k < 1:
        return sps.csr_array((m, m))
    _, idx = cKDTree(points).query(points, k=k + 1)
    rows = np.repeat(np.arange(m), k)
    cols = idx[:, 1:].ravel()
    adj = sps.csr_array((np.ones(rows.size), (rows, cols)), shape=(m, m))
    adj = sps.csr_array(((adj + adj.T) > 0).astype(np.float64))
    deg = np.asarray(adj.sum(axis=1)).ravel()
    return sps.csr_array(sps.diags(1.0 / deg) @ adj - sps.identity(m, format="csr"))


class BendingEnergy(Energy):
    """The kernel's native energy ``Fᵀ A F`` per coordinate (bending energy for polyharmonics)."""

    name: ClassVar[str] = "rbf-bending"

    def part_matrix(self, deformer: Deformer) -> sps.csr_array:
        """``K = c A ⊗ I_d`` ``(m d, m d)``; dense values in a ``csr_array``.

        Raises
        ------
        EnergyNotApplicableError
            ``deformer`` is not an :class:`~shapeparam_rbf.deformer.RBFDeformer`.
        """
        rbf = _require_rbf(deformer, self.name)
        A, _ = rbf.interpolation.maps()
        c = rbf.kernel.energy_constant(rbf.dim)
        return sps.csr_array(np.kron(c * A, np.eye(rbf.dim)))


class CentreLaplacianEnergy(Energy):
    """Graph Laplacian ``LᵀL`` over the centres (grid stencil, else k nearest neighbours).

    Parameters
    ----------
    neighbours : int, optional
        ``k`` of the nearest-neighbour graph for scattered centres; default ``3^d - 1``.
        Ignored for grid centres (their 9-/27-point stencil is used).
    """

    name: ClassVar[str] = "rbf-laplacian"

    def __init__(self, neighbours: int | None = None) -> None:
        if neighbours is not None and (isinstance(neighbours, bool) or int(neighbours) < 1):
            raise InputError(f"`neighbours` must be a positive integer, got {neighbours!r}")
        self.neighbours = None if neighbours is None else int(neighbours)

    def laplacian(self, deformer: Deformer) -> sps.csr_array:
        """Scalar ``L`` ``(m, m)`` of the centres of ``deformer``."""
        rbf = _require_rbf(deformer, self.name)
        if rbf.grid_shape is not None:
            from shapeparam.lattice.energies import lattice_laplacian

            return sps.csr_array(lattice_laplacian(rbf.grid_shape))
        k = self.neighbours or 3**rbf.dim - 1
        return knn_laplacian(rbf.control_points, k)

    def part_matrix(self, deformer: Deformer) -> sps.csr_array:
        """``K = LᵀL ⊗ I_d`` ``(m d, m d)``, sparse."""
        L = self.laplacian(deformer)
        return sps.csr_array(sps.kron(L.T @ L, sps.identity(deformer.dim, format="csr")))

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "neighbours": self.neighbours}

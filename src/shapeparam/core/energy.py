r"""The energy interface: a quadratic form on a deformer's parameters.

The paper (Eq. 6) picks, among the deformations meeting the shape parameters, the one minimising

.. math::  E(D) = D^T K D,

with ``D`` the flattened control displacements from the baseline (control major, see
:mod:`shapeparam.core.deformer`).  ``K`` is symmetric positive semi-definite, ``(n_dof, n_dof)``.

An energy may also be *nonlinear* in the local–global sense (as-rigid-as-possible): it then
supplies a linear term ``b(D)`` refreshed at each iterate, so that the quadratic model minimised at
iterate ``k`` is ``DᵀKD − 2 b(Dᵏ)ᵀ D``.  Quadratic energies return ``None`` and are solved in one
step when the parameters are linear.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from .deformer import Deformer

__all__ = ["Energy", "LeastSquares"]


class Energy(ABC):
    """A deformation energy ``E(D) = Dᵀ K D`` on a deformer's parameters.

    Subclasses implement :meth:`part_matrix` for a single (non-composite) deformer; the matrix of
    a composite deformer is the block diagonal of its parts' matrices (restricted to the controls
    of each part that act, where the composite says so in ``part_selections``: a sequence, per
    part, of control indices or ``None`` for all).  Parts that share controls give
    ``part_maps`` instead (per part a sparse ``(n_part_control, n_control)`` map) and
    ``K = Σ P_kᵀ K_k P_k``.  An energy that needs
    structure a deformer does not have (a lattice stencil on an RBF backend) raises
    :class:`~shapeparam.errors.EnergyNotApplicableError` naming both.
    """

    name: ClassVar[str] = "energy"

    @abstractmethod
    def part_matrix(self, deformer: Deformer) -> sps.csr_array:
        """``K`` ``(n_dof, n_dof)`` of one deformer, symmetric positive semi-definite."""

    def matrix(self, deformer: Deformer) -> sps.csr_array:
        """``K`` for ``deformer``: block diagonal over its parts, ``(n_dof, n_dof)``."""
        parts = list(deformer.parts)
        if len(parts) == 1 and parts[0] is deformer:
            return sps.csr_array(self.part_matrix(deformer))
        blocks = [self.matrix(p) for p in parts]
        # parts that share controls: K = sum_k P_k^T K_k P_k (P_k: part control -> control)
        maps = getattr(deformer, "part_maps", None)
        if maps is not None:
            d = deformer.dim
            K = sps.csr_array((deformer.n_dof, deformer.n_dof))
            for Kp, P in zip(blocks, maps):
                Pd = sps.kron(sps.csr_array(P), sps.identity(d, format="csr"), format="csr")
                K = K + Pd.T @ Kp @ Pd
            return sps.csr_array(K)
        # a part may act through a subset of its controls (the others held at zero)
        selections = getattr(deformer, "part_selections", None)
        if selections is not None:
            for k, (p, sel) in enumerate(zip(parts, selections)):
                if sel is not None:
                    dofs = (np.asarray(sel)[:, None] * p.dim + np.arange(p.dim)).ravel()
                    blocks[k] = sps.csr_array(blocks[k][dofs][:, dofs])
        return sps.csr_array(sps.block_diag(blocks, format="csr"))

    @property
    def is_quadratic(self) -> bool:
        """True when ``K`` is the whole energy (no linear term refreshed per iterate)."""
        return True

    def linear_term(self, deformer: Deformer, D: NDArray) -> NDArray | None:
        """Linear term ``b(Dᵏ)`` ``(n_dof,)`` of a local–global energy; ``None`` if quadratic."""
        return None

    def value(self, deformer: Deformer, D: NDArray, K: sps.sparray | None = None) -> float:
        """Energy ``Dᵀ K D`` of control displacements ``D`` ``(n_control, d)``."""
        K = self.matrix(deformer) if K is None else K
        flat = D.reshape(-1)
        return float(flat @ (K @ flat))

    def describe(self) -> dict[str, Any]:
        """A small JSON-able description for reports."""
        return {"name": self.name}


class LeastSquares(Energy):
    """``K = I``: the minimum-norm deformation (paper Eq. 3), for any deformer."""

    name: ClassVar[str] = "least-squares"

    def part_matrix(self, deformer: Deformer) -> sps.csr_array:
        return sps.csr_array(sps.identity(deformer.n_dof, format="csr"))

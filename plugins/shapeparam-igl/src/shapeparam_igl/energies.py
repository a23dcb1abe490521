r"""Energies on the surface of a :class:`~shapeparam_igl.deformer.SurfaceDeformer`.

With ``u = D`` the vertex displacements ``(n, d)`` and ``S``, ``M`` the stiffness and lumped mass
of :mod:`shapeparam_igl.operators`:

``"harmonic"`` — ``K = S ⊗ I_d``
    ``Dᵀ K D = ∫ |∇u|²``: the Dirichlet energy of the displacement field (membrane).  Zero for
    translations.  Point constraints make it spiky (the discrete Green's function of the
    Laplacian is logarithmic): use it with regions (section groups), not isolated pilot points.
``"biharmonic"`` — ``K = S M⁻¹ S ⊗ I_d``
    ``Dᵀ K D = ∫ (Δu)²``: the discrete Laplacian energy (thin plate), smooth around pilot
    points; two-ring sparse.  Zero for translations (and, away from the boundary, linear fields).
``"arap"`` — as-rigid-as-possible, see :mod:`shapeparam_igl.arap`.
"""

from __future__ import annotations

from typing import ClassVar

import scipy.sparse as sps

from shapeparam.core.deformer import Deformer
from shapeparam.core.energy import Energy
from shapeparam.errors import EnergyNotApplicableError

from .deformer import SurfaceDeformer

__all__ = ["BiharmonicEnergy", "HarmonicEnergy", "require_surface"]


def require_surface(deformer: Deformer, energy: str) -> SurfaceDeformer:
    """``deformer`` as a :class:`SurfaceDeformer`, else :class:`EnergyNotApplicableError`."""
    if not isinstance(deformer, SurfaceDeformer):
        raise EnergyNotApplicableError(
            f"energy {energy!r} lives on the surface; deformer "
            f"{getattr(deformer, 'name', type(deformer).__name__)!r} is not the surface deformer"
        )
    return deformer


def _vector(K: sps.sparray, dim: int) -> sps.csr_array:
    return sps.csr_array(sps.kron(K, sps.identity(dim, format="csr"), format="csr"))


class HarmonicEnergy(Energy):
    """Dirichlet energy ``∫|∇u|²`` of the displacement: ``K = S ⊗ I_d`` (cotangent Laplacian)."""

    name: ClassVar[str] = "harmonic"

    def part_matrix(self, deformer: Deformer) -> sps.csr_array:
        surface = require_surface(deformer, self.name)
        return _vector(surface.stiffness, surface.dim)


class BiharmonicEnergy(Energy):
    """Laplacian energy ``∫(Δu)²`` of the displacement: ``K = S M⁻¹ S ⊗ I_d``."""

    name: ClassVar[str] = "biharmonic"

    def part_matrix(self, deformer: Deformer) -> sps.csr_array:
        surface = require_surface(deformer, self.name)
        S = surface.stiffness
        K = S.T @ sps.diags_array(1.0 / surface.mass) @ S
        K = 0.5 * (K + K.T)
        return _vector(sps.csr_array(K), surface.dim)

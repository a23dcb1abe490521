r"""Fold-over detection: the Jacobian determinant of the lattice map itself.

A lattice deformation maps space by :math:`\phi(x) = x + \sum_c N_c(x) D_c`.  Where
:math:`\det \nabla\phi \le 0` the map folds space over itself, and any mesh cell there is
turned inside out — whatever the mesh.  Sampling :math:`\det \nabla\phi` over the lattice boxes
finds a fold before a mesh is written (the paper does not check this).  The derivative is taken by
central differences of the exact map with a step of ``1e-6`` of the box size: the map is a
piecewise cubic polynomial, so the difference error (``~h²``) is far below anything that matters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.deformer import Deformer
from ..errors import InputError
from .deform import tolerant_deformer

__all__ = ["FoldReport", "lattice_jacobian"]


@dataclass(frozen=True)
class FoldReport:
    """Sampled Jacobian determinant of a deformation map.

    Attributes
    ----------
    points : (m, d) ndarray
        Sample points (world frame).
    det : (m,) ndarray
        :math:`\\det \\nabla\\phi` at each.
    """

    points: NDArray
    det: NDArray

    @property
    def min_det(self) -> float:
        """Smallest sampled determinant (1 for the rest map)."""
        return float(self.det.min(initial=np.inf))

    @property
    def folds(self) -> NDArray:
        """Sample points ``(k, d)`` where the map folds (determinant <= 0)."""
        return self.points[self.det <= 0.0]


def _samples(part, per_axis: int) -> NDArray:
    t = (np.arange(per_axis) + 0.5) / per_axis
    axes = np.meshgrid(*([t] * part.dim), indexing="ij")
    local = np.stack(axes, axis=-1).reshape(-1, part.dim) * part.lengths
    return part.origin + local @ part.rotation.T


def lattice_jacobian(deformer: Deformer, D: ArrayLike, *, per_axis: int = 24) -> FoldReport:
    """Sample the Jacobian determinant of the deformation over every lattice box.

    Parameters
    ----------
    deformer : Deformer
        A lattice or a composite with lattice parts.
    D : (n_control, d) array_like
        Control displacements.
    per_axis : int
        Samples per box axis (cell centres of a uniform grid).

    Returns
    -------
    FoldReport
    """
    from ..lattice.lattice import Lattice

    if per_axis < 2:
        raise InputError(f"`per_axis` must be >= 2, got {per_axis}")
    dfm = tolerant_deformer(deformer)
    Dm = dfm.check_parameters(D)
    boxes = [p for p in dfm.parts if isinstance(p, Lattice)]
    if not boxes:
        raise InputError("fold-over detection needs a lattice deformer")
    pts = np.vstack([_samples(p, per_axis) for p in boxes])
    d = dfm.dim
    h = 1e-6 * float(min(p.lengths.min() for p in boxes))
    grad = np.empty((pts.shape[0], d, d))
    for a in range(d):
        e = np.zeros(d)
        e[a] = h
        plus = dfm.embed(pts + e).displacement(Dm)
        minus = dfm.embed(pts - e).displacement(Dm)
        grad[:, :, a] = (plus - minus) / (2 * h)
    grad += np.eye(d)
    return FoldReport(pts, np.linalg.det(grad))

r"""Distances between two point sets (clearances: a wing and a fuselage, a flap and its slot).

Each point of set ``a`` (or of a chosen subset) is paired at set-up with the nearest point of set
``b`` at rest; the values are the deformed pair distances ``‖a_i − b_{j(i)}‖`` — smooth, with
exact gradients, unlike a minimum over all pairs whose argument may jump.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ..core.pointset import PointSet
from ..errors import InputError
from .base import GeometricConstraint, selection
from .kernels import distance, scatter

__all__ = ["PointSetDistance"]


class PointSetDistance(GeometricConstraint):
    """Paired distances from points of ``a`` to their nearest points of ``b`` (at rest).

    Parameters
    ----------
    a, b : PointSet
        Two point sets of the same problem (``problem.point_set(name)``).
    indices : (k,) array_like of int, optional
        Points of ``a`` to pair (default all).
    scaled : bool
    """

    def __init__(
        self, a: PointSet, b: PointSet, *, indices: ArrayLike | None = None, scaled: bool = False
    ) -> None:
        super().__init__(scaled=scaled)
        if not isinstance(a, PointSet) or not isinstance(b, PointSet):
            raise InputError("`a` and `b` must be PointSet objects (problem.point_set(name))")
        ia = np.arange(a.n_points) if indices is None else np.asarray(indices, np.int64).ravel()
        if ia.size == 0:
            raise InputError("`indices` selects no point")
        Sa = selection(ia, a.n_points)
        _, ib = cKDTree(b.points0).query(a.points0[ia])
        self.pairs = np.stack([ia, np.asarray(ib, dtype=np.int64)], axis=1)
        self.sources = [(a.name, Sa), (b.name, selection(self.pairs[:, 1], b.n_points))]

    @property
    def size(self) -> int:
        return int(self.pairs.shape[0])

    def raw_value(self, P: NDArray) -> NDArray:
        k = self.size
        return distance(P[:k], P[k:])[0]

    def raw_jacobian(self, P: NDArray) -> sps.csr_array:
        k = self.size
        _, g = distance(P[:k], P[k:])
        return scatter(g, np.stack([np.arange(k), k + np.arange(k)], axis=1), P.shape[0])

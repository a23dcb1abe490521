"""Shape measures of a benchmark result: roughness and spread of the surface displacement."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from ..geometry import Geometry

__all__ = ["roughness", "spread"]


def _graph_mean(geometry: Geometry) -> sps.csr_array:
    """Row-normalised adjacency of the mesh graph ``(n, n)``: ``(A u)_i`` = mean over neighbours."""
    e = geometry.edges
    n = geometry.n_points
    A = sps.csr_array(
        (np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n)
    )
    deg = np.asarray(A.sum(axis=1)).ravel()
    return sps.csr_array(sps.diags_array(1.0 / np.maximum(deg, 1)) @ A)


def roughness(geometry: Geometry, u: NDArray) -> float:
    """``max |u_i − mean_N(i) u| / max |u_i|`` for displacements ``u`` ``(n, d)``; 0 if still."""
    top = float(np.linalg.norm(u, axis=1).max())
    if top == 0.0:
        return 0.0
    lap = u - _graph_mean(geometry) @ u
    return float(np.linalg.norm(lap, axis=1).max() / top)


def spread(geometry: Geometry, u: NDArray, driven: NDArray) -> float:
    """Displacement-weighted mean distance to the nearest driven vertex, over the diagonal."""
    from scipy.spatial import cKDTree

    mag = np.linalg.norm(u, axis=1)
    if mag.sum() == 0.0:
        return 0.0
    dist, _ = cKDTree(geometry.points[driven]).query(geometry.points)
    diag = float(np.linalg.norm(np.ptp(geometry.points, axis=0)))
    return float((mag * dist).sum() / mag.sum() / diag)

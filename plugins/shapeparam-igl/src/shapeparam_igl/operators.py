r"""Discrete differential operators on a surface (triangles, with libigl) or a polyline.

Every operator is scalar, ``(n, n)``, for the ``n`` vertices; vector fields are handled one
coordinate at a time (``⊗ I_d``).

Stiffness ``S`` (the cotangent Laplacian with libigl's sign flipped)
    Triangles: ``S = -igl.cotmatrix(V, F)``, ``S_ij = -½ (cot α_ij + cot β_ij)`` for an edge
    ``ij``; ``uᵀ S u = ∫ |∇u|²`` for the piecewise-linear interpolant ``u``, so ``S`` is symmetric
    positive semi-definite even where cotangent weights are negative, and ``S 1 = 0``.
    Polylines: the 1D finite-element stiffness, ``w_e = 1/|e|`` per segment.
Lumped mass ``M`` (diagonal)
    Triangles: Voronoi areas (``igl.massmatrix``, mixed Voronoi for obtuse triangles).
    Polylines: half the length of the adjacent segments.

Examples
--------
>>> import numpy as np
>>> S, m = polyline_operators(np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]]), np.array([[0, 1], [1, 2]]))
>>> S.toarray().tolist(), m.tolist()
([[1.0, -1.0, 0.0], [-1.0, 1.5, -0.5], [0.0, -0.5, 0.5]], [0.5, 1.5, 1.0])
"""

from __future__ import annotations

import igl  # at import time: without libigl the registry lists the backend as unavailable
import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from shapeparam.errors import InputError

__all__ = ["polyline_operators", "spokes", "triangle_operators"]


def triangle_operators(points: NDArray, faces: NDArray) -> tuple[sps.csr_array, NDArray]:
    """Stiffness ``S`` ``(n, n)`` and lumped (Voronoi) mass ``(n,)`` of a triangle mesh.

    Raises
    ------
    InputError
        A degenerate (zero-area) face, or a vertex that no face uses (its mass would be zero).
    """
    V = np.ascontiguousarray(points, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.int64)
    area2 = np.asarray(igl.doublearea(V, F)).ravel()
    scale = max(float(np.ptp(V, axis=0).max()), 1e-300)
    bad = np.flatnonzero(~(area2 > 1e-14 * scale**2))
    if bad.size:
        f = int(bad[0])
        raise InputError(f"face {f} (vertices {F[f].tolist()}) is degenerate: zero area")
    used = np.zeros(V.shape[0], dtype=bool)
    used[F.ravel()] = True
    if not used.all():
        v = int(np.flatnonzero(~used)[0])
        raise InputError(
            f"vertex {v} belongs to no face; the surface backend needs every vertex "
            "in the triangulation"
        )
    S = -sps.csr_array(igl.cotmatrix(V, F))
    mass = np.asarray(igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI).diagonal()).ravel()
    return S, mass


def polyline_operators(points: NDArray, edges: NDArray) -> tuple[sps.csr_array, NDArray]:
    """Stiffness ``S`` ``(n, n)`` (weights ``1/|e|``) and lumped mass ``(n,)`` of a polyline.

    Raises
    ------
    InputError
        A zero-length segment, or a vertex on no segment.
    """
    n = points.shape[0]
    i, j = edges[:, 0], edges[:, 1]
    length = np.linalg.norm(points[i] - points[j], axis=1)
    scale = max(float(np.ptp(points, axis=0).max()), 1e-300)
    bad = np.flatnonzero(~(length > 1e-14 * scale))
    if bad.size:
        e = int(bad[0])
        raise InputError(f"segment {e} (vertices {edges[e].tolist()}) has zero length")
    w = 1.0 / length
    rows = np.concatenate([i, j, i, j])
    cols = np.concatenate([j, i, i, j])
    vals = np.concatenate([-w, -w, w, w])
    S = sps.csr_array((vals, (rows, cols)), shape=(n, n))
    mass = np.zeros(n)
    np.add.at(mass, i, 0.5 * length)
    np.add.at(mass, j, 0.5 * length)
    if (mass == 0).any():
        v = int(np.flatnonzero(mass == 0)[0])
        raise InputError(f"vertex {v} is on no segment of the polyline")
    return S, mass


def spokes(S: sps.csr_array) -> tuple[NDArray, NDArray]:
    """Undirected edges ``(e, 2)`` (``i < j``) and their weights ``w_ij = -S_ij`` ``(e,)``."""
    upper = sps.triu(sps.coo_array(S), k=1).tocoo()
    keep = upper.data != 0.0
    edges = np.stack([upper.row[keep], upper.col[keep]], axis=1).astype(np.int64)
    return edges, -upper.data[keep]

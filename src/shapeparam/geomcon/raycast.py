r"""Rays onto a discrete surface: where a line through a point meets the triangles (or segments).

The hit of a ray on triangle ``(a, b, c)`` is ``h = (1-u-v) a + u b + v c`` with barycentric
``(u, v)`` found at set-up (Möller–Trumbore in 3D, a 2×2 solve per segment in 2D).  Keeping the
weights fixed, the hit is a *linear* function of the surface vertices, so constraints measured at
hits have exact derivatives with respect to the surface: a row of a sparse matrix ``S`` with the
weights in the columns of the triangle's vertices.  (This is the discrete analogue of pyGeo's
projection of constraint points onto the surface, which are then carried by the deformation.)
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry

__all__ = ["elements", "hit_matrix", "line_hits"]


def elements(geometry: Geometry) -> NDArray:
    """The surface elements: triangles ``(m, 3)`` in 3D, segments ``(m, 2)`` in 2D."""
    if geometry.dim == 3:
        if geometry.faces is None or len(geometry.faces) == 0:
            raise InputError(f"geometry {geometry.name!r} has no triangles to project onto")
        return np.asarray(geometry.faces)
    n = geometry.n_points
    seg = np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)
    if geometry.closed:
        seg = np.vstack([seg, [[n - 1, 0]]])
    return seg


def _hits_3d(T: NDArray, tri: NDArray, o: NDArray, d: NDArray) -> tuple[NDArray, ...]:
    a, b, c = T[tri[:, 0]], T[tri[:, 1]], T[tri[:, 2]]
    e1, e2 = b - a, c - a
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-14 * (np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1) + 1e-300)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = o - a
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ d) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    tol = 1e-12
    ok &= (u >= -tol) & (v >= -tol) & (u + v <= 1 + tol)
    idx = np.flatnonzero(ok)
    return idx, t[idx], np.stack([1 - u[idx] - v[idx], u[idx], v[idx]], axis=1)


def _hits_2d(T: NDArray, seg: NDArray, o: NDArray, d: NDArray) -> tuple[NDArray, ...]:
    a, b = T[seg[:, 0]], T[seg[:, 1]]
    e = b - a
    # o + t d = a + s e  ->  [d, -e] [t, s]^T = a - o
    det = d[0] * (-e[:, 1]) - d[1] * (-e[:, 0])
    ok = np.abs(det) > 1e-14 * (np.linalg.norm(e, axis=1) + 1e-300)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    r = a - o
    t = (r[:, 0] * (-e[:, 1]) - r[:, 1] * (-e[:, 0])) * inv
    s = (d[0] * r[:, 1] - d[1] * r[:, 0]) * inv
    tol = 1e-12
    ok &= (s >= -tol) & (s <= 1 + tol)
    idx = np.flatnonzero(ok)
    return idx, t[idx], np.stack([1 - s[idx], s[idx]], axis=1)


def line_hits(
    geometry: Geometry,
    origins: ArrayLike,
    direction: ArrayLike,
) -> list[tuple[NDArray, NDArray, NDArray]]:
    """All intersections of the lines ``o + t d`` with the surface.

    Parameters
    ----------
    geometry : Geometry
        A triangulated 3D surface or a 2D polyline.
    origins : (r, d) array_like
    direction : (d,) array_like
        Not necessarily unit; ``t`` is measured in its units.

    Returns
    -------
    list of (elements (h,), t (h,), weights (h, 3 or 2))
        Per line: hit element indices, line parameters and barycentric weights.
    """
    T = geometry.points
    dim = geometry.dim
    o = np.asarray(origins, dtype=np.float64).reshape(-1, dim)
    d = np.asarray(direction, dtype=np.float64).reshape(-1)
    if d.size != dim or not np.isfinite(d).all() or np.linalg.norm(d) == 0:
        raise InputError(f"`direction` must be a nonzero {dim}D vector, got {direction!r}")
    el = elements(geometry)
    fn = _hits_3d if dim == 3 else _hits_2d
    return [fn(T, el, oi, d) for oi in o]


def hit_matrix(
    geometry: Geometry,
    origins: ArrayLike,
    direction: ArrayLike,
    *,
    side: str = "both",
    what: str = "station",
) -> tuple[sps.csr_array, NDArray]:
    """Sparse barycentric rows of the nearest hits on each side of each origin.

    Parameters
    ----------
    geometry : Geometry
    origins : (r, d) array_like
    direction : (d,) array_like
    side : {"both", "forward", "backward"}
        ``"both"``: two rows per origin, the nearest hit along ``+direction`` then along
        ``-direction`` (e.g. upper then lower skin); otherwise one row.
    what : str
        Word naming an origin in error messages.

    Returns
    -------
    S : (r or 2 r, n) csr_array
        ``S @ T`` are the hit points on a surface ``T`` ``(n, d)`` of the same connectivity.
    hits : (r or 2 r, d) ndarray
        The hit points on the baseline.

    Raises
    ------
    InputError
        A line that misses the surface on a requested side; the message names the origin.
    """
    if side not in ("both", "forward", "backward"):
        raise InputError(f"`side` must be 'both', 'forward' or 'backward', got {side!r}")
    o = np.asarray(origins, dtype=np.float64).reshape(-1, geometry.dim)
    el = elements(geometry)
    rows, cols, vals = [], [], []
    r = 0
    for i, (idx, t, w) in enumerate(line_hits(geometry, o, direction)):
        wanted = {"both": (1, -1), "forward": (1,), "backward": (-1,)}[side]
        for sgn in wanted:
            mask = sgn * t > 1e-12
            if not mask.any():
                word = "forward" if sgn > 0 else "backward"
                raise InputError(
                    f"{what} {i} at {o[i].tolist()}: the line along "
                    f"{np.asarray(direction).tolist()} does not meet the surface "
                    f"{word}"
                )
            k = np.flatnonzero(mask)[np.argmin(sgn * t[mask])]
            rows += [r] * el.shape[1]
            cols += list(el[idx[k]])
            vals += list(w[k])
            r += 1
    S = sps.csr_array((vals, (rows, cols)), shape=(r, geometry.n_points))
    S.sum_duplicates()
    return S, np.asarray(S @ geometry.points)

"""Automatic choice of RBF centres: a regular grid around a geometry, or a subset of its vertices.

Examples
--------
>>> import numpy as np
>>> grid_centres(np.array([[0.0, 0.0], [1.0, 2.0]]), (2, 3), padding=0.0).tolist()
[[0.0, 0.0], [0.0, 1.0], [0.0, 2.0], [1.0, 0.0], [1.0, 1.0], [1.0, 2.0]]
>>> farthest_point_indices(np.array([[0.0], [1.0], [0.4], [0.9]]), 2).tolist()
[0, 1]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shapeparam.errors import InputError

__all__ = ["farthest_point_indices", "grid_centres", "grid_shape"]


def grid_shape(shape: int | Sequence[int], dim: int) -> tuple[int, ...]:
    """Validate a grid shape (an int means the same count on every axis), each entry >= 2."""
    raw = (shape,) * dim if np.isscalar(shape) else tuple(shape)  # type: ignore[arg-type]
    if len(raw) != dim:
        raise InputError(f"`grid_shape` must have {dim} entries (dimension {dim}), got {raw}")
    out = []
    for s in raw:
        if isinstance(s, bool) or not float(s).is_integer() or int(s) < 2:
            raise InputError(f"`grid_shape` entries must be integers >= 2, got {raw}")
        out.append(int(s))
    return tuple(out)


def grid_centres(points: ArrayLike, shape: int | Sequence[int], padding: float = 0.1) -> NDArray:
    """Regular grid of centres over the padded bounding box of ``points``.

    Parameters
    ----------
    points : (n, d) array_like
        The geometry the grid must cover.
    shape : int or sequence of d int
        Centres per axis (>= 2).
    padding : float
        Margin on both sides of every axis as a fraction of the largest extent (>= 0), as for
        the lattice.  An axis along which the points are flat (and ``padding`` is 0) gets a
        margin of 5% of the largest extent, so the grid planes stay distinct.

    Returns
    -------
    (prod(shape), d) ndarray
        Centres in C order over the grid axes.
    """
    pts = np.asarray(points, dtype=np.float64)
    d = pts.shape[1]
    dims = grid_shape(shape, d)
    if not np.isfinite(padding) or padding < 0:
        raise InputError(f"`padding` must be a nonnegative number, got {padding!r}")
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    extent = float((hi - lo).max())
    if extent == 0.0:
        raise InputError("`points` have zero extent: cannot lay a grid of centres around them")
    margin = np.full(d, padding * extent)
    flat = (hi - lo) + 2 * margin <= 1e-9 * extent
    margin[flat] = 0.05 * extent  # a flat axis still needs distinct grid planes
    axes = [np.linspace(lo[i] - margin[i], hi[i] + margin[i], dims[i]) for i in range(d)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def farthest_point_indices(points: ArrayLike, n: int, start: int | None = None) -> NDArray:
    """Greedy farthest-point subset of ``points``: well spread, deterministic.

    Parameters
    ----------
    points : (n_points, d) array_like
    n : int
        Number of indices wanted, ``1 <= n <= n_points``.
    start : int, optional
        First index; default the point farthest from the centroid.

    Returns
    -------
    (n,) int64 ndarray
        Each index is the point farthest (Euclidean) from those chosen before it.
    """
    pts = np.asarray(points, dtype=np.float64)
    m = pts.shape[0]
    if isinstance(n, bool) or not float(n).is_integer() or not 1 <= int(n) <= m:
        raise InputError(f"`n_centres` must be an integer in 1..{m}, got {n!r}")
    n = int(n)
    if start is None:
        start = int(np.argmax(((pts - pts.mean(axis=0)) ** 2).sum(axis=1)))
    chosen = np.empty(n, dtype=np.int64)
    chosen[0] = start
    dist = ((pts - pts[start]) ** 2).sum(axis=1)
    for k in range(1, n):
        nxt = int(np.argmax(dist))
        chosen[k] = nxt
        np.minimum(dist, ((pts - pts[nxt]) ** 2).sum(axis=1), out=dist)
    return chosen

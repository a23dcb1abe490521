r"""Small geometric functions on plain arrays, each with its exact gradient.

Gradients are returned per input point, ``(t, k, d)`` for ``t`` items of ``k`` points each, so
that callers scatter them into sparse jacobians.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

__all__ = ["distance", "menger", "scatter", "signed_area", "signed_volume"]


def scatter(
    grads: NDArray,
    index: NDArray,
    n_points: int,
    *,
    row: NDArray | None = None,
    n_rows: int | None = None,
) -> sps.csr_array:
    """Assemble per-item gradients into a sparse jacobian.

    Parameters
    ----------
    grads : (t, k, d) ndarray
        Gradient of item ``r`` with respect to its ``k`` points.
    index : (t, k) ndarray of int
        Support-point index of each of those points.
    n_points : int
        Number of support points (columns are ``n_points * d``).
    row : (t,) ndarray of int, optional
        Output row of each item (default ``arange(t)``; repeated rows are summed).
    n_rows : int, optional

    Returns
    -------
    (n_rows, n_points d) csr_array
    """
    t, k, d = grads.shape
    row = np.arange(t) if row is None else np.asarray(row)
    n_rows = t if n_rows is None else n_rows
    r = np.repeat(row, k * d)
    c = (index[:, :, None] * d + np.arange(d)).reshape(-1)
    J = sps.csr_array((grads.reshape(-1), (r, c)), shape=(n_rows, n_points * d))
    J.sum_duplicates()
    return J


def distance(a: NDArray, b: NDArray) -> tuple[NDArray, NDArray]:
    """``‖a − b‖`` for ``(t, d)`` pairs; gradients ``(t, 2, d)`` (w.r.t. a, b)."""
    diff = a - b
    r = np.linalg.norm(diff, axis=1)
    u = diff / np.where(r > 0, r, 1.0)[:, None]
    return r, np.stack([u, -u], axis=1)


def signed_volume(P: NDArray, tris: NDArray) -> tuple[float, NDArray]:
    """Signed volume ``Σ a·(b×c)/6`` of oriented triangles ``tris`` ``(t, 3)`` over points
    ``P`` ``(n, 3)``; gradient ``(n, 3)``."""
    a, b, c = P[tris[:, 0]], P[tris[:, 1]], P[tris[:, 2]]
    vol = float(np.einsum("ij,ij->", a, np.cross(b, c))) / 6.0
    g = np.zeros_like(P)
    np.add.at(g, tris[:, 0], np.cross(b, c) / 6.0)
    np.add.at(g, tris[:, 1], np.cross(c, a) / 6.0)
    np.add.at(g, tris[:, 2], np.cross(a, b) / 6.0)
    return vol, g


def signed_area(P: NDArray, edges: NDArray) -> tuple[float, NDArray]:
    """Signed area ``½ Σ (x_a y_b − x_b y_a)`` of oriented edges ``(t, 2)`` over 2D points
    ``P`` ``(n, 2)``; gradient ``(n, 2)``."""
    a, b = P[edges[:, 0]], P[edges[:, 1]]
    area = 0.5 * float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))
    g = np.zeros_like(P)
    np.add.at(g, edges[:, 0], 0.5 * np.stack([b[:, 1], -b[:, 0]], axis=1))
    np.add.at(g, edges[:, 1], 0.5 * np.stack([-a[:, 1], a[:, 0]], axis=1))
    return area, g


def _cross_norm(u: NDArray, v: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """``|u × v|`` and its gradients w.r.t. u and v, for 2D or 3D ``(t, d)``."""
    if u.shape[1] == 2:
        c = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
        s = np.sign(c)
        gu = s[:, None] * np.stack([v[:, 1], -v[:, 0]], axis=1)
        gv = s[:, None] * np.stack([-u[:, 1], u[:, 0]], axis=1)
        return np.abs(c), gu, gv
    c = np.cross(u, v)
    n = np.linalg.norm(c, axis=1)
    ch = c / np.where(n > 0, n, 1.0)[:, None]
    return n, np.cross(v, ch), np.cross(ch, u)


def menger(p0: NDArray, p1: NDArray, p2: NDArray) -> tuple[NDArray, NDArray]:
    r"""Menger curvature ``κ = 2|u × v| / (|u| |v| |w|)`` of point triples ``(t, d)``: the
    inverse radius of the circle through them (``u = p1 − p0``, ``v = p2 − p0``,
    ``w = p2 − p1``).  Gradients ``(t, 3, d)`` w.r.t. ``p0, p1, p2``."""
    u, v, w = p1 - p0, p2 - p0, p2 - p1
    A2, gAu, gAv = _cross_norm(u, v)
    lu, lv, lw = (np.linalg.norm(x, axis=1) for x in (u, v, w))
    L = lu * lv * lw
    kappa = 2.0 * A2 / L
    k = kappa[:, None]
    gu = 2.0 * gAu / L[:, None] - k * u / lu[:, None] ** 2
    gv = 2.0 * gAv / L[:, None] - k * v / lv[:, None] ** 2
    gw = -k * w / lw[:, None] ** 2
    return kappa, np.stack([-gu - gv, gu - gw, gv + gw], axis=1)

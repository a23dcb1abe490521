"""Compiled projected-Newton inversion of a B-spline volume, one point per loop iteration.

The same iteration as :func:`shapeparam.lattice.inversion._newton` (the numpy version, which
stays the reference and the fallback), written per point for numba: basis functions and their
derivatives by the Cox-de Boor recursion on each axis's clamped knots, the map and its Jacobian
over the point's window, a 2x2 or 3x3 solve, the step projected onto ``[0, 1]^d``.  Used when
numba is importable (``shapeparam[fast]``); :func:`available` says whether it is.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["available", "newton"]

_KERNEL = None
_FAILED = False


def _build():
    import numba

    @numba.njit(cache=True)
    def basis(span, x, p, knots, out, left, right):
        out[0] = 1.0
        for j in range(1, p + 1):
            left[j] = x - knots[span + 1 - j]
            right[j] = knots[span + j] - x
            saved = 0.0
            for r in range(j):
                temp = out[r] / (right[r + 1] + left[j - r])
                out[r] = saved + right[r + 1] * temp
                saved = left[j - r] * temp
            out[j] = saved

    @numba.njit(cache=True)
    def axis(x, p, n, knots, values, dvalues, low, left, right):
        # span: last knot <= x, clipped to p .. n - 1 (x = 1 in the last span)
        lo, hi = p, n - 1
        if x >= knots[n]:
            span = n - 1
        else:
            while lo < hi:
                mid = (lo + hi + 1) // 2
                if knots[mid] <= x:
                    lo = mid
                else:
                    hi = mid - 1
            span = lo
        basis(span, x, p, knots, values, left, right)
        if p >= 1:
            basis(span, x, p - 1, knots, low, left, right)
        for r in range(p + 1):
            i = span - p + r
            d = 0.0
            if r >= 1:
                den = knots[i + p] - knots[i]
                if den > 0:
                    d += p * low[r - 1] / den
            if r <= p - 1:
                den = knots[i + p + 1] - knots[i + 1]
                if den > 0:
                    d -= p * low[r] / den
            dvalues[r] = d
        return span - p

    @numba.njit(cache=True)
    def newton(x, u, knots, degrees, shape, points, tol, bounded, max_iter, dist, det):
        m, d = x.shape
        pmax = 0
        for a in range(d):
            pmax = max(pmax, degrees[a])
        vals = np.empty((d, pmax + 1))
        dvals = np.empty((d, pmax + 1))
        first = np.empty(d, dtype=np.int64)
        low = np.empty(pmax + 1)
        left = np.empty(pmax + 1)
        right = np.empty(pmax + 1)
        X = np.empty(d)
        J = np.empty((d, d))
        for q in range(m):
            for it in range(max_iter + 1):
                for a in range(d):
                    t = u[q, a]
                    if bounded:
                        t = min(max(t, 0.0), 1.0)
                    first[a] = axis(
                        t, degrees[a], shape[a], knots[a], vals[a], dvals[a], low, left, right
                    )
                X[:] = 0.0
                J[:, :] = 0.0
                if d == 2:
                    for i in range(degrees[0] + 1):
                        for j in range(degrees[1] + 1):
                            c = (first[0] + i) * shape[1] + first[1] + j
                            w = vals[0, i] * vals[1, j]
                            w0 = dvals[0, i] * vals[1, j]
                            w1 = vals[0, i] * dvals[1, j]
                            for k in range(d):
                                P = points[c, k]
                                X[k] += w * P
                                J[k, 0] += w0 * P
                                J[k, 1] += w1 * P
                else:
                    for i in range(degrees[0] + 1):
                        for j in range(degrees[1] + 1):
                            vij = vals[0, i] * vals[1, j]
                            dij0 = dvals[0, i] * vals[1, j]
                            dij1 = vals[0, i] * dvals[1, j]
                            base = ((first[0] + i) * shape[1] + first[1] + j) * shape[2]
                            for q3 in range(degrees[2] + 1):
                                c = base + first[2] + q3
                                w = vij * vals[2, q3]
                                w0 = dij0 * vals[2, q3]
                                w1 = dij1 * vals[2, q3]
                                w2 = vij * dvals[2, q3]
                                for k in range(3):
                                    P = points[c, k]
                                    X[k] += w * P
                                    J[k, 0] += w0 * P
                                    J[k, 1] += w1 * P
                                    J[k, 2] += w2 * P
                r0 = x[q, 0] - X[0]
                r1 = x[q, 1] - X[1]
                r2 = x[q, 2] - X[2] if d == 3 else 0.0
                dist[q] = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
                if d == 2:
                    dt = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
                else:
                    dt = (
                        J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
                        - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
                        + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0])
                    )
                det[q] = dt
                if dist[q] <= tol or it == max_iter or dt == 0.0:
                    break
                if d == 2:
                    du0 = (J[1, 1] * r0 - J[0, 1] * r1) / dt
                    du1 = (-J[1, 0] * r0 + J[0, 0] * r1) / dt
                    du2 = 0.0
                else:
                    du0 = (
                        r0 * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
                        - J[0, 1] * (r1 * J[2, 2] - J[1, 2] * r2)
                        + J[0, 2] * (r1 * J[2, 1] - J[1, 1] * r2)
                    ) / dt
                    du1 = (
                        J[0, 0] * (r1 * J[2, 2] - J[1, 2] * r2)
                        - r0 * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
                        + J[0, 2] * (J[1, 0] * r2 - r1 * J[2, 0])
                    ) / dt
                    du2 = (
                        J[0, 0] * (J[1, 1] * r2 - r1 * J[2, 1])
                        - J[0, 1] * (J[1, 0] * r2 - r1 * J[2, 0])
                        + r0 * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0])
                    ) / dt
                moved = 0.0
                for a in range(d):
                    step = du0 if a == 0 else (du1 if a == 1 else du2)
                    new = u[q, a] + step
                    if bounded:
                        new = min(max(new, 0.0), 1.0)
                    moved = max(moved, abs(new - u[q, a]))
                    u[q, a] = new
                if moved <= 1e-15:
                    break

    return newton


def available() -> bool:
    """Whether the compiled kernel can be used (numba importable and compiling)."""
    global _KERNEL, _FAILED
    if _KERNEL is None and not _FAILED:
        try:
            _KERNEL = _build()
        except Exception:  # noqa: BLE001 -- numba missing or broken: the numpy path is used
            _FAILED = True
    return _KERNEL is not None


def newton(
    x: NDArray,
    u0: NDArray,
    knots: Sequence[NDArray],
    degrees: Sequence[int],
    shape: Sequence[int],
    points: NDArray,
    tol: float,
    bounded: bool,
    max_iter: int,
) -> tuple[NDArray, NDArray, NDArray]:
    """Projected Newton for every point; returns ``u`` ``(m, d)``, distance and det J ``(m,)``."""
    if not available():
        raise RuntimeError("the compiled Newton kernel is not available (numba)")
    m, d = x.shape
    width = max(len(k) for k in knots)
    K = np.zeros((d, width))
    for a, k in enumerate(knots):
        K[a, : len(k)] = k
        K[a, len(k) :] = 1.0
    u = np.ascontiguousarray(u0, dtype=np.float64).copy()
    dist = np.empty(m)
    det = np.empty(m)
    _KERNEL(
        np.ascontiguousarray(x, dtype=np.float64),
        u,
        K,
        np.asarray(degrees, dtype=np.int64),
        np.asarray(shape, dtype=np.int64),
        np.ascontiguousarray(points, dtype=np.float64),
        float(tol),
        bool(bounded),
        int(max_iter),
        dist,
        det,
    )
    return u, dist, det

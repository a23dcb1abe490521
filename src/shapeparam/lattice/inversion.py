r"""The tensor-product spline map of a rest control grid, and its inversion (point embedding).

A rest lattice with control points :math:`P_{ijk}` and per-axis bases :math:`N^a` maps
parameters :math:`u \in [0, 1]^d` to space,

.. math:: X(u) = \sum_{ijk} N^0_i(u_0)\, N^1_j(u_1)\, N^2_k(u_2)\, P_{ijk},

the trivariate (bivariate in 2D) spline volume of the grid.  Embedding a point :math:`x` means
solving :math:`X(u) = x`.  :func:`invert` does it with Newton's method,

.. math:: u \leftarrow \Pi_{[0,1]^d}\big(u + J(u)^{-1} (x - X(u))\big),
          \qquad J = \partial X / \partial u,

started from the nearest sample of a pre-sampled parameter grid (a KD-tree query) and projected
onto the parameter bounds.  A point is embedded when :math:`|X(u) - x| \le` ``tol``; every other
point is reported with its distance to the block (outside) or as lying where the block folds
(:math:`\det J \le 0`).

Functions
---------
evaluate_map
    ``X(u)`` and, on request, ``J(u)`` for parameters ``(m, d)``.
invert
    Parameters of points, with the failures.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .bases import AxisBasis

__all__ = ["CHUNK", "MAX_NEWTON", "Inversion", "evaluate_map", "invert", "sample_grid"]

#: points per chunk of a map evaluation (bounds the (m, Π w, d) gathers to ~20 MB)
CHUNK = 16384
#: Newton iterations before a point is declared not embeddable
MAX_NEWTON = 40
#: a residual below ``NEAR * size`` converges in one more Newton step (quadratic convergence:
#: ``e' ~ e^2 / size``), so that step is only verified, without a Jacobian
NEAR = 1e-7
EMBED_SCALE = 1e-12  # tol / size of the callers (see curvilinear.EMBED_RTOL)
#: starts tried for a point whose first Newton run fails (nearest samples of the KD-tree)
RESTARTS = 8


def _outer(factors: Sequence[NDArray]) -> NDArray:
    out = factors[0]
    for f in factors[1:]:
        out = (out[:, :, None] * f[:, None, :]).reshape(out.shape[0], -1)
    return out


def _window_offsets(widths: Sequence[int], shape: Sequence[int]) -> NDArray:
    """Flat C-order offsets ``(Π w_a,)`` of a window's controls from its first control."""
    offs = np.zeros(1, dtype=np.int64)
    for w, n in zip(widths, shape):
        offs = (offs[:, None] * n + np.arange(w)[None, :]).ravel()
    return offs


def evaluate_map(
    u: NDArray,
    axes: Sequence[AxisBasis],
    points: NDArray,
    *,
    jacobian: bool = False,
    clip: bool = True,
) -> tuple[NDArray, NDArray | None]:
    """The spline map ``X(u)`` of control points and its Jacobian.

    Parameters
    ----------
    u : (m, d) ndarray
        Parameters.
    axes : sequence of d AxisBasis
        Per-axis bases (``axes[a].n`` controls on axis ``a``).
    points : (Π n_a, d) ndarray
        Control points, C order over the axes.
    jacobian : bool
        Also return ``J`` ``(m, d, d)``, ``J[:, :, a] = dX/du_a``.
    clip : bool
        Clip parameters to ``[0, 1]`` (else the end pieces extend).

    Returns
    -------
    X : (m, d) ndarray
    J : (m, d, d) ndarray or None
    """
    m, d = u.shape
    shape = [b.n for b in axes]
    offsets = _window_offsets([b.width for b in axes], shape)
    X = np.empty((m, points.shape[1]))
    J = np.empty((m, points.shape[1], d)) if jacobian else None
    for c0 in range(0, m, CHUNK):
        c1 = min(m, c0 + CHUNK)
        ev = [b.evaluate(u[c0:c1, a], derivative=jacobian, clip=clip) for a, b in enumerate(axes)]
        base = ev[0][1]
        for a in range(1, d):
            base = base * shape[a] + ev[a][1]
        rows = [_outer([e[0] for e in ev])]
        if J is not None:
            rows += [_outer([e[2] if b == a else e[0] for b, e in enumerate(ev)]) for a in range(d)]
        F = np.stack(rows, axis=1)  # (k, 1 [+ d], W)
        k, R, W = F.shape
        out = np.empty((k, R, points.shape[1]))
        # points sharing a window share its controls: one GEMM per window
        order = np.argsort(base, kind="stable")
        keys = base[order]
        bounds = np.concatenate([[0], np.flatnonzero(np.diff(keys)) + 1, [k]])
        for s, e in itertools.pairwise(bounds):
            sel = order[s:e]
            P = points[keys[s] + offsets]  # (W, d)
            out[sel] = (F[sel].reshape(-1, W) @ P).reshape(e - s, R, -1)
        X[c0:c1] = out[:, 0]
        if J is not None:
            J[c0:c1] = out[:, 1:].transpose(0, 2, 1)
    return X, J


def sample_grid(axes: Sequence[AxisBasis], per_cell: int = 4, limit: int = 60_000) -> NDArray:
    """Parameters ``(s, d)`` of a tensor sample grid: ``per_cell`` samples per control interval
    on every axis, coarsened to at most ``limit`` samples."""
    counts = np.array([per_cell * max(1, b.n - 1) + 1 for b in axes], dtype=np.float64)
    total = counts.prod()
    if total > limit:
        counts = np.maximum(3, np.floor(counts * (limit / total) ** (1.0 / len(axes))))
    ticks = [np.linspace(0.0, 1.0, int(c)) for c in counts]
    mesh = np.meshgrid(*ticks, indexing="ij")
    return np.stack([g.ravel() for g in mesh], axis=1)


@dataclass
class Inversion:
    """Result of :func:`invert`.

    Attributes
    ----------
    u : (n, d) ndarray
        Parameters of every point (the best iterate for those that failed).
    distance : (n,) ndarray
        ``|X(u) - x|`` at ``u``.
    embedded : (n,) bool ndarray
        ``distance <= tol``.
    folded : (n,) bool ndarray
        Not embedded, with ``det J <= 0`` (or singular) at the last iterate.
    iterations : int
        Newton iterations of the longest-running point.
    """

    u: NDArray
    distance: NDArray
    embedded: NDArray
    folded: NDArray
    iterations: int


def _newton(
    x: NDArray,
    u: NDArray,
    axes: Sequence[AxisBasis],
    points: NDArray,
    tol: float,
    bounded: bool,
    near: float,
) -> tuple[NDArray, NDArray, NDArray, int]:
    """Projected Newton from ``u`` ``(m, d)``; returns ``u``, distance, det J, iterations.

    A point whose residual is below ``near`` (where one more step converges quadratically to
    well below ``tol``) takes that step and is then only *verified*: its next evaluation needs
    no Jacobian.  A verification that fails sends the point back to Newton.
    """
    m, _d = u.shape
    u = u.copy()
    dist = np.full(m, np.inf)
    det = np.ones(m)
    todo = np.arange(m)
    verify = np.zeros(0, dtype=np.int64)
    iterations = 0
    for it in range(MAX_NEWTON + 1):
        if verify.size:
            X, _ = evaluate_map(u[verify], axes, points, clip=bounded)
            r = x[verify] - X
            dist[verify] = np.sqrt(np.einsum("kc,kc->k", r, r))
            todo = np.union1d(todo, verify[dist[verify] > tol])
            verify = verify[:0]
        if todo.size == 0:
            break
        X, J = evaluate_map(u[todo], axes, points, jacobian=True, clip=bounded)
        r = x[todo] - X
        dist[todo] = np.sqrt(np.einsum("kc,kc->k", r, r))
        det[todo] = np.linalg.det(J)
        if it == MAX_NEWTON:
            break
        keep = (dist[todo] > tol) & (np.abs(det[todo]) > 0.0)
        todo, J, r = todo[keep], J[keep], r[keep]
        if todo.size == 0:
            break
        iterations = it + 1
        du = np.linalg.solve(J, r[:, :, None])[:, :, 0]
        new = u[todo] + du
        if bounded:
            np.clip(new, 0.0, 1.0, out=new)
        moved = np.abs(new - u[todo]).max(axis=1) > 1e-15
        u[todo] = new
        close = moved & (dist[todo] <= near)
        verify = todo[close]
        todo = todo[moved & ~close]  # a projected step that does not move: the point is stuck
    return u, dist, det, iterations


def _solve(
    x: NDArray,
    u0: NDArray,
    axes: Sequence[AxisBasis],
    points: NDArray,
    tol: float,
    bounded: bool,
    near: float,
    compiled: bool,
) -> tuple[NDArray, NDArray, NDArray, int]:
    """Projected Newton from ``u0``: the compiled kernel when asked and available, else numpy."""
    if compiled and x.shape[0] and all(b.kind in ("bspline", "bernstein") for b in axes):
        from . import _newton_jit

        if _newton_jit.available():
            u, dist, det = _newton_jit.newton(
                x,
                u0,
                [b.knots for b in axes],
                [b.polynomial_degree for b in axes],
                [b.n for b in axes],
                points,
                tol,
                bounded,
                MAX_NEWTON,
            )
            return u, dist, det, MAX_NEWTON
    return _newton(x, u0, axes, points, tol, bounded, near)


def invert(
    x: NDArray,
    axes: Sequence[AxisBasis],
    points: NDArray,
    tree,
    samples: NDArray,
    *,
    tol: float,
    bounded: bool = True,
    orientation: float = 1.0,
    sample_jacobians: tuple[NDArray, NDArray] | None = None,
    compiled: bool = True,
) -> Inversion:
    """Parameters of points ``x`` ``(n, d)`` in the spline map of ``points``.

    Parameters
    ----------
    x : (n, d) ndarray
        Points to embed.
    axes : sequence of d AxisBasis
        Bases of the rest map.
    points : (Π n_a, d) ndarray
        Rest control points, C order.
    tree : scipy.spatial.cKDTree
        Over ``X(samples)``.
    samples : (s, d) ndarray
        The sampled parameters.
    tol : float
        Absolute distance below which a point is embedded.
    bounded : bool
        Keep parameters in ``[0, 1]^d`` (False: the map's end pieces extend, Blender-style).
    orientation : float
        Sign of ``det J`` of the rest map (``+1`` right-handed, ``-1`` left-handed block).
    sample_jacobians : ((s, d), (s, d, d)) ndarrays, optional
        ``X`` and ``J`` at the samples: the start is then one Newton step from the nearest
        sample instead of the sample itself.
    compiled : bool
        Use the numba kernel of :mod:`shapeparam.lattice._newton_jit` when numba is installed
        (same iteration; the numpy one is the fallback).  Every axis must be a B-spline or
        Bernstein basis (rest maps always are).

    Returns
    -------
    Inversion
    """
    _n, _d = x.shape
    near = NEAR * tol / EMBED_SCALE
    _, nearest = tree.query(x)
    u0 = samples[nearest]
    fast = compiled and all(b.kind in ("bspline", "bernstein") for b in axes)
    if sample_jacobians is not None and not fast:  # a first Newton step from the sample
        Xs, Js = sample_jacobians
        det0 = np.linalg.det(Js[nearest])
        ok = orientation * det0 > 0
        step = np.zeros_like(u0)
        step[ok] = np.linalg.solve(Js[nearest[ok]], (x[ok] - Xs[nearest[ok]])[:, :, None])[:, :, 0]
        u0 = u0 + step
        if bounded:
            np.clip(u0, 0.0, 1.0, out=u0)
    u, dist, det, iters = _solve(x, u0, axes, points, tol, bounded, near, compiled)
    failed = np.flatnonzero(dist > tol)
    if bounded:  # stuck on a bound: outside the block; only interior failures are retried
        interior = ((u[failed] > 0.0) & (u[failed] < 1.0)).all(axis=1)
        failed = failed[interior]
    if failed.size and samples.shape[0] > 1:
        k = min(RESTARTS, samples.shape[0])
        _, starts = tree.query(x[failed], k=k)
        for j in range(1, k):
            again = dist[failed] > tol
            if not again.any():
                break
            idx = failed[again]
            u2, d2, det2, it2 = _solve(
                x[idx], samples[starts[again, j]], axes, points, tol, bounded, near, compiled
            )
            better = d2 < dist[idx]
            u[idx[better]], dist[idx[better]], det[idx[better]] = (
                u2[better],
                d2[better],
                det2[better],
            )
            iters = max(iters, it2)
    embedded = dist <= tol
    folded = ~embedded & (orientation * det <= 0.0)
    return Inversion(u, dist, embedded, folded, iters)

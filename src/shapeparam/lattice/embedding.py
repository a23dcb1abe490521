r"""Points embedded in a tensor-product lattice, with a fast application of the basis.

A lattice basis is a tensor product: point ``j`` has, along every axis ``a``, weights
``values[a][j]`` ``(w_a,)`` on controls ``first[a][j] ..`` of that axis, and its row of ``W`` is the
outer product of those per-axis windows.  Stored this way the basis takes ``Σ w_a`` numbers per
point instead of ``Π w_a``, and applying it needs no ``(n, n_control)`` matrix:

1. points are sorted once, at set-up, by the tuple of their window starts (their *block*: all
   points of a block read the same ``Π w_a`` controls);
2. the outer product of all axes but the last is precomputed, transposed: ``head`` ``(h, n)``
   with ``h = Π_{a<d-1} w_a`` (16 for a cubic 3D lattice);
3. per block, in chunks of about a thousand points, one small matmul against the block's
   controls ``(w_last k, h) @ (h, m)`` followed by a weighted sum over the last axis.

For a 4x4x4 lattice that is one block; at 185K points the product reads ~30 MB instead of the
~95 MB of a dense ``W``.  When the points are spread over very many tiny blocks the per-block
overhead would dominate, and the embedding falls back to the sparse product (``strategy``).

Functions
---------
tensor_basis
    Assemble the sparse rows ``W`` from per-axis factors (used for :attr:`basis` and :meth:`rows`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..core.deformer import Embedding
from ..errors import InputError

__all__ = ["LatticeEmbedding", "tensor_basis"]

#: target ``h * w_last * k * m`` of one chunk's matmul: small enough that OpenBLAS runs it on
#: one thread (threading such skinny products costs more than it gains) and that the
#: ``(w_last k, m)`` intermediate stays in cache
CHUNK_WORK = 196_608
MIN_CHUNK, MAX_CHUNK = 256, 16_384
#: cost of one block of the blocked product, in entries of the sparse product (~6 µs against
#: ~2 ns per entry, measured); "auto" uses the sparse product when the blocks are smaller than
#: ``BLOCK_ENTRIES / nnz_per_row`` points on average (64 points for a cubic 3D lattice)
BLOCK_ENTRIES = 4096


def _outer(factors: Sequence[NDArray]) -> NDArray:
    """Row-wise outer product of ``(m, w_a)`` factors → ``(m, Π w_a)``, last axis fastest."""
    out = factors[0]
    for f in factors[1:]:
        out = (out[:, :, None] * f[:, None, :]).reshape(out.shape[0], out.shape[1] * f.shape[1])
    return out


def tensor_basis(
    values: Sequence[NDArray],
    first: Sequence[NDArray],
    shape: Sequence[int],
    active: NDArray | None = None,
) -> sps.csr_array:
    """Sparse tensor-product basis from per-axis factors.

    Parameters
    ----------
    values : sequence of d (m, w_a) ndarray
        Per-axis window weights.
    first : sequence of d (m,) int ndarray
        Per-axis window starts.
    shape : sequence of d int
        Lattice shape; controls are numbered in C order, ``(i * n1 + j) * n2 + k`` in 3D.
    active : (m,) bool ndarray, optional
        Rows to fill; the others are left empty (points that are not deformed).

    Returns
    -------
    (m, Π shape) csr_array
        ``Π w_a`` entries per active row, columns sorted.
    """
    shape = tuple(int(s) for s in shape)
    m = values[0].shape[0]
    n_control = int(np.prod(shape))
    if active is not None:
        rows = np.flatnonzero(active)
        values = [v[rows] for v in values]
        first = [f[rows] for f in first]
    data = _outer(values)
    # column index of every entry, built axis by axis like the data
    cols = np.zeros((data.shape[0], 1), dtype=np.int64)
    for v, f, n_a in zip(values, first, shape):
        axis_cols = f[:, None] + np.arange(v.shape[1])[None, :]
        cols = cols[:, :, None] * n_a + axis_cols[:, None, :]
        cols = cols.reshape(cols.shape[0], cols.shape[1] * cols.shape[2])
    per_row = data.shape[1]
    if active is None:
        indptr = np.arange(0, m * per_row + 1, per_row, dtype=np.int64)
    else:
        counts = np.zeros(m, dtype=np.int64)
        counts[rows] = per_row
        indptr = np.concatenate([[0], np.cumsum(counts)])
    return sps.csr_array((data.ravel(), cols.ravel(), indptr), shape=(m, n_control))


class LatticeEmbedding(Embedding):
    """Points embedded in a tensor-product lattice; applies ``W`` without forming it.

    Parameters
    ----------
    points : (n, d) ndarray
        Rest coordinates ``T0``.
    values : sequence of d (n, w_a) ndarray
        Per-axis basis weights of every point.
    first : sequence of d (n,) int ndarray
        Per-axis index of the first control of every point's window.
    shape : sequence of d int
        Lattice shape (controls per axis).
    active : (n,) bool ndarray, optional
        Points that are deformed; the others get zero rows (left unmoved).
    strategy : {"auto", "blocked", "sparse"}
        How :meth:`displacement` and :meth:`apply_transpose` apply ``W``; ``"auto"`` picks the
        blocked product unless the points are spread over very many tiny blocks (see
        :data:`BLOCK_ENTRIES`).

    Attributes
    ----------
    shape : tuple of int
        Lattice shape.
    strategy : str
        ``"blocked"`` or ``"sparse"``, as resolved.
    n_blocks : int
        Number of distinct control windows among the active points.

    Notes
    -----
    :attr:`basis` is built lazily (only when asked, e.g. by ``strategy="sparse"``);
    :meth:`rows` builds the rows of a vertex subset directly from the factors.

    Examples
    --------
    >>> from shapeparam.lattice.lattice import Lattice
    >>> points = np.random.default_rng(0).random((1000, 3))
    >>> emb = Lattice((0, 0, 0), (1, 1, 1), (4, 4, 4)).embed(points)
    >>> emb.strategy, emb.n_blocks
    ('blocked', 1)
    >>> bool(np.allclose(emb.apply(np.full((64, 3), 0.1)), points + 0.1))  # a translation
    True
    """

    def __init__(
        self,
        points: NDArray,
        values: Sequence[NDArray],
        first: Sequence[NDArray],
        shape: Sequence[int],
        active: NDArray | None = None,
        *,
        strategy: str = "auto",
    ) -> None:
        super().__init__(points)
        self.shape = tuple(int(s) for s in shape)
        d = len(self.shape)
        n = self.n_points
        if len(values) != d or len(first) != d:
            raise InputError(f"need {d} per-axis factors for a lattice of shape {self.shape}")
        self._values = [np.ascontiguousarray(v, dtype=np.float64) for v in values]
        self._first = [np.ascontiguousarray(f, dtype=np.int64) for f in first]
        for v, f in zip(self._values, self._first):
            if v.shape[0] != n or f.shape != (n,):
                raise InputError(f"per-axis factors must have {n} rows, got {v.shape}, {f.shape}")
        self._widths = tuple(v.shape[1] for v in self._values)
        if active is not None:
            active = np.asarray(active, dtype=bool)
            if active.all():
                active = None
        self._active = active
        if strategy not in ("auto", "blocked", "sparse"):
            raise InputError(f"`strategy` must be 'auto', 'blocked' or 'sparse', got {strategy!r}")
        self._find_blocks()
        if strategy == "auto":
            nnz_per_row = int(np.prod(self._widths))
            sparse = self._n_active * nnz_per_row < BLOCK_ENTRIES * self.n_blocks
            strategy = "sparse" if sparse else "blocked"
        self.strategy = strategy
        if strategy == "blocked":
            self._sort_factors()

    # ------------------------------------------------------------------ set-up
    def _find_blocks(self) -> None:
        """Group the active points by control window: sort order and block bounds."""
        act = None if self._active is None else np.flatnonzero(self._active)
        firsts = self._first if act is None else [f[act] for f in self._first]
        n_act = self.n_points if act is None else act.shape[0]
        self._n_active = n_act
        self._order, self._gather, self._blocks = act, None, []
        self.n_blocks = 0
        if n_act == 0:
            return
        starts_range = [s - w + 1 for s, w in zip(self.shape, self._widths)]
        key = np.ravel_multi_index(tuple(firsts), starts_range)
        if key.min() == key.max():
            bounds = np.array([0, n_act])  # one block: no sort (order None = identity)
        else:
            perm = np.argsort(key, kind="stable")
            self._order = perm if act is None else act[perm]
            key = key[perm]
            bounds = np.concatenate([[0], np.flatnonzero(np.diff(key)) + 1, [n_act]])
        starts = np.unravel_index(key[bounds[:-1]], starts_range)
        self._blocks = [
            (
                int(s),
                int(e),
                tuple(slice(int(st[b]), int(st[b]) + w) for st, w in zip(starts, self._widths)),
            )
            for b, (s, e) in enumerate(zip(bounds[:-1], bounds[1:]))
        ]
        self.n_blocks = len(self._blocks)

    def _sort_factors(self) -> None:
        """Factors of the blocked product, in block order and transposed (contiguous rows)."""
        order, n_act = self._order, self._n_active
        if order is not None:
            # original point -> column of the sorted result (n_act: a zero column)
            gather = np.full(self.n_points, n_act, dtype=np.int64)
            gather[order] = np.arange(n_act)
            self._gather = gather
        sel = slice(None) if order is None else order
        axesT = [np.ascontiguousarray(v[sel].T) for v in self._values]  # (w_a, n_act)
        headT = np.ones((1, n_act))
        for vT in axesT[:-1]:
            headT = headT[:, None, :] * vT[None, :, :]
            headT = headT.reshape(headT.shape[0] * headT.shape[1], n_act)
        self._headT = headT  # (h, n_act): outer product of all axes but the last
        self._lastT = axesT[-1]  # (w_last, n_act)

    # ------------------------------------------------------------------ Embedding API
    def _compute_basis(self) -> sps.csr_array:
        return tensor_basis(self._values, self._first, self.shape, self._active)

    @property
    def n_control(self) -> int:
        """Number of lattice control points."""
        return int(np.prod(self.shape))

    @property
    def active(self) -> NDArray:
        """``(n,)`` bool: the points that are deformed (others have zero rows)."""
        if self._active is None:
            return np.ones(self.n_points, dtype=bool)
        return self._active.copy()

    def rows(self, vertices: ArrayLike) -> sps.csr_array:
        """Rows of ``W`` for a vertex subset, built from the per-axis factors.

        Parameters
        ----------
        vertices : (k,) array_like of int
            Vertex indices, in range ``0 .. n - 1``.

        Returns
        -------
        (k, n_control) csr_array
        """
        idx = np.asarray(vertices)
        if idx.dtype.kind not in "iu":
            raise InputError(f"`vertices` must be integers, got dtype {idx.dtype}")
        idx = idx.astype(np.int64).ravel()
        bad = (idx < 0) | (idx >= self.n_points)
        if bad.any():
            raise InputError(
                f"vertex {int(idx[bad][0])} is out of range 0..{self.n_points - 1}"
            )
        active = None if self._active is None else self._active[idx]
        return tensor_basis(
            [v[idx] for v in self._values], [f[idx] for f in self._first], self.shape, active
        )

    def _field(self, arr: ArrayLike, rows: int, what: str) -> tuple[NDArray, bool]:
        a = np.asarray(arr, dtype=np.float64)
        if a.ndim not in (1, 2) or a.shape[0] != rows:
            raise InputError(f"`{what}` must have {rows} rows, got shape {a.shape}")
        return (a[:, None], True) if a.ndim == 1 else (a, False)

    def displacement(self, D: ArrayLike) -> NDArray:
        """Displacements ``W @ D``.

        Parameters
        ----------
        D : (n_control, k) or (n_control,) array_like
            Control displacements (``k = d`` for a deformation; any ``k`` works).

        Returns
        -------
        (n, k) or (n,) ndarray
        """
        D2, squeeze = self._field(D, self.n_control, "D")
        if self.strategy == "sparse":
            out = np.asarray(self.basis @ D2)
        else:
            out = self._blocked_product(D2)
        return out[:, 0] if squeeze else out

    def apply(self, D: ArrayLike) -> NDArray:
        """Deformed points ``T0 + W @ D`` ``(n, d)`` (the displacement buffer is reused)."""
        out = self.displacement(D)
        if out.shape != self.points.shape:
            raise InputError(
                f"`D` must have {self.points.shape[1]} columns to deform the points, "
                f"got shape {np.shape(D)}"
            )
        out += self.points
        return out

    def apply_transpose(self, G: ArrayLike) -> NDArray:
        """Pull a per-point field back to the controls: ``Wᵀ @ G``.

        Parameters
        ----------
        G : (n, k) or (n,) array_like
            Per-point field, e.g. ``dJ/dT``.

        Returns
        -------
        (n_control, k) or (n_control,) ndarray
        """
        G2, squeeze = self._field(G, self.n_points, "G")
        if self.strategy == "sparse":
            out = np.asarray(self.basis.T @ G2)
        else:
            out = self._blocked_transpose(G2)
        return out[:, 0] if squeeze else out

    # ------------------------------------------------------------------ kernels
    def _chunk(self, k: int) -> int:
        """Points per chunk for ``k`` columns (see :data:`CHUNK_WORK`)."""
        work = self._headT.shape[0] * self._widths[-1] * k
        return int(np.clip(CHUNK_WORK // work, MIN_CHUNK, MAX_CHUNK))

    def _blocked_product(self, D: NDArray) -> NDArray:
        n, k = self.n_points, D.shape[1]
        if not self._blocks:
            return np.zeros((n, k))
        h, wl = self._headT.shape[0], self._widths[-1]
        headT, lastT, gather = self._headT, self._lastT, self._gather
        n_act = self._n_active
        # sorted, transposed result; one extra zero column for the inactive points
        n_zero = 1 if n_act < n else 0
        res = np.empty((k, n_act + n_zero))
        grid = D.reshape(*self.shape, k)
        chunk = self._chunk(k)
        for s, e, window in self._blocks:
            ct = grid[window].reshape(h, wl * k).T  # (w_last k, h): the block's controls
            for c0 in range(s, e, chunk):
                c1 = min(e, c0 + chunk)
                prod = (ct @ headT[:, c0:c1]).reshape(wl, k, c1 - c0)
                np.einsum("ckm,cm->km", prod, lastT[:, c0:c1], out=res[:, c0:c1])
        if gather is None:
            return np.ascontiguousarray(res.T)
        res[:, n_act:] = 0.0
        out = np.empty((n, k))
        for j in range(k):
            out[:, j] = res[j].take(gather)
        return out

    def _blocked_transpose(self, G: NDArray) -> NDArray:
        k = G.shape[1]
        grid = np.zeros((*self.shape, k))
        if not self._blocks:
            return grid.reshape(-1, k)
        h, wl = self._headT.shape[0], self._widths[-1]
        headT, lastT, order = self._headT, self._lastT, self._order
        if order is None:
            gT = np.ascontiguousarray(G.T)
        else:
            gT = np.empty((k, self._n_active))
            for j in range(k):
                gT[j] = G[:, j].take(order)
        chunk = self._chunk(k)
        for s, e, window in self._blocks:
            acc = np.zeros((h, wl * k))
            for c0 in range(s, e, chunk):
                c1 = min(e, c0 + chunk)
                lg = lastT[:, None, c0:c1] * gT[None, :, c0:c1]  # (w_last, k, m)
                acc += headT[:, c0:c1] @ lg.reshape(wl * k, c1 - c0).T
            grid[window] += acc.reshape(*self._widths, k)
        return grid.reshape(-1, k)

r"""Multi-block lattices: several blocks (a multi-block FFD file) acting as one deformer.

Blocks that touch share the control points on their common faces (pyGeo merges coincident
nodes into one global control).  Here the global controls are the distinct rest control points
of all blocks, merged when they coincide within ``tol`` (relative to the largest block size);
block ``b``'s control ``c`` is global control ``index[b][c]``.  A point is embedded in the first
block that contains it and moves by that block's basis on the global controls,

.. math:: T(x) = x + W_b(x)\, P_b\, D, \qquad (P_b)_{c, g} = [\,\text{index}_b(c) = g\,],

so ``W = Σ_b S_b W_b P_b`` (``S_b`` selecting the points of block ``b``) is one sparse matrix and
sensitivities are exact.  A displacement shared by two blocks moves their common face the same
way on both sides.  The energy of the whole is the sum of the blocks' energies on the shared
controls, ``K = Σ_b P_bᵀ K_b P_b`` (:attr:`MultiBlockLattice.part_maps`, read by
:meth:`~shapeparam.core.energy.Energy.matrix`).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ..core.deformer import Deformer
from ..errors import EmbeddingError, InputError
from ..geometry import as_points

__all__ = ["MERGE_RTOL", "MultiBlockLattice"]

#: controls of different blocks closer than this (relative to the largest block size) are one
MERGE_RTOL = 1e-8


class MultiBlockLattice(Deformer):
    """Several lattice blocks sharing the controls they have in common.

    Parameters
    ----------
    blocks : sequence of Deformer
        Lattice blocks (box or curvilinear), each with ``outside="ignore"`` so that a point
        outside one block can belong to another.
    tol : float
        Merge tolerance, relative to the largest block's bounding-box diagonal.
    outside : {"error", "ignore"}
        A point in no block: raise naming it, or leave it unmoved.

    Raises
    ------
    InputError
        No blocks, mixed dimensions, a block that does not leave outside points alone.
    """

    name: ClassVar[str] = "multiblock-lattice"

    def __init__(
        self, blocks: Sequence[Deformer], *, tol: float = MERGE_RTOL, outside: str = "error"
    ) -> None:
        blocks = tuple(blocks)
        if not blocks:
            raise InputError("`blocks` is empty: a multi-block lattice needs at least one block")
        dims = {b.dim for b in blocks}
        if len(dims) != 1:
            raise InputError(f"all blocks must have the same dimension, got {sorted(dims)}")
        for k, b in enumerate(blocks):
            if getattr(b, "outside", None) != "ignore":
                raise InputError(
                    f"block {k} must leave points outside it to the other blocks: build it with "
                    f"outside='ignore' (it has outside={getattr(b, 'outside', None)!r})"
                )
        if outside not in ("error", "ignore"):
            raise InputError(f"`outside` must be 'error' or 'ignore', got {outside!r}")
        self._blocks = blocks
        self._outside = outside
        P = np.concatenate([b.control_points for b in blocks])
        size = max(float(np.linalg.norm(np.ptp(b.control_points, axis=0))) for b in blocks)
        pairs = cKDTree(P).query_pairs(tol * size, output_type="ndarray")
        parent = np.arange(P.shape[0])

        def root(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for i, j in pairs:
            ri, rj = root(int(i)), root(int(j))
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
        roots = np.array([root(i) for i in range(P.shape[0])])
        unique, index = np.unique(roots, return_inverse=True)
        self._points = P[unique]
        offsets = np.cumsum([0] + [b.n_control for b in blocks])
        self._index = [index[a:e] for a, e in itertools.pairwise(offsets)]
        self._maps = [
            sps.csr_array(
                (np.ones(idx.size), (np.arange(idx.size), idx)), shape=(idx.size, unique.size)
            )
            for idx in self._index
        ]

    # ------------------------------------------------------------------ structure
    @property
    def blocks(self) -> tuple[Deformer, ...]:
        """The blocks."""
        return self._blocks

    @property
    def parts(self) -> Sequence[Deformer]:
        """The blocks (energies: ``Σ P_bᵀ K_b P_b`` through :attr:`part_maps`)."""
        return self._blocks

    @property
    def part_maps(self) -> list[sps.csr_array]:
        """Per block, ``P_b`` ``(n_block_control, n_control)``: block control -> global control."""
        return [m.copy() for m in self._maps]

    def global_index(self, b: int) -> NDArray:
        """Global control of each of block ``b``'s controls ``(n_block_control,)``."""
        return self._index[b].copy()

    @property
    def dim(self) -> int:
        """Spatial dimension."""
        return self._blocks[0].dim

    @property
    def n_control(self) -> int:
        """Distinct controls of all blocks."""
        return int(self._points.shape[0])

    @property
    def control_points(self) -> NDArray:
        """Rest positions ``(n_control, d)`` of the global controls."""
        return self._points.copy()

    def get_params(self) -> dict[str, Any]:
        """Constructor arguments."""
        return {"blocks": list(self._blocks), "outside": self._outside}

    # ------------------------------------------------------------------ the map
    def basis(self, points: ArrayLike) -> sps.csr_array:
        """``W`` ``(n, n_control)``: each point's first containing block, on the global
        controls.

        Raises
        ------
        EmbeddingError
            A point in no block (``outside="error"``), named with the count.
        """
        pts = as_points(points, dim=self.dim)
        n = pts.shape[0]
        owner = np.full(n, -1)
        W = sps.csr_array((n, self.n_control))
        for b, block in enumerate(self._blocks):
            emb = block.embed(pts)
            active = getattr(emb, "active", np.ones(n, dtype=bool))
            mine = np.asarray(active, dtype=bool) & (owner < 0)
            owner[mine] = b
            keep = sps.diags_array(mine.astype(np.float64))
            W = W + keep @ sps.csr_array(emb.basis) @ self._maps[b]
        if self._outside == "error" and (owner < 0).any():
            bad = np.flatnonzero(owner < 0)
            raise EmbeddingError(
                f"point {int(bad[0])} at {pts[bad[0]].tolist()} is in no block of the "
                f"{len(self._blocks)}-block lattice; {bad.size} of {n} points are outside every "
                "block (pass outside='ignore' to leave them unmoved)"
            )
        return sps.csr_array(W)

    def describe(self) -> dict[str, Any]:
        """JSON-able description: the blocks and the shared control count."""
        return {
            "name": self.name,
            "dim": self.dim,
            "n_control": self.n_control,
            "blocks": [b.describe() for b in self._blocks],
        }

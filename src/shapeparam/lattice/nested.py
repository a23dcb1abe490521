r"""Nested lattices: child lattices carried by a parent lattice (pyGeo's child FFDs, paper Fig. 1b).

A child's rest control points :math:`P_c` are themselves embedded in the parent, with basis
:math:`C = W_p(P_c)`, so the parent's control displacements :math:`D_p` move them by
:math:`C D_p`; the child's own displacements :math:`D_c` add local detail.  A point :math:`x`
inside a child follows the child's moved controls; a point in no child follows the parent:

.. math::

    T(x) = \begin{cases}
      x + W_c(x)\,(C\,D_p + D_c) & x \text{ inside child } c, \\
      x + W_p(x)\,D_p & \text{otherwise.}
    \end{cases}

The deformation parameters stack ``D = [D_p; D_1; D_2; ...]``.  Everything is linear in ``D``, so
``T = T0 + W D`` with the sparse

.. math:: W = \begin{bmatrix} W_p & 0 \\ W_c C & W_c \end{bmatrix}
   \quad\text{(rows of points in no child / in child } c\text{)},

and sensitivities through both levels are exact.

A child may itself be a nested lattice (pyGeo's child of a child, three levels and more): it is
carried through its own parent's controls only (:attr:`NestedLattice.carried_rows`) — its
children's controls ride on those and are not carried by the outer parent a second time — so
a grandchild's controls move by what the moved child gives them plus their own.

Energies see the parent and the children as separate lattices (:attr:`NestedLattice.parts`:
block diagonal ``K``).  A point inside several children belongs to the first.

Examples
--------
>>> import numpy as np
>>> from shapeparam.lattice.lattice import Lattice
>>> parent = Lattice((0, 0), (4, 2), (5, 3))
>>> child = Lattice((0.5, 0.5), (1, 1), (4, 4), outside="ignore")
>>> nested = NestedLattice(parent, [child])
>>> nested.n_control  # 5 x 3 parent controls + the child's 2 x 2 interior (its boundary rides)
19
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..core.deformer import Deformer, Embedding
from ..errors import EmbeddingError, InputError
from ..geometry import as_points

__all__ = ["NestedLattice"]


def _active(embedding: Embedding) -> NDArray:
    active = getattr(embedding, "active", None)
    if active is None:
        return np.ones(embedding.n_points, dtype=bool)
    return np.asarray(active, dtype=bool)


def _carried_rows(child: Deformer) -> NDArray:
    """``(n_control,)`` bool: the child's parameters that are control positions its parent
    carries.  A nested lattice used as a child is carried through its own parent's controls
    only: its children's rows add detail on top of what it carries, and the enclosing lattice
    reaches them through it, not a second time."""
    rows = getattr(child, "carried_rows", None)
    if rows is None:
        return np.ones(child.n_control, dtype=bool)
    return np.asarray(rows, dtype=bool)


def _interior_rows(child: Deformer) -> NDArray:
    """Parameters of a child that keep their own displacement when its boundary is fixed: the
    interior controls of a lattice; of a nested child, the interior of its parent lattice and
    every row of its own children (their boundaries are its business)."""
    if isinstance(child, NestedLattice):
        inner = _interior_rows(child.parent)
        return np.concatenate([inner, np.arange(child.parent.n_control, child.n_control)])
    shape = getattr(child, "shape", None)
    if shape is None:
        return np.arange(child.n_control)
    interior = np.zeros(tuple(shape), dtype=bool)
    interior[tuple(slice(1, -1) for _ in shape)] = True
    return np.flatnonzero(interior.ravel())


class _NestedEmbedding(Embedding):
    """An embedding that knows which points the nested lattice deforms (``active``)."""

    def __init__(self, points: NDArray, basis: sps.csr_array, active: NDArray) -> None:
        super().__init__(points, basis)
        self._active_mask = np.asarray(active, dtype=bool)

    @property
    def active(self) -> NDArray:
        """``(n,)`` bool: the points inside the parent lattice or a child."""
        return self._active_mask.copy()


class NestedLattice(Deformer):
    """A parent lattice and child lattices whose controls ride on it.

    Parameters
    ----------
    parent : Deformer
        The global lattice (any lattice deformer: box or curvilinear); it must embed every
        child control point and every point not inside a child.
    children : sequence of Deformer
        Local lattices, each with ``outside="ignore"`` (points outside a child are the
        parent's).
    fix_boundary : bool
        The outer layer of each child's controls only rides on the parent: it has no
        deformation parameters of its own, so the child's own detail vanishes on its boundary
        and the surface stays continuous there (what pyGeo users do by leaving a child's outer
        layers out of the design variables).  Default True.  The parameters of child ``c`` are
        then its interior controls, :meth:`own_controls`.

    Raises
    ------
    InputError
        Dimensions differ, a child does not leave outside points alone, or a child control
        point is outside the parent (named by child and control).
    """

    name: ClassVar[str] = "nested-lattice"

    def __init__(
        self, parent: Deformer, children: Sequence[Deformer], *, fix_boundary: bool = True
    ) -> None:
        children = tuple(children)
        if not children:
            raise InputError("`children` is empty: a nested lattice needs at least one child")
        for c, child in enumerate(children):
            if child.dim != parent.dim:
                raise InputError(
                    f"child {c} is {child.dim}D but the parent lattice is {parent.dim}D"
                )
            if getattr(child, "outside", None) != "ignore":
                raise InputError(
                    f"child {c} must leave points outside it to the parent: build it with "
                    f"outside='ignore' (it has outside={getattr(child, 'outside', None)!r})"
                )
        self._parent = parent
        self._children = children
        self._carry = []
        for c, child in enumerate(children):
            rides = _carried_rows(child)
            rows = np.flatnonzero(rides)
            try:
                Cr = sps.csr_array(parent.basis(child.control_points[rows]))
            except EmbeddingError as exc:
                raise InputError(
                    f"child {c}'s control points must lie inside the parent lattice: {exc}"
                ) from None
            inside = np.diff(Cr.indptr) > 0
            if not inside.all():
                k = int(rows[np.flatnonzero(~inside)[0]])
                raise InputError(
                    f"child {c}'s control {k} at {child.control_points[k].tolist()} is outside "
                    "the parent lattice"
                )
            scatter = sps.csr_array(
                (np.ones(rows.size), (rows, np.arange(rows.size))),
                shape=(child.n_control, rows.size),
            )
            self._carry.append(sps.csr_array(scatter @ Cr))
        self._fix_boundary = bool(fix_boundary)
        self._keep = [
            _interior_rows(child) if self._fix_boundary else np.arange(child.n_control)
            for child in children
        ]
        sizes = [parent.n_control] + [k.size for k in self._keep]
        self._offsets = np.cumsum([0, *sizes])

    # ------------------------------------------------------------------ structure
    @property
    def parent(self) -> Deformer:
        """The global lattice."""
        return self._parent

    @property
    def children(self) -> tuple[Deformer, ...]:
        """The local lattices."""
        return self._children

    @property
    def parts(self) -> Sequence[Deformer]:
        """Parent, then children (energies are block diagonal over them)."""
        return (self._parent, *self._children)

    @property
    def part_selections(self) -> list[NDArray | None]:
        """Per part, the controls with parameters (None: all): every parent control, each
        child's :meth:`own_controls`."""
        return [None, *(k.copy() for k in self._keep)]

    def own_controls(self, c: int) -> NDArray:
        """Indices of child ``c``'s controls that have parameters of their own."""
        return self._keep[c].copy()

    @property
    def outside(self) -> str | None:
        """The parent's policy for points outside it: a nested lattice whose parent ignores
        outside points can itself be a child (deeper nesting)."""
        return getattr(self._parent, "outside", None)

    @property
    def carried_rows(self) -> NDArray:
        """``(n_control,)`` bool: the rows an enclosing lattice carries when this one is its
        child — the parent's controls; the children's own rows ride on those already."""
        rows = np.zeros(self.n_control, dtype=bool)
        rows[: self._parent.n_control] = True
        return rows

    @property
    def dim(self) -> int:
        """Spatial dimension."""
        return self._parent.dim

    @property
    def n_control(self) -> int:
        """Controls of the parent plus those of every child."""
        return int(self._offsets[-1])

    @property
    def control_points(self) -> NDArray:
        """Rest positions ``(n_control, d)`` of the parameters' controls: the parent's, then
        each child's own controls."""
        own = [ch.control_points[k] for ch, k in zip(self._children, self._keep)]
        return np.concatenate([self._parent.control_points, *own])

    def carried(self, c: int) -> sps.csr_array:
        """``C`` ``(n_child_control, n_parent_control)``: how the parent moves child ``c``'s
        controls (its controls' rows of the parent basis)."""
        return self._carry[c].copy()

    def child_displacements(self, D: ArrayLike) -> list[NDArray]:
        """Total displacement ``(n_child_control, d)`` of every control of each child: carried
        by the parent plus its own."""
        D = self.check_parameters(D)
        Dp = D[: self._parent.n_control]
        out = []
        for c in range(len(self._children)):
            total = self._carry[c] @ Dp
            total[self._keep[c]] += D[self._offsets[c + 1] : self._offsets[c + 2]]
            out.append(total)
        return out

    def get_params(self) -> dict[str, Any]:
        """Constructor arguments."""
        return {
            "parent": self._parent,
            "children": list(self._children),
            "fix_boundary": self._fix_boundary,
        }

    # ------------------------------------------------------------------ the map
    def basis(self, points: ArrayLike) -> sps.csr_array:
        """``W`` ``(n, n_control)`` of points ``(n, d)`` (see the module docstring).

        Raises
        ------
        EmbeddingError
            A point in no child that the parent cannot embed.
        """
        return self._basis_and_active(points)[0]

    def embed(self, points: ArrayLike) -> Embedding:
        """Embed points ``(n, d)`` once; the embedding's ``active`` marks the points inside the
        parent or a child (all of them unless the parent has ``outside="ignore"``)."""
        pts = as_points(points, dim=self.dim)
        W, active = self._basis_and_active(pts)
        return _NestedEmbedding(pts, W, active)

    def _basis_and_active(self, points: ArrayLike) -> tuple[sps.csr_array, NDArray]:
        pts = as_points(points, dim=self.dim)
        n = pts.shape[0]
        owner = np.full(n, -1)
        child_bases = []
        for c, child in enumerate(self._children):
            emb = child.embed(pts)
            mine = _active(emb) & (owner < 0)
            owner[mine] = c
            keep = sps.diags_array(mine.astype(np.float64))
            child_bases.append(sps.csr_array(keep @ sps.csr_array(emb.basis)))
        own = [sps.csr_array(Wc[:, keep]) for Wc, keep in zip(child_bases, self._keep)]
        free = np.flatnonzero(owner < 0)
        # parent columns: W_p on the free points, W_c C on each child's points
        scatter = sps.csr_array(
            (np.ones(free.size), (free, np.arange(free.size))), shape=(n, free.size)
        )
        free_emb = self._parent.embed(pts[free])
        Wp = scatter @ sps.csr_array(free_emb.basis)
        for Wc, carry in zip(child_bases, self._carry):
            Wp = Wp + Wc @ carry
        active = owner >= 0
        active[free] = _active(free_emb)
        return sps.csr_array(sps.hstack([sps.csr_array(Wp), *own], format="csr")), active

    def describe(self) -> dict[str, Any]:
        """JSON-able description: the parent and the children."""
        return {
            "name": self.name,
            "dim": self.dim,
            "n_control": self.n_control,
            "parent": self._parent.describe(),
            "children": [ch.describe() for ch in self._children],
        }

    def __repr__(self) -> str:
        return f"NestedLattice(parent={self._parent!r}, children={list(self._children)!r})"

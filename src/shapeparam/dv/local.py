r"""Local control-point design variables (pyGeo's ``addLocalDV``, PyGeM's μ).

The lattice's own control displacements, chosen by index (a flat index list, or per-axis index
ranges of a lattice grid) or by region (a box in the rest frame), along chosen axes, become
design variables.  Their values are added to the solved deformation,

.. math::  D(x) = D^*(X(x)) + L\,x_{\text{local}},

with ``L`` a fixed ``(n_control d, k)`` 0/1 selection matrix, so ``dD/dx_local = L`` exactly.
This is the classical FFD baseline users compare the constraint-based parameterization against;
the shape parameters' own constraints then hold for the solved part only, and the ones the
optimizer must see are written as geometric constraints (:mod:`shapeparam.geomcon`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..core.deformer import Deformer
from ..errors import InputError

__all__ = ["LocalSelection", "select_controls"]

_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class LocalSelection:
    """Which control coordinates a local design variable moves.

    Attributes
    ----------
    controls : (k,) ndarray of int
        Control index of each design-variable component.
    axes : (k,) ndarray of int
        Coordinate (0 = x, …) of each component.
    n_control, dim : int
    """

    controls: NDArray
    axes: NDArray
    n_control: int
    dim: int

    @property
    def size(self) -> int:
        """Number of components k."""
        return int(self.controls.size)

    @property
    def flat(self) -> NDArray:
        """Positions ``c d + j`` in the flattened ``D`` ``(k,)``."""
        return self.controls * self.dim + self.axes

    def matrix(self) -> sps.csc_array:
        """``L`` ``(n_control d, k)``: ``D.ravel() += L @ x_local``."""
        k = self.size
        return sps.csc_array(
            (np.ones(k), (self.flat, np.arange(k))), shape=(self.n_control * self.dim, k)
        )

    def labels(self, name: str) -> tuple[str, ...]:
        """``"name.c<control>.<axis>"`` per component."""
        letters = "xyz"
        return tuple(f"{name}.c{c}.{letters[a]}" for c, a in zip(self.controls, self.axes))


def _axes(axis: str | int | Sequence[str | int], dim: int) -> list[int]:
    items = [axis] if isinstance(axis, (str, int)) else list(axis)
    if not items:
        raise InputError("`axis` names no coordinate")
    out = []
    for a in items:
        j = _AXES.get(a) if isinstance(a, str) else int(a)
        if j is None or not 0 <= j < dim:
            raise InputError(
                f"`axis` {a!r} is not a coordinate of a {dim}D lattice "
                f"(use {', '.join('xyz'[:dim])})"
            )
        if j in out:
            raise InputError(f"`axis` {a!r} is given twice")
        out.append(j)
    return out


def select_controls(
    deformer: Deformer,
    *,
    axis: str | int | Sequence[str | int] = "y",
    indices: ArrayLike | None = None,
    ranges: Sequence[tuple[int, int] | None] | None = None,
    region: tuple[ArrayLike, ArrayLike] | None = None,
) -> LocalSelection:
    """Choose control coordinates for local design variables.

    Parameters
    ----------
    deformer : Deformer
        Usually a :class:`~shapeparam.lattice.Lattice`; ``ranges`` needs its ``shape``.
    axis : str, int or sequence of them
        Coordinates each chosen control moves (``"x"``, ``"y"``, ``"z"`` or 0, 1, 2).
    indices : (k,) array_like of int, optional
        Flat control indices (C order over the lattice shape).
    ranges : sequence of (start, stop) or None, optional
        Per lattice axis, a half-open index range (``None``: all), e.g. ``[(1, 5), None, (0, 1)]``.
    region : ((d,), (d,)) array_like, optional
        Lower and upper corners of a box; controls whose rest position lies inside (inclusive)
        are chosen.

    At most one of ``indices``, ``ranges``, ``region``; none selects every control.

    Returns
    -------
    LocalSelection
        Ordered control major, then axis.

    Raises
    ------
    InputError
        An index out of range, a bad range or box, an empty selection, an unknown axis.
    """
    n_c, d = deformer.n_control, deformer.dim
    given = [s for s in (indices, ranges, region) if s is not None]
    if len(given) > 1:
        raise InputError("give at most one of `indices`, `ranges` and `region`")
    axes = _axes(axis, d)
    if indices is not None:
        ctrl = np.asarray(indices, dtype=np.int64).reshape(-1)
        bad = (ctrl < 0) | (ctrl >= n_c)
        if bad.any():
            raise InputError(f"control index {int(ctrl[bad][0])} is outside 0..{n_c - 1}")
        if np.unique(ctrl).size != ctrl.size:
            raise InputError("`indices` repeats a control")
    elif ranges is not None:
        shape = getattr(deformer, "shape", None)
        if shape is None:
            raise InputError(f"`ranges` needs a lattice; {type(deformer).__name__} has no shape")
        if len(ranges) != len(shape):
            raise InputError(f"`ranges` needs {len(shape)} entries (one per lattice axis)")
        grids = []
        for ax, (r, n) in enumerate(zip(ranges, shape)):
            a, b = (0, n) if r is None else (int(r[0]), int(r[1]))
            if not 0 <= a < b <= n:
                raise InputError(f"`ranges[{ax}]` = {r!r} is not a range within 0..{n}")
            grids.append(np.arange(a, b))
        mesh = np.meshgrid(*grids, indexing="ij")
        ctrl = np.ravel_multi_index([m.ravel() for m in mesh], shape)
    elif region is not None:
        lo = np.asarray(region[0], dtype=np.float64).reshape(-1)
        hi = np.asarray(region[1], dtype=np.float64).reshape(-1)
        if lo.size != d or hi.size != d or (lo > hi).any():
            raise InputError(f"`region` must be two {d}D corners with lower <= upper")
        cp = deformer.control_points
        inside = ((cp >= lo) & (cp <= hi)).all(axis=1)
        ctrl = np.flatnonzero(inside)
    else:
        ctrl = np.arange(n_c)
    if ctrl.size == 0:
        raise InputError("the selection contains no control point")
    controls = np.repeat(ctrl, len(axes))
    ax = np.tile(np.asarray(axes, dtype=np.int64), ctrl.size)
    return LocalSelection(controls, ax, n_c, d)

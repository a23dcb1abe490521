r"""pyGeo-style Plot3D FFD files (ASCII multi-block) and their conversion to lattices.

File layout (as pyGeo's ``pyBlock`` reads it and ``write_wing_FFD_file`` writes it)::

    nblocks
    ni nj nk            # one line per block
    ...
    x of block 0        # ni*nj*nk values, Fortran order: i fastest, then j, then k
    y of block 0
    z of block 0
    x of block 1 ...

Values are whitespace-separated and may be wrapped over lines freely.  A single-block file
without the ``nblocks`` line (first line ``ni nj nk``) is read too.  A block is returned as an
array ``(ni, nj, nk, 3)``: ``block[i, j, k]`` is node ``(i, j, k)``.

pyGeo uses the nodes of a block directly as the control points of a clamped B-spline volume with
parametric directions ``(u, v, w) = (i, j, k)``; shapeparam maps them the same way, to lattice
axes ``0, 1, 2`` (control ``(i, j, k)`` of :class:`~shapeparam.lattice.lattice.Lattice`).  Both
use the same clamped uniform knot vectors, so a box read from pyGeo spans the same deformation
space; only the *rest* control positions differ (shapeparam's sit where the rest map is the
identity: the Greville abscissae for ``"clamped"``, uniform for ``"blender"``).

A 2D lattice is exchanged as a block with ``nk = 1`` in the plane ``z = 0``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FileFormatError, InputError
from ._text import decode, fmt_row, read_bytes
from .atomic import atomic_write

if TYPE_CHECKING:
    from ..lattice.lattice import Lattice

__all__ = [
    "block_from_lattice",
    "displacement_from_block",
    "lattice_from_block",
    "read_plot3d",
    "write_lattice",
    "write_plot3d",
]

PathLike = str | os.PathLike[str]
_XYZ = "xyz"
#: default tolerance of the box test, relative to the box diagonal (pyGeo writes 5 digits)
BOX_RTOL = 1e-4


# ---------------------------------------------------------------------------------------- reading
class _Tokens:
    """Whitespace-separated tokens of a text file, with the line each one is on."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.tokens: list[str] = []
        self.lines: list[int] = []
        for lineno, line in enumerate(text.splitlines(), start=1):
            parts = line.split()
            self.tokens += parts
            self.lines += [lineno] * len(parts)
        self.pos = 0

    def line(self, k: int) -> int:
        return self.lines[min(k, len(self.lines) - 1)]

    def take(self, count: int, what: str) -> list[str]:
        left = len(self.tokens) - self.pos
        if count > left:
            raise FileFormatError(
                self.path,
                f"the file ends early: {what} needs {count} values, {left} remain",
                line=self.line(len(self.tokens) - 1),
            )
        out = self.tokens[self.pos : self.pos + count]
        self.pos += count
        return out

    def ints(self, count: int, what: str) -> list[int]:
        start = self.pos
        out = []
        for k, tok in enumerate(self.take(count, what)):
            try:
                out.append(int(tok))
            except ValueError:
                raise FileFormatError(
                    self.path, f"{what}: {tok!r} is not an integer", line=self.line(start + k)
                ) from None
        return out

    def floats(self, count: int, what: str) -> tuple[NDArray, int]:
        start = self.pos
        toks = self.take(count, what)
        try:
            return np.array(toks, dtype=np.float64), start
        except ValueError:
            for k, tok in enumerate(toks):
                try:
                    float(tok)
                except ValueError:
                    raise FileFormatError(
                        self.path, f"{what}: {tok!r} is not a number", line=self.line(start + k)
                    ) from None
            raise  # pragma: no cover


def _single_block_layout(tok: _Tokens) -> bool:
    """Whether the file is one block without the block count: 'ni nj nk' then 3 ni nj nk values."""
    first = tok.tokens[: tok.lines.count(tok.lines[0])]
    if len(first) != 3:
        return False
    try:
        dims = [int(t) for t in first]
    except ValueError:
        return False
    return min(dims) >= 1 and len(tok.tokens) == 3 + 3 * math.prod(dims)


def read_plot3d(path: PathLike) -> list[NDArray]:
    """Read an ASCII multi-block Plot3D file (pyGeo FFD layout).

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    list of (ni, nj, nk, 3) float64 ndarray
        One array per block; ``block[i, j, k]`` is node ``(i, j, k)``.

    Raises
    ------
    FileFormatError
        Empty or truncated file, non-integer or nonpositive counts, a non-numeric token, a NaN
        coordinate, data left after the last block.  The message names the file and the line.
    """
    p = Path(path)
    tok = _Tokens(p, decode(p, read_bytes(p)))
    first_line = tok.lines[0]
    if _single_block_layout(tok):  # first line 'ni nj nk', no block count
        nblocks = 1
    else:
        (nblocks,) = tok.ints(1, "the block count")
        if nblocks < 1:
            raise FileFormatError(p, f"the block count is {nblocks}", line=first_line)
        if 3 * nblocks > len(tok.tokens) - 1:
            raise FileFormatError(
                p,
                f"the file ends early: the dimensions of {nblocks} blocks need {3 * nblocks} "
                f"values, {len(tok.tokens) - 1} remain",
                line=tok.line(len(tok.tokens) - 1),
            )
    dims = []
    for b in range(nblocks):
        start = tok.pos
        ni_nj_nk = tok.ints(3, f"the dimensions of block {b}")
        if min(ni_nj_nk) < 1:
            raise FileFormatError(
                p, f"block {b} has dimensions {ni_nj_nk}; each must be >= 1", line=tok.line(start)
            )
        dims.append(tuple(ni_nj_nk))
    blocks = []
    for b, shape in enumerate(dims):
        size = math.prod(shape)
        flat, start = tok.floats(3 * size, f"block {b} ({'x'.join(map(str, shape))} nodes)")
        bad = np.flatnonzero(~np.isfinite(flat))
        if bad.size:
            k = int(bad[0])
            axis, node = divmod(k, size)
            ijk = np.unravel_index(node, shape, order="F")
            raise FileFormatError(
                p,
                f"block {b}: {_XYZ[axis]} of node {tuple(int(v) for v in ijk)} is not finite",
                line=tok.line(start + k),
            )
        block = np.empty((*shape, 3))
        for axis in range(3):
            block[..., axis] = flat[axis * size : (axis + 1) * size].reshape(shape, order="F")
        blocks.append(block)
    if tok.pos != len(tok.tokens):
        raise FileFormatError(
            p,
            f"unexpected data after the last block ({len(tok.tokens) - tok.pos} extra values); "
            "the block dimensions do not match the file",
            line=tok.line(tok.pos),
        )
    return blocks


# ---------------------------------------------------------------------------------------- writing
def _checked_block(block: ArrayLike, b: int) -> NDArray:
    arr = np.asarray(block, dtype=np.float64)
    if arr.ndim != 4 or arr.shape[3] != 3 or min(arr.shape[:3]) < 1:
        raise InputError(f"`blocks[{b}]` must be an (ni, nj, nk, 3) array, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"`blocks[{b}]` has a non-finite coordinate")
    return arr


def write_plot3d(path: PathLike, blocks: Sequence[ArrayLike], *, overwrite: bool = True) -> Path:
    """Write blocks as an ASCII multi-block Plot3D file (pyGeo FFD layout), atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination.
    blocks : sequence of (ni, nj, nk, 3) array_like
        Node coordinates per block.
    overwrite : bool
        Whether an existing file may be replaced.

    Returns
    -------
    pathlib.Path
        The file written.  Values are repr-exact (they read back bit-identical), one line per
        row of constant ``(j, k)``.
    """
    arrs = [_checked_block(b, i) for i, b in enumerate(blocks)]
    if not arrs:
        raise InputError("`blocks` is empty: a Plot3D file needs at least one block")
    lines = [str(len(arrs))]
    lines += [" ".join(str(n) for n in a.shape[:3]) for a in arrs]
    for a in arrs:
        for axis in range(3):
            # rows of constant (j, k), in Fortran order: i fastest
            rows = a[..., axis].transpose(2, 1, 0).reshape(-1, a.shape[0])
            lines += [fmt_row(r) for r in rows]
    p = Path(path)
    with atomic_write(p, overwrite=overwrite) as fh:
        fh.write("\n".join(lines) + "\n")
    return p


# ---------------------------------------------------------------------------------------- lattices
def _not_a_box(index: int, why: str) -> InputError:
    return InputError(f"block {index} is not a regular box; shapeparam lattices are boxes ({why})")


def lattice_from_block(
    block: ArrayLike, *, index: int = 0, rtol: float = BOX_RTOL
) -> dict[str, Any]:
    """The box of a block whose nodes form a regular (possibly rotated) box.

    A block is a regular box when its nodes are a tensor grid along three orthogonal straight
    axes: node ``(i, j, k)`` = ``origin + R @ (a_i, b_j, c_k)`` with increasing ``a, b, c``.
    The spacing along each axis is free (pyGeo boxes are usually uniform); it is reported in
    ``parameters``.  A block with ``nk = 1`` lying in a plane ``z = const`` is a 2D box.

    Parameters
    ----------
    block : (ni, nj, nk, 3) array_like
        Node coordinates.
    index : int
        Block number, for messages.
    rtol : float
        Tolerance of the test, relative to the box diagonal (default 1e-4: pyGeo writes five
        significant digits).

    Returns
    -------
    dict
        ``origin`` (d,), ``lengths`` (d,), ``rotation`` (d, d) orthonormal with the lattice
        axes as columns, ``shape`` tuple of d int, ``parameters`` tuple of d arrays: the local
        node positions along each axis in [0, 1], and ``deviation``: the largest distance of a
        node from the fitted grid, relative to the diagonal.  ``d`` is 3, or 2 for an
        ``nk = 1`` block.

    Raises
    ------
    InputError
        The block is not a regular box: curved or skewed edges, nodes off the tensor grid,
        nodes not increasing along an axis, fewer than two nodes on an axis.
    """
    X = np.asarray(block, dtype=np.float64)
    if X.ndim != 4 or X.shape[3] != 3:
        raise InputError(f"`block` must be an (ni, nj, nk, 3) array, got shape {X.shape}")
    if not np.isfinite(X).all():
        raise InputError(f"block {index} has a non-finite coordinate")
    if X.shape[2] == 1:
        z = X[..., 2]
        diag = float(np.linalg.norm(X[-1, -1, 0] - X[0, 0, 0]))
        if np.abs(z - z.flat[0]).max() > rtol * max(diag, 1e-300):
            raise _not_a_box(index, "a block with nk = 1 must lie in a plane z = const")
        X = X[:, :, 0, :2]
    d = X.ndim - 1
    shape = X.shape[:d]
    if min(shape) < 2:
        raise _not_a_box(index, f"it has {shape} nodes; a lattice needs >= 2 on every axis")
    o = X[(0,) * d]
    edges = []
    for a in range(d):
        end = [0] * d
        end[a] = -1
        edges.append(X[tuple(end)] - o)
    E = np.stack(edges, axis=1)  # columns: axis edge vectors
    norms = np.linalg.norm(E, axis=0)
    diag = float(np.linalg.norm(E.sum(axis=1)))
    if not (np.isfinite(norms).all() and np.isfinite(diag)):
        raise _not_a_box(index, "its extent overflows double precision")
    if norms.min() <= rtol * max(diag, 1e-300):
        a = int(np.argmin(norms))
        raise _not_a_box(index, f"its axis {a} has zero length")
    U, _, Vt = np.linalg.svd(E / norms)
    R = U @ Vt  # nearest orthonormal frame to the edge directions
    skew = float(np.abs(E / norms - R).max())
    if skew > rtol:
        raise _not_a_box(index, f"its edges are not orthogonal (deviation {skew:.3g})")
    local = (X - o) @ R  # (*shape, d) coordinates along the box axes
    params, deviation = [], np.zeros(shape)
    for a in range(d):
        others = tuple(b for b in range(d) if b != a)
        ticks = local[..., a].mean(axis=others)  # (shape[a],)
        view = [1] * d
        view[a] = shape[a]
        deviation = np.maximum(deviation, np.abs(local[..., a] - ticks.reshape(view)))
        params.append(ticks)
    worst = float(deviation.max()) / diag
    if worst > rtol:
        node = tuple(int(v) for v in np.unravel_index(int(np.argmax(deviation)), shape))
        raise _not_a_box(
            index, f"node {node} is {worst:.3g} diagonals off the tensor grid of its edges"
        )
    lo = np.array([t[0] for t in params])
    lengths = np.array([t[-1] - t[0] for t in params])
    for a, t in enumerate(params):
        if (np.diff(t) <= 0).any():
            raise _not_a_box(index, f"its nodes are not increasing along axis {a}")
    return {
        "origin": o + R @ lo,
        "lengths": lengths,
        "rotation": R,
        "shape": tuple(int(n) for n in shape),
        "parameters": tuple((t - t[0]) / (t[-1] - t[0]) for t in params),
        "deviation": worst,
    }


def block_from_lattice(lattice: Lattice, D: ArrayLike | None = None) -> NDArray:
    """The control grid of a lattice, displaced by ``D``, as a Plot3D block.

    Parameters
    ----------
    lattice : Lattice
        A 2D or 3D lattice.
    D : (n_control, d) or (n_control * d,) array_like, optional
        Control displacements (control major, C order over ``lattice.shape``); the rest grid
        when omitted.

    Returns
    -------
    (ni, nj, nk, 3) ndarray
        Node ``(i, j, k)`` is control ``(i, j, k)``; a 2D lattice gives ``nk = 1`` and z = 0.
    """
    grid = np.asarray(lattice.control_grid, dtype=np.float64)
    shape, d = tuple(lattice.shape), lattice.dim
    if D is not None:
        disp = np.asarray(D, dtype=np.float64)
        if disp.size != lattice.n_control * d:
            raise InputError(
                f"`D` has {disp.size} entries; the lattice has {lattice.n_control} controls of "
                f"dimension {d} ({lattice.n_control * d} entries)"
            )
        if not np.isfinite(disp).all():
            raise InputError("`D` has a non-finite entry")
        grid = grid + disp.reshape(*shape, d)
    if d == 2:
        grid = np.concatenate([grid, np.zeros((*shape, 1))], axis=-1)[:, :, None, :]
    return grid


def displacement_from_block(lattice: Lattice, block: ArrayLike) -> NDArray:
    """Control displacements ``D`` ``(n_control, d)`` that move ``lattice`` onto ``block``.

    The inverse of :func:`block_from_lattice`: read back an exported deformed lattice.
    """
    X = np.asarray(block, dtype=np.float64)
    shape, d = tuple(lattice.shape), lattice.dim
    expected = (*shape, 1, 3) if d == 2 else (*shape, 3)
    if X.shape != expected:
        raise InputError(
            f"`block` has shape {X.shape}; the lattice needs {expected} (its control grid)"
        )
    nodes = X[:, :, 0, :2] if d == 2 else X
    return (nodes - lattice.control_grid).reshape(-1, d)


def write_lattice(
    path: PathLike,
    lattices: Lattice | Sequence[Lattice],
    D: ArrayLike | Sequence[ArrayLike | None] | None = None,
    *,
    overwrite: bool = True,
) -> Path:
    """Export lattice control grids (rest or displaced by ``D``) as a Plot3D FFD file.

    Parameters
    ----------
    path : str or os.PathLike
        Destination.
    lattices : Lattice or sequence of Lattice
        One block per lattice.
    D : array_like or sequence of array_like, optional
        Control displacements of each lattice (see :func:`block_from_lattice`).
    overwrite : bool
        Whether an existing file may be replaced.
    """
    if hasattr(lattices, "control_grid"):  # one lattice (the format module imports no backend)
        lattices, D = [lattices], [D]
    lattices = list(lattices)
    disps = [None] * len(lattices) if D is None else list(D)  # type: ignore[arg-type]
    if len(disps) != len(lattices):
        raise InputError(f"`D` has {len(disps)} entries for {len(lattices)} lattices")
    blocks = [block_from_lattice(lat, d) for lat, d in zip(lattices, disps, strict=True)]
    return write_plot3d(path, blocks, overwrite=overwrite)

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
parametric directions ``(u, v, w) = (i, j, k)`` (order ``min(4, n)`` per direction, knots from
its ``uniformKnots``).  :func:`read_lattices` does the same: it returns
:class:`~shapeparam.lattice.curvilinear.CurvilinearLattice` objects whose rest control points are
the file's nodes, unchanged (no re-placement), with control ``(i, j, k)`` of the block as control
``(i, j, k)`` of the lattice (row ``(i * nj + j) * nk + k`` of ``D``).  A lattice written with
:func:`write_lattice` and read back has bit-identical control points.

Binary files are read and written too, in the two layouts in use: ``"raw"`` (what pyGeo's
``writeValues(..., binary=True)``/numpy ``tofile`` write: native int64 counts, then float64
values, no record markers) and ``"fortran"`` (the Plot3D multi-block *unformatted* layout:
little-endian int32 record markers around a record of the block count, one of all dimensions
(int32), and one record of x, y, z (float64) per block).  The layout is recognised on reading.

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
    from ..lattice.curvilinear import CurvilinearLattice
    from ..lattice.lattice import Lattice

__all__ = [
    "BINARY_LAYOUTS",
    "block_from_lattice",
    "curvilinear_from_block",
    "displacement_from_block",
    "lattice_from_block",
    "pick_block",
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
    """Read a multi-block Plot3D file (pyGeo FFD layout): ASCII, raw binary or Fortran binary.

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
    data = read_bytes(p)
    if _is_binary(data):
        return _read_binary(p, data)
    tok = _Tokens(p, decode(p, data))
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


# ---------------------------------------------------------------------------------------- binary
BINARY_LAYOUTS = ("raw", "fortran")


def _is_binary(data: bytes) -> bool:
    """Whether a file is binary: a NUL byte or a control character outside whitespace."""
    head = data[:4096]
    return b"\x00" in head or any(b < 9 or 13 < b < 32 for b in head)


def _block_arrays(path: Path, dims: list[tuple[int, ...]], flat: list[NDArray]) -> list[NDArray]:
    blocks = []
    for b, (shape, values) in enumerate(zip(dims, flat)):
        size = math.prod(shape)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            axis, node = divmod(int(bad[0]), size)
            ijk = np.unravel_index(node, shape, order="F")
            raise FileFormatError(
                path, f"block {b}: {_XYZ[axis]} of node {tuple(int(v) for v in ijk)} is not finite"
            )
        block = np.empty((*shape, 3))
        for axis in range(3):
            block[..., axis] = values[axis * size : (axis + 1) * size].reshape(shape, order="F")
        blocks.append(block)
    return blocks


def _check_dims(path: Path, dims: NDArray, where: str) -> list[tuple[int, ...]]:
    out = []
    for b, row in enumerate(dims.reshape(-1, 3)):
        if row.min() < 1:
            raise FileFormatError(
                path, f"block {b} has dimensions {row.tolist()}; each must be >= 1 ({where})"
            )
        out.append(tuple(int(v) for v in row))
    return out


def _read_fortran(path: Path, data: bytes) -> list[NDArray] | None:
    """Fortran unformatted multi-block Plot3D (int32 markers), or None if it is not that."""
    pos = 0
    records = []
    while pos < len(data):
        if pos + 4 > len(data):
            return None
        (n,) = np.frombuffer(data, "<i4", 1, pos)
        end = pos + 4 + int(n)
        if n < 0 or end + 4 > len(data):
            return None if not records else _truncated(path, len(records), pos)
        if np.frombuffer(data, "<i4", 1, end)[0] != n:
            return None
        records.append(data[pos + 4 : end])
        pos = end + 4
    if len(records) < 2 or len(records[0]) != 4:
        return None
    nblocks = int(np.frombuffer(records[0], "<i4")[0])
    if nblocks < 1 or len(records[1]) != 12 * nblocks:
        return None
    dims = _check_dims(path, np.frombuffer(records[1], "<i4"), "Fortran record 2")
    if len(records) != 2 + nblocks:
        raise FileFormatError(
            path, f"{nblocks} blocks declared, {len(records) - 2} coordinate records found"
        )
    flat = []
    for b, (shape, rec) in enumerate(zip(dims, records[2:])):
        need = 3 * math.prod(shape) * 8
        if len(rec) != need:
            raise FileFormatError(
                path,
                f"block {b} ({'x'.join(map(str, shape))} nodes) needs a record of {need} bytes of "
                f"float64 x, y, z; it has {len(rec)}",
            )
        flat.append(np.frombuffer(rec, "<f8").astype(np.float64))
    return _block_arrays(path, dims, flat)


def _truncated(path: Path, record: int, offset: int):
    raise FileFormatError(path, f"the file ends inside record {record + 1} (byte {offset})")


def _read_raw(path: Path, data: bytes) -> list[NDArray]:
    """pyGeo/numpy raw stream: int64 block count, int64 dimensions, float64 values."""
    if len(data) < 8:
        raise FileFormatError(path, "a raw binary Plot3D file needs an int64 block count")
    nblocks = int(np.frombuffer(data, "<i8", 1, 0)[0])
    if not 1 <= nblocks <= len(data) // 24:
        raise FileFormatError(
            path,
            f"not a Plot3D file: the raw binary block count reads {nblocks}, and it is not a "
            "Fortran unformatted file either",
        )
    if len(data) < 8 + 24 * nblocks:
        raise FileFormatError(path, f"the file ends inside the dimensions of {nblocks} blocks")
    dims = _check_dims(path, np.frombuffer(data, "<i8", 3 * nblocks, 8), "raw binary header")
    pos = 8 + 24 * nblocks
    need = pos + sum(24 * math.prod(d) for d in dims)
    if len(data) != need:
        raise FileFormatError(
            path,
            f"the block dimensions {dims} need {need} bytes (raw binary: int64 counts, float64 "
            f"coordinates); the file has {len(data)}",
        )
    flat = []
    for shape in dims:
        count = 3 * math.prod(shape)
        flat.append(np.frombuffer(data, "<f8", count, pos).astype(np.float64))
        pos += 8 * count
    return _block_arrays(path, dims, flat)


def _read_binary(path: Path, data: bytes) -> list[NDArray]:
    blocks = _read_fortran(path, data)
    return _read_raw(path, data) if blocks is None else blocks


def _binary_bytes(arrs: list[NDArray], layout: str) -> bytes:
    dims = np.array([a.shape[:3] for a in arrs])
    coords = [
        np.concatenate([a[..., axis].ravel(order="F") for axis in range(3)]).astype("<f8")
        for a in arrs
    ]
    if layout == "raw":
        parts = [np.array([len(arrs)], "<i8").tobytes(), dims.astype("<i8").tobytes()]
        parts += [c.tobytes() for c in coords]
        return b"".join(parts)

    def record(payload: bytes) -> bytes:
        marker = np.array([len(payload)], "<i4").tobytes()
        return marker + payload + marker

    parts = [record(np.array([len(arrs)], "<i4").tobytes()), record(dims.astype("<i4").tobytes())]
    parts += [record(c.tobytes()) for c in coords]
    return b"".join(parts)


# ---------------------------------------------------------------------------------------- writing
def _checked_block(block: ArrayLike, b: int) -> NDArray:
    arr = np.asarray(block, dtype=np.float64)
    if arr.ndim != 4 or arr.shape[3] != 3 or min(arr.shape[:3]) < 1:
        raise InputError(f"`blocks[{b}]` must be an (ni, nj, nk, 3) array, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"`blocks[{b}]` has a non-finite coordinate")
    return arr


def write_plot3d(
    path: PathLike,
    blocks: Sequence[ArrayLike],
    *,
    overwrite: bool = True,
    binary: str | None = None,
) -> Path:
    """Write blocks as a multi-block Plot3D file (pyGeo FFD layout), atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination.
    blocks : sequence of (ni, nj, nk, 3) array_like
        Node coordinates per block.
    overwrite : bool
        Whether an existing file may be replaced.
    binary : {None, "raw", "fortran"}
        ASCII (default) or one of the binary layouts (see the module docstring).

    Returns
    -------
    pathlib.Path
        The file written.  Values are repr-exact (they read back bit-identical); ASCII has one
        line per row of constant ``(j, k)``.
    """
    arrs = [_checked_block(b, i) for i, b in enumerate(blocks)]
    if not arrs:
        raise InputError("`blocks` is empty: a Plot3D file needs at least one block")
    if binary is not None:
        if binary not in BINARY_LAYOUTS:
            raise InputError(f"`binary` must be None or one of {BINARY_LAYOUTS}, got {binary!r}")
        p = Path(path)
        with atomic_write(p, mode="wb", overwrite=overwrite) as fh:
            fh.write(_binary_bytes(arrs, binary))
        return p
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


#: the lattice conventions of :class:`~shapeparam.lattice.lattice.Lattice`, as curvilinear bases
CONVENTION_BASES = {"clamped": "bspline", "blender": "blender-bspline"}


def curvilinear_from_block(block: ArrayLike, *, index: int = 0, **options: Any):
    """A curvilinear lattice whose rest control points are a block's nodes, unchanged.

    Parameters
    ----------
    block : (ni, nj, nk, 3) array_like
        Node coordinates; ``nk = 1`` with every ``z`` equal makes a 2D lattice.
    index : int
        Block number, for messages.
    **options
        ``basis``, ``degree``, ``outside`` of
        :class:`~shapeparam.lattice.curvilinear.CurvilinearLattice`.

    Raises
    ------
    InputError
        Too few nodes on an axis, a degenerate or folded block (the message names the block).
    """
    from ..lattice.curvilinear import CurvilinearLattice

    X = np.asarray(block, dtype=np.float64)
    if X.ndim != 4 or X.shape[3] != 3:
        raise InputError(f"`block` must be an (ni, nj, nk, 3) array, got shape {X.shape}")
    grid = X
    if X.shape[2] == 1:
        z = X[..., 2]
        if not (z == z.flat[0]).all():
            raise InputError(
                f"block {index} has nk = 1 but is not planar (z from {z.min()} to {z.max()}); "
                "a 2D lattice lies in a plane z = const and a 3D one needs nk >= 2"
            )
        grid = X[:, :, 0, :2]
    if min(grid.shape[:-1]) < 2:
        raise InputError(
            f"block {index} has {X.shape[:3]} nodes; a lattice needs >= 2 on every axis"
        )
    try:
        return CurvilinearLattice(grid, **options)
    except InputError as exc:
        raise InputError(f"block {index}: {exc}") from None


def read_lattices(
    path: PathLike, *, convention: str | None = None, **options: Any
) -> list[CurvilinearLattice]:
    """Lattices of a Plot3D FFD file, one per block, on the file's control points (pyGeo's map).

    Parameters
    ----------
    path : str or os.PathLike
        A pyGeo-style Plot3D file (ASCII or binary).
    convention : {"clamped", "blender"}, optional
        Shorthand for ``basis="bspline"`` (pyGeo's clamped B-spline volume, the default) or
        ``basis="blender-bspline"``.
    **options
        ``basis``, ``degree`` (per axis; default ``min(3, n - 1)``, pyGeo's order
        ``min(4, n)``), ``outside``: passed to
        :class:`~shapeparam.lattice.curvilinear.CurvilinearLattice`.

    Raises
    ------
    FileFormatError
        Malformed file, or a block that is not a valid lattice (the message names the block).
    """
    if convention is not None:
        if convention not in CONVENTION_BASES:
            raise InputError(
                f"unknown lattice `convention` {convention!r}; choose one of "
                f"{sorted(CONVENTION_BASES)}"
            )
        if "basis" in options:
            raise InputError("give either `convention` or `basis`, not both")
        options["basis"] = CONVENTION_BASES[convention]
    out = []
    for b, block in enumerate(read_plot3d(path)):
        try:
            out.append(curvilinear_from_block(block, index=b, **options))
        except InputError as exc:
            raise FileFormatError(path, str(exc)) from None
    return out


def read_lattice(
    path: PathLike, *, block: int | None = None, convention: str | None = None, **options: Any
) -> CurvilinearLattice:
    """The lattice of one block of a Plot3D FFD file.

    Parameters
    ----------
    path : str or os.PathLike
        A pyGeo-style Plot3D file.
    block : int, optional
        Which block; required when the file has several.
    convention, **options
        As for :func:`read_lattices`.
    """
    return pick_block(read_lattices(path, convention=convention, **options), block, path)


def pick_block(items: Sequence[Any], block: int | None, path: PathLike) -> Any:
    """Block ``block`` of a file's blocks; with ``None``, the only one (else an error naming the file).

    Raises
    ------
    InputError
        ``block`` is out of range, or missing for a file of several blocks.
    """
    lattices = list(items)
    if block is None:
        if len(lattices) != 1:
            raise InputError(
                f"{path} has {len(lattices)} blocks; choose one with `block` "
                f"(0..{len(lattices) - 1})"
            )
        return lattices[0]
    if not 0 <= block < len(lattices):
        raise InputError(f"`block` {block} is out of range 0..{len(lattices) - 1} for {path}")
    return lattices[block]


def write_lattice(
    path: PathLike,
    lattices: Lattice | CurvilinearLattice | Sequence[Lattice | CurvilinearLattice],
    D: ArrayLike | Sequence[ArrayLike | None] | None = None,
    *,
    overwrite: bool = True,
    binary: str | None = None,
) -> Path:
    """Export lattice control grids (rest or displaced by ``D``) as a Plot3D FFD file.

    Parameters
    ----------
    path : str or os.PathLike
        Destination.
    lattices : Lattice, CurvilinearLattice or a sequence of them
        One block per lattice: its rest control grid (plus ``D``).
    D : array_like or sequence of array_like, optional
        Control displacements of each lattice (see :func:`block_from_lattice`).
    overwrite : bool
        Whether an existing file may be replaced.
    binary : {None, "raw", "fortran"}
        ASCII (default) or a binary layout.
    """
    if hasattr(lattices, "control_grid"):  # one lattice (the format module imports no backend)
        lattices, D = [lattices], [D]
    lattices = list(lattices)
    disps = [None] * len(lattices) if D is None else list(D)  # type: ignore[arg-type]
    if len(disps) != len(lattices):
        raise InputError(f"`D` has {len(disps)} entries for {len(lattices)} lattices")
    blocks = [block_from_lattice(lat, d) for lat, d in zip(lattices, disps, strict=True)]
    return write_plot3d(path, blocks, overwrite=overwrite, binary=binary)

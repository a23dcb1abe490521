"""Airfoil coordinate files (``.dat``): Selig and Lednicer layouts, read and written.

Selig
    A name line, then ``x y`` pairs running from the upper trailing edge over the leading edge
    to the lower trailing edge.
Lednicer
    A name line, a counts line ``n_upper n_lower`` (often written ``61. 61.``), then the upper
    surface from leading to trailing edge and the lower surface from leading to trailing edge,
    the blocks usually separated by blank lines.

:func:`read_airfoil` recognises the layout (a counts line of two integers >= 2, larger than any
coordinate, whose sum is the number of coordinate rows) and always returns the Selig order, as a
closed 2D :class:`~shapeparam.geometry.Geometry`; a Lednicer leading edge given on both surfaces
is merged into one vertex.  Coordinates are written repr-exact, so a file written by
:func:`write_airfoil` reads back bit-identical.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import FileFormatError, InputError
from ..geometry import Geometry
from ._text import data_rows, decode, fmt_row, parse_rows, read_bytes
from .atomic import atomic_write

__all__ = ["first_crossing", "read_airfoil", "write_airfoil"]

PathLike = str | os.PathLike[str]
_LAYOUTS = ("selig", "lednicer")


def _two_numbers(line: str) -> tuple[float, float] | None:
    parts = line.split()
    if len(parts) != 2:
        return None
    try:
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        return None
    return a, b


def _counts(line: str) -> tuple[int, int] | None:
    """``(n_upper, n_lower)`` if ``line`` looks like a Lednicer counts line."""
    pair = _two_numbers(line)
    if pair is None or not all(np.isfinite(pair)):
        return None
    nu, nl = pair
    if nu.is_integer() and nl.is_integer() and nu >= 2 and nl >= 2:
        return int(nu), int(nl)
    return None


def read_airfoil(path: PathLike) -> Geometry:
    """Read a Selig or Lednicer airfoil ``.dat`` file (layout detected).

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    Geometry
        2D, ``closed=True``, points ``(n, 2)`` in Selig order (upper trailing edge → leading
        edge → lower trailing edge), ``name`` from the header line (the file stem when the file
        has none), ``metadata["format"]`` the layout read (``"selig"`` or ``"lednicer"``).

    Raises
    ------
    FileFormatError
        Empty file, a line without exactly two numbers, a non-numeric token, a NaN coordinate,
        Lednicer counts that do not match the data, fewer than three points.  The message names
        the file and the line.
    """
    p = Path(path)
    rows = data_rows(decode(p, read_bytes(p)))
    head_line, head = rows[0]
    if _two_numbers(head) is None:
        name, body = head.strip(), rows[1:]
    else:  # no name line: coordinates from the first line on
        name, body = p.stem, rows
    if not body:
        raise FileFormatError(p, "no coordinates after the name line", line=head_line)
    counts = _counts(body[0][1])
    if counts is not None:
        coords = parse_rows(p, body[1:], 2, what="point", columns="x y", first=1)
        nu, nl = counts
        scale = float(np.abs(coords).max()) if coords.size else 0.0
        if nu + nl == len(coords):
            points = _merge_lednicer(coords[:nu], coords[nu:])
            return _geometry(p, points, name, "lednicer", body[0][0])
        if max(nu, nl) > scale:
            raise FileFormatError(
                p,
                f"the Lednicer counts line declares {nu} upper and {nl} lower points, but "
                f"{len(coords)} coordinate rows follow",
                line=body[0][0],
            )
    points = parse_rows(p, body, 2, what="point", columns="x y")
    pair = _two_numbers(body[0][1])
    rest = np.abs(points[1:]).max() if len(points) > 1 else 0.0
    if pair is not None and min(pair) >= 2 and min(pair) > 2 * rest:
        raise FileFormatError(
            p,
            f"{body[0][1].strip()!r} looks like a Lednicer counts line (far larger than every "
            "coordinate), but the counts must be whole numbers whose sum is the number of rows",
            line=body[0][0],
        )
    return _geometry(p, points, name, "selig", body[0][0])


def _merge_lednicer(upper: NDArray, lower: NDArray) -> NDArray:
    """Selig order from Lednicer blocks (both LE → TE); a shared leading edge appears once."""
    if np.array_equal(upper[0], lower[0]):
        lower = lower[1:]
    return np.concatenate([upper[::-1], lower])


def _geometry(p: Path, points: NDArray, name: str, layout: str, line: int) -> Geometry:
    if len(points) < 3:
        raise FileFormatError(
            p, f"an airfoil needs at least 3 points, the file has {len(points)}", line=line
        )
    geometry = Geometry(points, closed=True, name=name, metadata={"format": layout})
    crossing = _first_crossing(geometry.points)  # after the coordinate checks: no overflow
    if crossing is not None:
        i, j = crossing
        raise FileFormatError(
            p,
            f"the outline crosses itself (segment {i}-{i + 1} crosses segment {j}-"
            f"{(j + 1) % len(points)}, counting points from 0): the points are out of order",
        )
    return geometry


def _first_crossing(points: NDArray, chunk: int = 512) -> tuple[int, int] | None:
    """The first pair ``(i, j)`` of non-adjacent segments of the closed polyline that cross
    properly, or ``None``.  ``O(n²)`` in blocks of ``chunk`` segments."""
    a = points
    b = np.roll(points, -1, axis=0)
    n = len(a)
    if n < 4:
        return None

    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0]
        )

    idx = np.arange(n)
    for start in range(0, n, chunk):
        sl = slice(start, min(start + chunk, n))
        A, B = a[sl, None], b[sl, None]
        d1, d2 = orient(A, B, a[None]), orient(A, B, b[None])
        d3, d4 = orient(a[None], b[None], A), orient(a[None], b[None], B)
        cross = (d1 * d2 < 0) & (d3 * d4 < 0)
        i = idx[sl, None]
        gap = np.abs(i - idx[None])
        cross &= (gap > 1) & (gap < n - 1)
        hits = np.argwhere(cross)
        if hits.size:
            k, j = hits[0]
            return int(start + k), int(j)
    return None


def first_crossing(points: NDArray) -> tuple[int, int] | None:
    """Where a closed 2D outline crosses itself: the first segments ``(i, j)`` that cross.

    Segment ``i`` runs from point ``i`` to point ``i + 1`` (the last one back to point 0).

    Parameters
    ----------
    points : (n, 2) ndarray
        The outline's points, in order.

    Returns
    -------
    tuple of int or None
        ``(i, j)`` with ``i < j``, or ``None`` for a simple outline.

    Examples
    --------
    >>> first_crossing(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])) is None
    True
    >>> first_crossing(np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]))
    (0, 2)
    """
    return _first_crossing(np.asarray(points, dtype=np.float64))


# ---------------------------------------------------------------------------------------- writing
def write_airfoil(
    path: PathLike,
    geometry: Geometry,
    *,
    layout: Literal["selig", "lednicer"] | None = None,
    name: str | None = None,
    overwrite: bool = True,
) -> Path:
    """Write a 2D geometry (Selig-ordered points) as an airfoil ``.dat`` file, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination.
    geometry : Geometry
        2D points ``(n, 2)``, n >= 3, ordered upper trailing edge → leading edge → lower
        trailing edge.
    layout : {"selig", "lednicer"}, optional
        File layout; ``None`` keeps the one recorded by :func:`read_airfoil`, else Selig.
        Lednicer splits the loop at the leading edge (the vertex of smallest x), which then
        appears in both blocks.
    name : str, optional
        The header line; ``geometry.name`` by default.
    overwrite : bool
        Whether an existing file may be replaced.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    InputError
        Not a 2D geometry of at least 3 points, or an unknown layout.
    """
    if geometry.dim != 2 or geometry.n_points < 3:
        raise InputError(
            f"`geometry` {geometry.name!r} must be 2D with at least 3 points to be written as an "
            f"airfoil file (got dimension {geometry.dim}, {geometry.n_points} points)"
        )
    if layout is None:
        recorded = geometry.metadata.get("format")
        layout = recorded if recorded in _LAYOUTS else "selig"  # type: ignore[assignment]
    if layout not in _LAYOUTS:
        raise InputError(f"`layout` must be one of {_LAYOUTS}, got {layout!r}")
    raw = str(geometry.name if name is None else name)
    title = " ".join("".join(c if c.isprintable() else " " for c in raw).split()) or "airfoil"
    if _two_numbers(title) is not None:  # would read back as a coordinate line
        title = f"airfoil {title}"
    pts = geometry.points
    lines = [title]
    if layout == "selig":
        lines += [fmt_row(row) for row in pts]
    else:
        ile = int(np.argmin(pts[:, 0]))
        upper, lower = pts[: ile + 1][::-1], pts[ile:]
        if len(upper) < 2 or len(lower) < 2:
            raise InputError(
                f"`geometry` {geometry.name!r}: the leading edge (smallest x) is vertex {ile}, "
                "an end of the loop; a Lednicer file needs points on both sides of it"
            )
        lines += [f"{len(upper)}. {len(lower)}.", ""]
        lines += [fmt_row(row) for row in upper] + [""]
        lines += [fmt_row(row) for row in lower]
    p = Path(path)
    with atomic_write(p, overwrite=overwrite) as fh:
        fh.write("\n".join(lines) + "\n")
    return p

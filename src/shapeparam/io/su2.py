"""SU2 native volume meshes (``.su2``, ASCII, single zone): reader and writer.

The format, as SU2 reads it (sections found by keyword, ``%`` starts a comment)::

    NDIME= 2
    NELEM= 2                    one line per element: VTK type id, corner indices [, index]
    9 0 1 4 3 0
    9 1 2 5 4 1
    NPOIN= 6                    one line per point: coordinates [, index]
    0.0 0.0 0
    ...
    NMARK= 1
    MARKER_TAG= airfoil
    MARKER_ELEMS= 2             boundary elements: VTK type id and corners
    3 0 1
    3 1 2

Element types: line 3, triangle 5, quad 9, tetrahedron 10, hexahedron 12, prism 13,
pyramid 14.  :func:`write_su2` of a mesh read from a file reproduces that file byte for byte
except the coordinates of the point lines (trailing point indices, comments and line endings
kept); a mesh built in memory is written in SU2's canonical layout.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError
from .atomic import atomic_write
from .volume_mesh import CELL_CORNERS, VTK_IDS, CellBlock, VolumeMesh, blocks_from

__all__ = ["read_su2", "write_su2"]

PathLike = str | os.PathLike[str]
_TYPE_OF_ID = {v: k for k, v in VTK_IDS.items()}


def _strip(line: bytes) -> bytes:
    return line.split(b"%", 1)[0].strip()


def _keyword(line: bytes) -> tuple[str, str] | None:
    text = _strip(line)
    if b"=" not in text:
        return None
    key, _, value = text.partition(b"=")
    return key.strip().upper().decode("ascii", "replace"), value.strip().decode("ascii", "replace")


def _count(p: Path, value: str, key: str, lineno: int) -> int:
    try:
        n = int(value.split()[0])
    except (ValueError, IndexError):
        raise FileFormatError(p, f"{key}= needs a count, got {value!r}", line=lineno) from None
    if n < 0:
        raise FileFormatError(p, f"{key}= must not be negative, got {n}", line=lineno)
    return n


def _data_lines(
    p: Path, lines: list[bytes], start: int, n: int, what: str
) -> tuple[list[int], int]:
    """Indices of the next ``n`` non-blank, non-comment lines from ``start``; and the end."""
    out, i = [], start
    while len(out) < n:
        if i >= len(lines):
            raise FileFormatError(
                p,
                f"{what}: the file ends after {len(out)} of {n} entries (truncated section)",
                line=len(lines),
            )
        text = _strip(lines[i])
        if text:
            if _keyword(lines[i]) is not None:
                raise FileFormatError(
                    p,
                    f"{what}: found {text.decode(errors='replace')!r} after {len(out)} of "
                    f"{n} entries (inconsistent count)",
                    line=i + 1,
                )
            out.append(i)
        i += 1
    return out, i


def _elements(
    p: Path, lines: list[bytes], idx: list[int], what: str, allowed: tuple[str, ...]
) -> tuple[CellBlock, ...]:
    groups: dict[str, list[list[int]]] = {}
    for i in idx:
        tok = _strip(lines[i]).split()
        try:
            vals = [int(t) for t in tok]
        except ValueError:
            raise FileFormatError(p, f"{what}: element line must be integers", line=i + 1) from None
        kind = _TYPE_OF_ID.get(vals[0])
        if kind is None or kind not in allowed:
            raise FileFormatError(
                p,
                f"{what}: unknown or unsupported element type {vals[0]} (allowed here: "
                + ", ".join(f"{VTK_IDS[t]} {t}" for t in allowed)
                + ")",
                line=i + 1,
            )
        k = CELL_CORNERS[kind]
        if len(vals) - 1 not in (k, k + 1):
            raise FileFormatError(
                p,
                f"{what}: a {kind} (type {vals[0]}) needs {k} corners, the line has "
                f"{len(vals) - 1} numbers",
                line=i + 1,
            )
        groups.setdefault(kind, []).append(vals[1 : 1 + k])
    return blocks_from([(t, np.array(c, dtype=np.int64)) for t, c in groups.items()])


def read_su2(path: PathLike) -> VolumeMesh:
    """Read a single-zone ASCII SU2 mesh.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    VolumeMesh
        ``format="su2"``; its ``extra`` records the point lines so that :func:`write_su2`
        can reproduce the file except the coordinates.

    Raises
    ------
    FileFormatError
        Missing ``NDIME``/``NELEM``/``NPOIN``, several zones, unknown element type, wrong
        number of corners, an element referring to a missing point, a count that does not match
        the section (the message names the line).
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise FileFormatError(p, f"cannot read: {exc.strerror or exc}") from exc
    lines = data.splitlines(keepends=True)
    ndime = None
    cells: tuple[CellBlock, ...] = ()
    points = None
    point_lines: list[int] = []
    markers: dict[str, tuple[CellBlock, ...]] = {}
    seen: set[str] = set()
    i = 0
    while i < len(lines):
        kw = _keyword(lines[i])
        if kw is None:
            if _strip(lines[i]):
                raise FileFormatError(
                    p,
                    f"unexpected line {_strip(lines[i]).decode(errors='replace')[:40]!r} "
                    "outside any section",
                    line=i + 1,
                )
            i += 1
            continue
        key, value = kw
        lineno = i + 1
        i += 1
        if key == "NZONE" and _count(p, value, key, lineno) > 1:
            raise FileFormatError(p, "multi-zone SU2 meshes are not supported", line=lineno)
        if key in ("NZONE", "IZONE"):
            continue
        if key == "NDIME":
            ndime = _count(p, value, key, lineno)
            if ndime not in (2, 3):
                raise FileFormatError(p, f"NDIME must be 2 or 3, got {ndime}", line=lineno)
        elif key == "NELEM":
            if ndime is None:
                raise FileFormatError(p, "NELEM before NDIME", line=lineno)
            n = _count(p, value, key, lineno)
            idx, i = _data_lines(p, lines, i, n, "NELEM")
            allowed = (
                ("triangle", "quad") if ndime == 2 else ("tetra", "hexahedron", "wedge", "pyramid")
            )
            cells = _elements(p, lines, idx, "NELEM", allowed)
        elif key == "NPOIN":
            if ndime is None:
                raise FileFormatError(p, "NPOIN before NDIME", line=lineno)
            n = _count(p, value, key, lineno)
            point_lines, i = _data_lines(p, lines, i, n, "NPOIN")
            pts = np.empty((n, ndime))
            for r, li in enumerate(point_lines):
                tok = _strip(lines[li]).split()
                if len(tok) < ndime:
                    raise FileFormatError(
                        p, f"NPOIN: a point needs {ndime} coordinates, got {len(tok)}", line=li + 1
                    )
                try:
                    pts[r] = [float(t) for t in tok[:ndime]]
                except ValueError:
                    raise FileFormatError(
                        p, "NPOIN: coordinates must be numbers", line=li + 1
                    ) from None
            points = pts
        elif key == "NMARK":
            n_mark = _count(p, value, key, lineno)
            for _ in range(n_mark):
                while i < len(lines) and not _strip(lines[i]):
                    i += 1
                tag = _keyword(lines[i]) if i < len(lines) else None
                if tag is None or tag[0] != "MARKER_TAG":
                    raise FileFormatError(
                        p,
                        f"NMARK= {n_mark}: expected MARKER_TAG= after {len(markers)} markers",
                        line=min(i + 1, len(lines)),
                    )
                name = tag[1]
                i += 1
                while i < len(lines) and not _strip(lines[i]):
                    i += 1
                elems = _keyword(lines[i]) if i < len(lines) else None
                if elems is None or elems[0] != "MARKER_ELEMS":
                    raise FileFormatError(
                        p, f"marker {name!r}: expected MARKER_ELEMS=", line=min(i + 1, len(lines))
                    )
                m = _count(p, elems[1], "MARKER_ELEMS", i + 1)
                idx, i = _data_lines(p, lines, i + 1, m, f"marker {name!r}")
                allowed = ("line",) if ndime == 2 else ("triangle", "quad")
                markers[name] = _elements(p, lines, idx, f"marker {name!r}", allowed)
        else:
            continue  # other keywords (e.g. NPERIODIC) carry no geometry
        seen.add(key)
    for key in ("NDIME", "NELEM", "NPOIN"):
        if key not in seen:
            raise FileFormatError(p, f"no {key}= section (not an SU2 mesh, or truncated)")
    try:
        return VolumeMesh(
            points,
            cells,
            markers,
            source=p,
            format="su2",
            extra={"point_lines": point_lines, "n_lines": len(lines), "size": len(data)},
        )
    except InputError as exc:  # an element refers to a missing point
        raise FileFormatError(p, str(exc)) from None


def _fmt(row: np.ndarray) -> bytes:
    return b"\t".join(repr(float(v)).encode() for v in row)


def write_su2(path: PathLike, mesh: VolumeMesh, *, overwrite: bool = False) -> Path:
    """Write a mesh as SU2 native ASCII.

    Parameters
    ----------
    path : str or os.PathLike
    mesh : VolumeMesh
        Read from an SU2 file (then only the coordinates of that file change) or built in
        memory (cells and markers of SU2 element types).
    overwrite : bool

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileFormatError
        The mesh has OpenFOAM polyhedra, or its SU2 source changed since it was read.
    """
    out = Path(path)
    if mesh.topology is not None:
        raise FileFormatError(out, "an OpenFOAM polyhedral mesh cannot be written as SU2")
    if mesh.format == "su2" and mesh.source is not None:
        body = _rewrite_source(mesh)
    else:
        body = _canonical(mesh)
    with atomic_write(out, mode="wb", overwrite=overwrite) as fh:
        fh.write(body)
    return out


def _rewrite_source(mesh: VolumeMesh) -> bytes:
    src = Path(mesh.source)
    try:
        data = src.read_bytes()
    except OSError as exc:
        raise FileFormatError(
            src, f"cannot re-read the source mesh: {exc.strerror or exc}"
        ) from exc
    lines = data.splitlines(keepends=True)
    point_lines = mesh.extra["point_lines"]
    if len(lines) != mesh.extra["n_lines"] or len(data) != mesh.extra["size"]:
        raise FileFormatError(src, "the source mesh changed since it was read; read it again")
    d = mesh.dim
    for r, li in enumerate(point_lines):
        line = lines[li]
        body = line.rstrip(b"\r\n")
        ending = line[len(body) :]
        code, pct, comment = body.partition(b"%")
        tok = code.split()
        rest = b"\t".join(tok[d:])
        new = _fmt(mesh.points[r]) + (b"\t" + rest if rest else b"")
        lines[li] = new + (pct + comment if pct else b"") + ending
    return b"".join(lines)


def _canonical(mesh: VolumeMesh) -> bytes:
    d = mesh.dim
    parts = [f"NDIME= {d}\n".encode()]
    n_elem = sum(len(b) for b in mesh.cells)
    parts.append(f"NELEM= {n_elem}\n".encode())
    k = 0
    for b in mesh.cells:
        tid = VTK_IDS[b.type]
        for row in b.connectivity:
            parts.append((f"{tid}\t" + "\t".join(map(str, row.tolist())) + f"\t{k}\n").encode())
            k += 1
    parts.append(f"NPOIN= {mesh.n_points}\n".encode())
    for i, row in enumerate(mesh.points):
        parts.append(_fmt(row) + f"\t{i}\n".encode())
    parts.append(f"NMARK= {len(mesh.markers)}\n".encode())
    for name, blocks in mesh.markers.items():
        parts.append(f"MARKER_TAG= {name}\n".encode())
        parts.append(f"MARKER_ELEMS= {sum(len(b) for b in blocks)}\n".encode())
        for b in blocks:
            tid = VTK_IDS[b.type]
            for row in b.connectivity:
                parts.append((f"{tid}\t" + "\t".join(map(str, row.tolist())) + "\n").encode())
    return b"".join(parts)

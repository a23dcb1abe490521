"""SU2 native volume meshes (``.su2``, ASCII): reader and writer, one zone or several.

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

A multi-zone file starts with ``NZONE= n`` and holds ``IZONE= 1`` ... ``IZONE= n`` sections, each
a mesh as above (``NDIME`` may be given once before the first): :func:`read_su2_zones` and
:func:`write_su2_zones` read and write it (a rewrite again changes the coordinates only);
:func:`read_su2` refuses it, pointing there.
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError
from .atomic import atomic_write
from .volume_mesh import CELL_CORNERS, VTK_IDS, CellBlock, VolumeMesh, blocks_from

__all__ = ["read_su2", "read_su2_zones", "write_su2", "write_su2_zones"]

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
    data, lines = _read_lines(p)
    starts, n_zones = _zones(p, lines)
    if n_zones > 1:
        raise FileFormatError(
            p,
            f"a multi-zone SU2 mesh (NZONE= {n_zones}): read it with read_su2_zones",
            line=starts[0] + 1 if starts else None,
        )
    return _parse(p, data, lines, 0, len(lines))


def read_su2_zones(path: PathLike) -> list[VolumeMesh]:
    """Read every zone of an ASCII SU2 mesh (``NZONE= n``, then ``IZONE= 1`` ... sections).

    A single-zone file gives a list of one mesh.  Each zone's ``extra`` records its zone number
    and point lines, so that :func:`write_su2_zones` reproduces the file except the
    coordinates.

    Raises
    ------
    FileFormatError
        ``NZONE`` disagrees with the ``IZONE`` sections, zones out of order, or any error of
        :func:`read_su2` inside a zone (the line is the file's).
    """
    p = Path(path)
    data, lines = _read_lines(p)
    starts, n_zones = _zones(p, lines)
    if n_zones <= 1 and not starts:
        return [_parse(p, data, lines, 0, len(lines))]
    head = _preamble_ndime(p, lines, starts[0])
    bounds = [*starts, len(lines)]
    return [
        _parse(p, data, lines, lo + 1, hi, zone=k, ndime=head)
        for k, (lo, hi) in enumerate(itertools.pairwise(bounds))
    ]


#: sections SU2 writes after the mesh whose data rows are not geometry (the FFD box that SU2_DEF
#: embeds, periodic transforms); their rows are skipped, and kept as they are on a rewrite
_DATA_SECTIONS = ("FFD_", "NPERIODIC", "PERIODIC_INDEX")


def _read_lines(p: Path) -> tuple[bytes, list[bytes]]:
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise FileFormatError(p, f"cannot read: {exc.strerror or exc}") from exc
    return data, data.splitlines(keepends=True)


def _zones(p: Path, lines: list[bytes]) -> tuple[list[int], int]:
    """Line indices of the ``IZONE=`` keywords and the ``NZONE`` count (1 if absent)."""
    n_zones, starts, at = 1, [], None
    for i, line in enumerate(lines):
        kw = _keyword(line)
        if kw is None:
            continue
        if kw[0] == "NZONE":
            n_zones, at = _count(p, kw[1], "NZONE", i + 1), i + 1
        elif kw[0] == "IZONE":
            k = _count(p, kw[1], "IZONE", i + 1)
            if k != len(starts) + 1:
                raise FileFormatError(
                    p, f"IZONE= {k} where zone {len(starts) + 1} was expected", line=i + 1
                )
            starts.append(i)
    if starts and len(starts) != n_zones:
        raise FileFormatError(
            p,
            f"multi-zone: NZONE= {n_zones} but {len(starts)} IZONE= sections (truncated?)",
            line=at,
        )
    if n_zones > 1 and not starts:
        raise FileFormatError(p, f"multi-zone: NZONE= {n_zones} but no IZONE= sections", line=at)
    return starts, n_zones


def _preamble_ndime(p: Path, lines: list[bytes], end: int) -> int | None:
    """An ``NDIME`` given once before the first zone (zones may then omit theirs)."""
    for i in range(end):
        kw = _keyword(lines[i])
        if kw is not None and kw[0] == "NDIME":
            return _count(p, kw[1], "NDIME", i + 1)
    return None


def _parse(
    p: Path,
    data: bytes,
    lines: list[bytes],
    lo: int,
    hi: int,
    *,
    zone: int | None = None,
    ndime: int | None = None,
) -> VolumeMesh:
    """The mesh in ``lines[lo:hi]`` (one zone, or the whole single-zone file)."""
    where = "" if zone is None else f"zone {zone + 1}: "
    cells: tuple[CellBlock, ...] = ()
    points = None
    point_lines: list[int] = []
    markers: dict[str, tuple[CellBlock, ...]] = {}
    seen: set[str] = set()
    if ndime is not None:
        seen.add("NDIME")
    i = lo
    while i < hi:
        kw = _keyword(lines[i])
        if kw is None:
            if _strip(lines[i]):
                raise FileFormatError(
                    p,
                    f"{where}unexpected line {_strip(lines[i]).decode(errors='replace')[:40]!r} "
                    "outside any section",
                    line=i + 1,
                )
            i += 1
            continue
        key, value = kw
        lineno = i + 1
        i += 1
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
                while i < hi and not _strip(lines[i]):
                    i += 1
                tag = _keyword(lines[i]) if i < hi else None
                if tag is None or tag[0] != "MARKER_TAG":
                    raise FileFormatError(
                        p,
                        f"NMARK= {n_mark}: expected MARKER_TAG= after {len(markers)} markers",
                        line=min(i + 1, hi),
                    )
                name = tag[1]
                i += 1
                while i < hi and not _strip(lines[i]):
                    i += 1
                elems = _keyword(lines[i]) if i < hi else None
                if elems is None or elems[0] != "MARKER_ELEMS":
                    raise FileFormatError(
                        p, f"marker {name!r}: expected MARKER_ELEMS=", line=min(i + 1, hi)
                    )
                m = _count(p, elems[1], "MARKER_ELEMS", i + 1)
                idx, i = _data_lines(p, lines, i + 1, m, f"marker {name!r}")
                allowed = ("line",) if ndime == 2 else ("triangle", "quad")
                markers[name] = _elements(p, lines, idx, f"marker {name!r}", allowed)
        else:
            if key.startswith(_DATA_SECTIONS):
                # an FFD box or periodic transform: its rows carry no geometry of the mesh
                while i < hi and _keyword(lines[i]) is None:
                    i += 1
            continue  # other keywords carry no geometry
        seen.add(key)
    for key in ("NDIME", "NELEM", "NPOIN"):
        if key not in seen:
            raise FileFormatError(p, f"{where}no {key}= section (not an SU2 mesh, or truncated)")
    try:
        return VolumeMesh(
            points,
            cells,
            markers,
            source=p,
            format="su2",
            extra={
                "point_lines": point_lines,
                "n_lines": len(lines),
                "size": len(data),
                "zone": zone,
            },
        )
    except InputError as exc:  # an element refers to a missing point
        raise FileFormatError(p, f"{where}{exc}") from None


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


def write_su2_zones(path: PathLike, zones: list[VolumeMesh], *, overwrite: bool = False) -> Path:
    """Write several zones as one multi-zone SU2 file (``NZONE= n``, ``IZONE= k`` sections).

    Parameters
    ----------
    path : str or os.PathLike
    zones : list of VolumeMesh
        All the zones of one file read by :func:`read_su2_zones` (then only their coordinates
        change, byte for byte otherwise), or meshes built in memory (canonical layout).
    overwrite : bool

    Returns
    -------
    pathlib.Path
    """
    out = Path(path)
    if not zones:
        raise InputError("`zones` must hold at least one mesh")
    for k, z in enumerate(zones):
        if z.topology is not None:
            raise FileFormatError(
                out, f"zone {k + 1} is an OpenFOAM polyhedral mesh; it cannot be written as SU2"
            )
    sources = {None if z.source is None else Path(z.source) for z in zones}
    from_file = all(z.format == "su2" and z.source is not None for z in zones)
    if (
        from_file
        and len(sources) == 1
        and [z.extra.get("zone") for z in zones] == list(range(len(zones)))
    ):
        body = _rewrite_source(*zones)
    else:
        parts = [f"NZONE= {len(zones)}\n".encode()]
        for k, z in enumerate(zones):
            parts.append(f"IZONE= {k + 1}\n".encode())
            parts.append(_canonical(z))
        body = b"".join(parts)
    with atomic_write(out, mode="wb", overwrite=overwrite) as fh:
        fh.write(body)
    return out


def _rewrite_source(*meshes: VolumeMesh) -> bytes:
    mesh = meshes[0]
    src = Path(mesh.source)
    try:
        data = src.read_bytes()
    except OSError as exc:
        raise FileFormatError(
            src, f"cannot re-read the source mesh: {exc.strerror or exc}"
        ) from exc
    lines = data.splitlines(keepends=True)
    if len(lines) != mesh.extra["n_lines"] or len(data) != mesh.extra["size"]:
        raise FileFormatError(src, "the source mesh changed since it was read; read it again")
    for m in meshes:
        _rewrite_points(lines, m)
    return b"".join(lines)


def _rewrite_points(lines: list[bytes], mesh: VolumeMesh) -> None:
    """Replace the coordinates on ``mesh``'s point lines of its source file, in place."""
    point_lines = mesh.extra["point_lines"]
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

"""Cart3D ``.tri`` surface triangulations, ASCII and binary, read and written.

The format (Cart3D's native surface description) stores, in order:

1. a header: ``nVerts nTris`` and optionally ``nScalars`` (the ``.triq`` flavour);
2. ``nVerts`` vertices ``x y z``;
3. ``nTris`` triangles, three **1-based** vertex indices each;
4. optionally ``nTris`` integer component ids, one per triangle;
5. optionally ``nVerts`` rows of ``nScalars`` per-vertex scalars (only when ``nScalars > 0``).

ASCII files carry one record per line (as Cart3D writes them): one vertex, one triangle, one
component id or one row of scalars per line.  Binary files are Fortran *unformatted sequential*:
each of the sections above is one record framed by 4-byte record-length markers; integers are
int32, coordinates float32 (single precision) or float64 (double precision), little- or big-endian.
:func:`read_tri` detects the variant from the first record marker.

In shapeparam terms a ``.tri`` file is a :class:`~shapeparam.geometry.Geometry` with ``points``
``(n, 3)``, 0-based ``faces`` ``(m, 3)`` and per-face ``components`` ``(m,)``.  The file cannot
carry named sections.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FileFormatError, InputError
from ..geometry import Geometry
from ._text import Rows, data_rows, decode, fmt_row, parse_rows, read_bytes
from .atomic import atomic_write

__all__ = ["read_tri", "write_tri"]

PathLike = str | os.PathLike[str]
_INT32_MAX = 2**31 - 1


# ---------------------------------------------------------------------------------------- reading
def read_tri(path: PathLike) -> Geometry:
    """Read a Cart3D ``.tri`` file (ASCII or binary, detected from the content).

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    Geometry
        ``points`` (n, 3), 0-based ``faces`` (m, 3), ``components`` (m,) when the file has them
        (else ``None``), ``name`` the file stem.  ``metadata`` records the variant read
        (``"encoding"``: ``"ascii"`` or ``"binary"``, ``"precision"``, ``"endian"``) so that
        :func:`write_tri` can write the same one, and ``"scalars"`` (n, nScalars) when present.

    Raises
    ------
    FileFormatError
        Malformed file: truncated, wrong counts, a non-numeric token, NaN coordinates, a vertex
        index out of range, a non-triangular face, an empty file.  The message names the file and
        the line (ASCII) or byte offset (binary).
    """
    p = Path(path)
    data = read_bytes(p)
    endian = _binary_endian(data)
    if endian is None:
        points, faces, comps, scalars = _read_ascii(p, decode(p, data))
        meta: dict[str, object] = {"encoding": "ascii", "precision": "double", "endian": "little"}
    else:
        points, faces, comps, scalars, precision = _read_binary(p, data, endian)
        meta = {"encoding": "binary", "precision": precision, "endian": endian}
    meta["format"] = "cart3d"
    if scalars is not None:
        meta["scalars"] = scalars
    return Geometry(points, faces=faces, components=comps, name=p.stem, metadata=meta)


def _binary_endian(data: bytes) -> Literal["little", "big"] | None:
    """The byte order of a binary file, from its first record marker (8 or 12 bytes)."""
    if len(data) < 4:
        return None
    for endian in ("little", "big"):
        if int.from_bytes(data[:4], endian, signed=True) in (8, 12):  # type: ignore[arg-type]
            return endian  # type: ignore[return-value]
    return None


def _header_counts(path: Path, values: list[int], where: dict[str, int]) -> tuple[int, int, int]:
    n_verts, n_tris = values[0], values[1]
    n_scalars = values[2] if len(values) == 3 else 0
    if n_verts <= 0:
        raise FileFormatError(path, f"the header declares {n_verts} vertices", **where)
    if n_tris < 0 or n_scalars < 0:
        raise FileFormatError(
            path, f"the header declares {n_tris} triangles and {n_scalars} scalars", **where
        )
    return n_verts, n_tris, n_scalars


def _check_indices(
    path: Path,
    faces: NDArray,
    n_verts: int,
    *,
    line_of: Callable[[int], int] | None = None,
    byte_of: Callable[[int], int] | None = None,
) -> None:
    """Faces (0-based) must reference vertices 0..n-1; name the first bad triangle."""
    bad = (faces < 0) | (faces >= n_verts)
    if bad.any():
        t = int(np.flatnonzero(bad.any(axis=1))[0])
        index = int(faces[t][bad[t]][0]) + 1
        at = "" if byte_of is None else f" (byte {byte_of(t)})"
        raise FileFormatError(
            path,
            f"triangle {t} references vertex {index} outside 1..{n_verts}{at}",
            line=None if line_of is None else line_of(t),
        )


def _read_ascii(path: Path, text: str) -> tuple[NDArray, NDArray, NDArray | None, NDArray | None]:
    rows = data_rows(text)
    head_line, head = rows[0]
    tokens = head.split()
    if len(tokens) not in (2, 3):
        raise FileFormatError(
            path,
            f"the header must be 'nVerts nTris [nScalars]', got {head.strip()!r}",
            line=head_line,
        )
    counts = parse_rows(
        path, rows[:1], len(tokens), what="header", columns="nVerts nTris", dtype=np.int64
    )
    n_verts, n_tris, n_scalars = _header_counts(path, counts[0].tolist(), {"line": head_line})
    body = rows[1:]
    vert_rows, rest = body[:n_verts], body[n_verts:]
    if len(vert_rows) < n_verts:
        raise FileFormatError(
            path,
            f"the file ends after {len(vert_rows)} of {n_verts} vertices",
            line=_last_line(rows),
        )
    points = parse_rows(path, vert_rows, 3, what="vertex", columns="x y z")
    tri_rows, rest = rest[:n_tris], rest[n_tris:]
    if len(tri_rows) < n_tris:
        raise FileFormatError(
            path,
            f"the file ends after {len(tri_rows)} of {n_tris} triangles",
            line=_last_line(rows),
        )
    faces = (
        parse_rows(
            path,
            tri_rows,
            3,
            what="triangle",
            columns="three vertex indices; .tri faces must be triangles",
            dtype=np.int64,
        )
        - 1
    )
    _check_indices(path, faces, n_verts, line_of=lambda t: tri_rows[t][0])
    comps = None
    if rest:
        comp_rows, rest = rest[:n_tris], rest[n_tris:]
        if len(comp_rows) < n_tris:
            raise FileFormatError(
                path,
                f"the file ends after {len(comp_rows)} of {n_tris} component ids",
                line=_last_line(rows),
            )
        comps = parse_rows(
            path,
            comp_rows,
            1,
            what="component id of triangle",
            columns="one integer",
            dtype=np.int64,
        ).ravel()
    elif n_scalars:
        raise FileFormatError(
            path,
            f"the header declares {n_scalars} scalars per vertex but the file ends after the "
            "triangles",
            line=_last_line(rows),
        )
    scalars = None
    if n_scalars:
        sc_rows, rest = rest[:n_verts], rest[n_verts:]
        if len(sc_rows) < n_verts:
            raise FileFormatError(
                path,
                f"the file ends after {len(sc_rows)} of {n_verts} rows of scalars",
                line=_last_line(rows),
            )
        scalars = parse_rows(
            path, sc_rows, n_scalars, what="scalars of vertex", columns=f"{n_scalars} scalars"
        )
    if rest:
        raise FileFormatError(
            path,
            f"unexpected data after the last section ({len(rest)} extra lines); "
            "the counts in the header do not match the file",
            line=rest[0][0],
        )
    return points, faces, comps, scalars


def _last_line(rows: Rows) -> int:
    return rows[-1][0]


def _read_records(path: Path, data: bytes, endian: str) -> list[tuple[int, bytes]]:
    """Split a Fortran unformatted sequential file into ``(byte offset, payload)`` records."""
    records = []
    pos = 0
    while pos < len(data):
        k = len(records)
        if pos + 4 > len(data):
            raise FileFormatError(path, f"truncated record marker of record {k} at byte {pos}")
        n = int.from_bytes(data[pos : pos + 4], endian, signed=True)  # type: ignore[arg-type]
        end = pos + 4 + n
        if n < 0 or end + 4 > len(data):
            raise FileFormatError(
                path,
                f"record {k} at byte {pos} declares {n} bytes but the file has "
                f"{max(len(data) - pos - 8, 0)} left (truncated file?)",
            )
        tail = int.from_bytes(data[end : end + 4], endian, signed=True)  # type: ignore[arg-type]
        if tail != n:
            raise FileFormatError(
                path,
                f"record {k} at byte {pos}: trailing marker {tail} does not match the leading "
                f"marker {n}",
            )
        records.append((pos, data[pos + 4 : end]))
        pos = end + 4
    return records


def _read_binary(
    path: Path, data: bytes, endian: str
) -> tuple[NDArray, NDArray, NDArray | None, NDArray | None, str]:
    e = "<" if endian == "little" else ">"
    records = _read_records(path, data, endian)
    _, head = records[0]
    counts = np.frombuffer(head, dtype=f"{e}i4").astype(np.int64).tolist()
    n_verts, n_tris, n_scalars = _header_counts(path, counts, {})
    names = ["vertices", "triangles"]
    if len(records) < 3:
        raise FileFormatError(
            path,
            f"the file ends after the {', '.join(['header', *names][: len(records)])} "
            "record(s); expected header, vertices and triangles",
        )
    v_pos, v_rec = records[1]
    if len(v_rec) == 12 * n_verts:
        precision, fdt = "single", f"{e}f4"
    elif len(v_rec) == 24 * n_verts:
        precision, fdt = "double", f"{e}f8"
    else:
        raise FileFormatError(
            path,
            f"the vertex record at byte {v_pos} has {len(v_rec)} bytes; {n_verts} vertices need "
            f"{12 * n_verts} (single) or {24 * n_verts} (double precision)",
        )
    points = np.frombuffer(v_rec, dtype=fdt).astype(np.float64).reshape(n_verts, 3)
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise FileFormatError(
            path,
            f"vertex {i} has a non-finite coordinate {points[i].tolist()} "
            f"(byte {v_pos + 4 + i * points.itemsize * 3})",
        )
    t_pos, t_rec = records[2]
    if len(t_rec) != 12 * n_tris:
        raise FileFormatError(
            path,
            f"the triangle record at byte {t_pos} has {len(t_rec)} bytes; {n_tris} triangles "
            f"need {12 * n_tris} (three int32 each)",
        )
    faces = np.frombuffer(t_rec, dtype=f"{e}i4").astype(np.int64).reshape(n_tris, 3) - 1
    _check_indices(path, faces, n_verts, byte_of=lambda t: t_pos + 4 + 12 * t)
    comps = None
    if len(records) > 3:
        c_pos, c_rec = records[3]
        if len(c_rec) != 4 * n_tris:
            raise FileFormatError(
                path,
                f"the component record at byte {c_pos} has {len(c_rec)} bytes; {n_tris} "
                f"triangles need {4 * n_tris} (one int32 each)",
            )
        comps = np.frombuffer(c_rec, dtype=f"{e}i4").astype(np.int64)
    elif n_scalars:
        raise FileFormatError(
            path,
            f"the header declares {n_scalars} scalars per vertex but the file ends after "
            "the triangles",
        )
    scalars = None
    if n_scalars:
        if len(records) < 5:
            raise FileFormatError(
                path,
                f"the header declares {n_scalars} scalars per vertex but the file has no "
                "scalar record",
            )
        s_pos, s_rec = records[4]
        width = 4 if precision == "single" else 8
        if len(s_rec) != width * n_verts * n_scalars:
            raise FileFormatError(
                path,
                f"the scalar record at byte {s_pos} has {len(s_rec)} bytes; expected "
                f"{width * n_verts * n_scalars}",
            )
        scalars = np.frombuffer(s_rec, dtype=fdt).astype(np.float64).reshape(n_verts, n_scalars)
    expected = 3 + (comps is not None) + (scalars is not None)
    if len(records) > expected:
        raise FileFormatError(
            path,
            f"unexpected record {expected} at byte {records[expected][0]} after the last section",
        )
    return points, faces, comps, scalars, precision


# ---------------------------------------------------------------------------------------- writing
def write_tri(
    path: PathLike,
    geometry: Geometry,
    *,
    binary: bool | None = None,
    precision: Literal["single", "double"] | None = None,
    endian: Literal["little", "big"] | None = None,
    scalars: ArrayLike | None = None,
    overwrite: bool = True,
) -> Path:
    """Write a Cart3D ``.tri`` file, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination.
    geometry : Geometry
        A 3D triangulation; its ``components`` (per-face ids) are written when present.
    binary : bool, optional
        Fortran unformatted records instead of ASCII.  ``None`` keeps the variant recorded in
        ``geometry.metadata`` by :func:`read_tri`, else ASCII.
    precision : {"single", "double"}, optional
        Coordinate precision of a binary file (ASCII files are always written repr-exact, i.e.
        they read back bit-identical).  ``None``: as read, else ``"double"``.
    endian : {"little", "big"}, optional
        Byte order of a binary file.  ``None``: as read, else ``"little"``.
    scalars : (n, k) array_like, optional
        Per-vertex scalars (the ``.triq`` section); written after the component ids, which are
        then required (zeros are written when the geometry has none).
    overwrite : bool
        Whether an existing file may be replaced.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    InputError
        Not a 3D triangulation, an unknown option, scalars of the wrong shape, counts beyond the
        int32 range or coordinates beyond single precision.
    """
    meta = geometry.metadata if geometry.metadata.get("format") == "cart3d" else {}
    if binary is None:
        binary = meta.get("encoding") == "binary"
    precision = precision or meta.get("precision", "double")  # type: ignore[assignment]
    endian = endian or meta.get("endian", "little")  # type: ignore[assignment]
    if precision not in ("single", "double"):
        raise InputError(f"`precision` must be 'single' or 'double', got {precision!r}")
    if endian not in ("little", "big"):
        raise InputError(f"`endian` must be 'little' or 'big', got {endian!r}")
    points, faces, comps, sc = _checked_arrays(geometry, scalars)
    p = Path(path)
    if binary:
        payload = _binary_payload(points, faces, comps, sc, precision, endian)
        with atomic_write(p, mode="wb", overwrite=overwrite) as fh:
            fh.write(payload)
    else:
        with atomic_write(p, mode="w", overwrite=overwrite) as fh:
            _write_ascii(fh, points, faces, comps, sc)
    return p


def _checked_arrays(
    geometry: Geometry, scalars: ArrayLike | None
) -> tuple[NDArray, NDArray, NDArray | None, NDArray | None]:
    if geometry.dim != 3 or geometry.faces is None:
        raise InputError(
            f"`geometry` {geometry.name!r} must be a 3D triangulation (points (n, 3) and faces) "
            "to be written as .tri"
        )
    points, faces = geometry.points, geometry.faces
    if len(points) > _INT32_MAX or len(faces) > _INT32_MAX // 3:
        raise InputError(f"`geometry` {geometry.name!r} is too large for the int32 .tri format")
    comps = geometry.components
    if comps is not None and (np.abs(comps) > _INT32_MAX).any():
        raise InputError("`geometry.components` has ids beyond the int32 range of .tri files")
    sc = None
    if scalars is not None:
        sc = np.asarray(scalars, dtype=np.float64)
        if sc.ndim == 1:
            sc = sc[:, None]
        if sc.ndim != 2 or sc.shape[0] != len(points) or sc.shape[1] == 0:
            raise InputError(
                f"`scalars` must be an (n, k) array with n = {len(points)}, got shape {sc.shape}"
            )
        if not np.isfinite(sc).all():
            raise InputError("`scalars` has a non-finite value")
        if comps is None:
            comps = np.zeros(len(faces), dtype=np.int64)
    return points, faces, comps, sc


def _write_ascii(fh, points: NDArray, faces: NDArray, comps, scalars) -> None:
    head = f"{len(points)} {len(faces)}"
    fh.write(head + (f" {scalars.shape[1]}\n" if scalars is not None else "\n"))
    fh.writelines(fmt_row(row) + "\n" for row in points)
    fh.writelines(f"{a} {b} {c}\n" for a, b, c in (faces + 1).tolist())
    if comps is not None:
        fh.writelines(f"{c}\n" for c in comps.tolist())
    if scalars is not None:
        fh.writelines(fmt_row(row) + "\n" for row in scalars)


def _record(array: NDArray, endian: str) -> bytes:
    body = array.tobytes()
    if len(body) > _INT32_MAX:
        raise InputError(
            f"a .tri record of {len(body)} bytes exceeds the 4-byte record markers (2 GiB)"
        )
    marker = len(body).to_bytes(4, endian, signed=True)  # type: ignore[arg-type]
    return marker + body + marker


def _binary_payload(points, faces, comps, scalars, precision: str, endian: str) -> bytes:
    e = "<" if endian == "little" else ">"
    fdt = np.dtype(f"{e}f4" if precision == "single" else f"{e}f8")
    idt = np.dtype(f"{e}i4")
    header = [len(points), len(faces)] + ([scalars.shape[1]] if scalars is not None else [])
    if fdt.itemsize == 4 and (np.abs(points) > np.finfo(np.float32).max).any():
        raise InputError("a coordinate overflows single precision; write with precision='double'")
    coords = points.astype(fdt)
    parts = [
        _record(np.asarray(header, dtype=idt), endian),
        _record(coords, endian),
        _record((faces + 1).astype(idt), endian),
    ]
    if comps is not None:
        parts.append(_record(comps.astype(idt), endian))
    if scalars is not None:
        if fdt.itemsize == 4 and (np.abs(scalars) > np.finfo(np.float32).max).any():
            raise InputError("a scalar overflows single precision; write with precision='double'")
        parts.append(_record(scalars.astype(fdt), endian))
    return b"".join(parts)

"""OpenFOAM ``polyMesh`` meshes: read the whole mesh, write moved points and copy the rest.

A ``polyMesh`` directory holds ``points`` (vectorField), ``faces`` (faceList, or
faceCompactList in binary), ``owner``/``neighbour`` (labelList) and ``boundary``
(polyBoundaryMesh), each possibly gzipped (``points.gz``), each in ``ascii`` or ``binary``
format as its ``FoamFile`` header says.  Cells are polyhedra given by their faces: face ``f``
belongs to cell ``owner[f]`` and, if it is internal (``f < nInternalFaces``), to
``neighbour[f]``; its normal points from owner to neighbour (out of the domain on a patch).

:func:`write_polymesh` writes a mesh whose points moved: ``points`` in the format and
compression of its source, with the source's header and trailing bytes, and every other file of
the source ``polyMesh`` copied byte for byte.  The directory appears whole or not at all.
:func:`write_polymesh_topology` writes a mesh from scratch (used to build small test meshes).
"""

from __future__ import annotations

import contextlib
import gzip
import itertools
import os
import re
import secrets
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FileFormatError, InputError
from .volume_mesh import VolumeMesh

__all__ = [
    "PolyTopology",
    "find_polymesh",
    "read_foam_file",
    "read_polymesh",
    "write_point_field_points",
    "write_polymesh",
    "write_polymesh_topology",
]

PathLike = str | os.PathLike[str]
_FILES = ("points", "faces", "owner", "neighbour", "boundary")


# ---------------------------------------------------------------------------------------- topology
@dataclass(frozen=True, eq=False)
class PolyTopology:
    """Face-based polyhedral topology of an OpenFOAM mesh.

    Attributes
    ----------
    face_offsets : (n_faces + 1,) int64 ndarray
        Face ``f`` has points ``face_points[face_offsets[f]:face_offsets[f + 1]]``.
    face_points : (sum of face sizes,) int64 ndarray
    owner : (n_faces,) int64 ndarray
    neighbour : (n_internal_faces,) int64 ndarray
    patches : dict of str to dict
        Per patch, in file order: ``{"type", "startFace", "nFaces"}`` (and other entries).
    """

    face_offsets: NDArray
    face_points: NDArray
    owner: NDArray
    neighbour: NDArray
    patches: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    @property
    def n_faces(self) -> int:
        """Number of faces."""
        return int(self.owner.shape[0])

    @property
    def n_internal_faces(self) -> int:
        """Number of internal faces (those with a neighbour)."""
        return int(self.neighbour.shape[0])

    @property
    def n_cells(self) -> int:
        """Number of cells."""
        n = int(self.owner.max(initial=-1)) + 1
        if self.neighbour.size:
            n = max(n, int(self.neighbour.max()) + 1)
        return n

    def face_sizes(self) -> NDArray:
        """Points per face ``(n_faces,)``."""
        return np.diff(self.face_offsets)

    def patch_faces(self, name: str) -> NDArray:
        """Face indices ``(k,)`` of a patch."""
        if name not in self.patches:
            raise InputError(f"no patch {name!r}; patches: {', '.join(self.patches)}")
        p = self.patches[name]
        start, n = int(p["startFace"]), int(p["nFaces"])
        return np.arange(start, start + n, dtype=np.int64)

    def patch_points(self, name: str) -> NDArray:
        """Sorted point indices ``(k,)`` of a patch."""
        faces = self.patch_faces(name)
        if faces.size == 0:
            return np.zeros(0, dtype=np.int64)
        lo, hi = self.face_offsets[faces[0]], self.face_offsets[faces[-1] + 1]
        return np.unique(self.face_points[lo:hi])


# ---------------------------------------------------------------------------------------- parsing
_HEADER = re.compile(rb"FoamFile\s*\{(.*?)\}", re.DOTALL)
_ENTRY = re.compile(rb"(\w+)\s+([^;]*);")


def _uncomment(b: bytes) -> bytes:
    b = re.sub(rb"/\*.*?\*/", b"", b, flags=re.DOTALL)
    return re.sub(rb"//[^\n]*", b"", b)


def _open_bytes(path: Path) -> bytes:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise FileFormatError(path, f"cannot read: {exc.strerror or exc}") from exc
    if path.suffix == ".gz":
        try:
            return gzip.decompress(raw)
        except (OSError, EOFError) as exc:
            raise FileFormatError(path, f"corrupt gzip data: {exc}") from None
    return raw


def _header(path: Path, data: bytes) -> tuple[dict[str, str], int]:
    """The FoamFile header entries and the byte offset just after the header."""
    m = _HEADER.search(data[:4096])
    if m is None:
        raise FileFormatError(path, "no FoamFile header (not an OpenFOAM file)")
    entries = {
        k.decode(): v.strip().strip(b'"').decode(errors="replace")
        for k, v in _ENTRY.findall(m.group(1))
    }
    return entries, m.end()


def _list_start(path: Path, data: bytes, pos: int, what: str) -> tuple[int, int, int]:
    """Find ``N (`` after ``pos``: returns (N, offset of the count, offset after the paren)."""
    # skip comments and whitespace between the header and the count
    i = pos
    n_data = len(data)
    while i < n_data:
        if data[i : i + 2] == b"//":
            j = data.find(b"\n", i)
            i = n_data if j < 0 else j + 1
        elif data[i : i + 2] == b"/*":
            j = data.find(b"*/", i)
            if j < 0:
                raise FileFormatError(path, f"{what}: unterminated comment")
            i = j + 2
        elif data[i : i + 1].isspace():
            i += 1
        else:
            break
    m = re.compile(rb"(\d+)\s*\(").match(data, i)
    if m is None:
        snippet = data[i : i + 30].decode(errors="replace")
        raise FileFormatError(
            path,
            f"{what}: expected 'count (' after the header, found "
            f"{snippet!r} (uniform or unsupported list form)",
        )
    return int(m.group(1)), i, m.end()


def _ascii_body(path: Path, data: bytes, start: int, what: str) -> tuple[bytes, int]:
    """The text of an ASCII list body from ``start`` to its closing paren (returns end)."""
    # the body ends at the last ')' of the file (only comments may follow it)
    body_end = data.rfind(b")")
    if body_end < start:
        raise FileFormatError(path, f"{what}: the list is not closed (truncated file)")
    return data[start:body_end], body_end + 1


def _labels_ascii(path: Path, body: bytes, n: int, what: str) -> NDArray:
    try:
        arr = np.array(_uncomment(body).split(), dtype=np.int64)
    except ValueError:
        raise FileFormatError(path, f"{what}: labels must be integers") from None
    if arr.shape[0] != n:
        raise FileFormatError(
            path,
            f"{what}: the header count says {n} entries, found "
            f"{arr.shape[0]} (inconsistent count or truncated file)",
        )
    return arr


def _binary_block(path: Path, data: bytes, start: int, nbytes: int, what: str) -> tuple[bytes, int]:
    end = start + nbytes
    if end >= len(data) + 1 or data[end : end + 1] != b")":
        raise FileFormatError(
            path,
            f"{what}: binary list of {nbytes} bytes is truncated or its "
            "count does not match the data",
        )
    return data[start:end], end + 1


def _sizes(header: Mapping[str, str], path: Path) -> tuple[str, str]:
    arch = header.get("arch", "LSB;label=32;scalar=64")
    label = "<i4" if "label=32" in arch or "label" not in arch else "<i8"
    scalar = "<f8" if "scalar=64" in arch or "scalar" not in arch else "<f4"
    if "MSB" in arch:
        label, scalar = label.replace("<", ">"), scalar.replace("<", ">")
    return label, scalar


def read_foam_file(path: PathLike) -> tuple[dict[str, str], Any]:
    """Read one polyMesh file (``points``, ``faces``, ``owner``, ``neighbour``, ``boundary``).

    Parameters
    ----------
    path : str or os.PathLike
        The file (``.gz`` decompressed on the fly).

    Returns
    -------
    header : dict
        The FoamFile header entries.
    value
        ``(n, 3)`` float array for a vectorField, ``(n,)`` int array for a labelList,
        ``(offsets, points)`` for a face list, a dict of patches for a polyBoundaryMesh.

    Raises
    ------
    FileFormatError
        No header, unsupported class, truncated or inconsistent list (the message names it).
    """
    p = Path(path)
    data = _open_bytes(p)
    header, pos = _header(p, data)
    cls = header.get("class", "")
    fmt = header.get("format", "ascii")
    what = header.get("object", p.name)
    if fmt not in ("ascii", "binary"):
        raise FileFormatError(p, f"unknown format {fmt!r} in the FoamFile header")
    label, scalar = _sizes(header, p)
    if cls == "polyBoundaryMesh":
        return header, _boundary(p, data[pos:])
    n, _, start = _list_start(p, data, pos, what)
    if cls == "vectorField":
        if fmt == "ascii":
            body, _ = _ascii_body(p, data, start, what)
            text = _uncomment(body).replace(b"(", b" ").replace(b")", b" ")
            try:
                arr = np.array(text.split(), dtype=np.float64)
            except ValueError:
                raise FileFormatError(p, f"{what}: coordinates must be numbers") from None
            if arr.shape[0] != 3 * n:
                raise FileFormatError(
                    p,
                    f"{what}: the header count says {n} points, found "
                    f"{arr.shape[0] / 3:g} (inconsistent count or truncated)",
                )
            return header, arr.reshape(n, 3)
        size = np.dtype(scalar).itemsize
        block, _ = _binary_block(p, data, start, 3 * n * size, what)
        return header, np.frombuffer(block, dtype=scalar).astype(np.float64).reshape(n, 3)
    if cls == "labelList":
        if fmt == "ascii":
            body, _ = _ascii_body(p, data, start, what)
            return header, _labels_ascii(p, body, n, what)
        size = np.dtype(label).itemsize
        block, _ = _binary_block(p, data, start, n * size, what)
        return header, np.frombuffer(block, dtype=label).astype(np.int64)
    if cls == "faceList" and fmt == "ascii":
        body, _ = _ascii_body(p, data, start, what)
        return header, _faces_ascii(p, body, n)
    if cls == "faceCompactList":
        if fmt == "ascii":
            body, _ = _ascii_body(p, data, start, what)
            inner = body.split(b")", 1)
            offsets = _labels_ascii(p, inner[0], n, "faces (offsets)")
            n2, _, s2 = _list_start(p, inner[1] + b")", 0, "faces (points)")
            pts = _labels_ascii(p, (inner[1] + b")")[s2:].rsplit(b")", 1)[0], n2, "faces")
            return header, (offsets, pts)
        size = np.dtype(label).itemsize
        block, end = _binary_block(p, data, start, n * size, what)
        offsets = np.frombuffer(block, dtype=label).astype(np.int64)
        n2, _, s2 = _list_start(p, data, end, what)
        block2, _ = _binary_block(p, data, s2, n2 * size, what)
        pts = np.frombuffer(block2, dtype=label).astype(np.int64)
        if offsets.size == 0 or offsets[-1] != pts.size:
            raise FileFormatError(p, f"{what}: face offsets do not match the point list")
        return header, (offsets, pts)
    raise FileFormatError(p, f"unsupported class {cls!r} with format {fmt!r}")


def _faces_ascii(p: Path, body: bytes, n: int) -> tuple[NDArray, NDArray]:
    text = _uncomment(body).replace(b"(", b" ").replace(b")", b" ")
    try:
        flat = np.array(text.split(), dtype=np.int64)
    except ValueError:
        raise FileFormatError(p, "faces: labels must be integers") from None
    # flat = [k0, a, b, ..., k1, ...]: walk the sizes (vectorized when all faces have one size)
    if flat.size and flat.size == n * (flat[0] + 1) and (flat[:: flat[0] + 1] == flat[0]).all():
        k = int(flat[0])
        pts = flat.reshape(n, k + 1)[:, 1:].ravel()
        return np.arange(0, n * k + 1, k, dtype=np.int64), pts
    offsets = np.zeros(n + 1, dtype=np.int64)
    keep = np.ones(flat.size, dtype=bool)
    i = 0
    for f in range(n):
        if i >= flat.size:
            raise FileFormatError(
                p,
                f"faces: the header count says {n} faces, found {f} "
                "(inconsistent count or truncated file)",
            )
        k = int(flat[i])
        keep[i] = False
        offsets[f + 1] = offsets[f] + k
        i += k + 1
    if i != flat.size:
        raise FileFormatError(p, f"faces: data left after {n} faces (inconsistent count)")
    return offsets, flat[keep]


def _boundary(p: Path, text: bytes) -> dict[str, dict[str, Any]]:
    body = _uncomment(text)
    m = re.search(rb"(\d+)\s*\((.*)\)", body, re.DOTALL)
    if m is None:
        raise FileFormatError(p, "boundary: no patch list")
    n = int(m.group(1))
    patches: dict[str, dict[str, Any]] = {}
    for name, content in re.findall(rb"([^\s{}()]+)\s*\{([^{}]*)\}", m.group(2)):
        entry: dict[str, Any] = {}
        for k, v in _ENTRY.findall(content):
            entry[k.decode()] = v.strip().decode(errors="replace")
        for key in ("nFaces", "startFace"):
            if key not in entry:
                raise FileFormatError(p, f"boundary: patch {name.decode()!r} has no {key}")
            try:
                entry[key] = int(entry[key])
            except ValueError:
                raise FileFormatError(
                    p, f"boundary: patch {name.decode()!r}: {key} must be an integer"
                ) from None
        patches[name.decode()] = entry
    if len(patches) != n:
        raise FileFormatError(p, f"boundary: the count says {n} patches, found {len(patches)}")
    return patches


# ---------------------------------------------------------------------------------------- reading
def find_polymesh(path: PathLike) -> Path:
    """The ``polyMesh`` directory of a case directory (``constant/polyMesh``) or itself.

    Raises
    ------
    FileFormatError
        Neither the directory nor ``constant/polyMesh`` holds a ``points`` file.
    """
    p = Path(path)
    for cand in (p, p / "constant" / "polyMesh", p / "polyMesh"):
        if (cand / "points").is_file() or (cand / "points.gz").is_file():
            return cand
    raise FileFormatError(
        p, "not an OpenFOAM case or polyMesh directory (no constant/polyMesh/points[.gz])"
    )


def _mesh_file(d: Path, name: str) -> Path:
    for cand in (d / name, d / f"{name}.gz"):
        if cand.is_file():
            return cand
    raise FileFormatError(d / name, f"missing polyMesh file {name!r} (or {name}.gz)")


def read_polymesh(path: PathLike) -> VolumeMesh:
    """Read an OpenFOAM mesh from a case directory or its ``polyMesh`` directory.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    VolumeMesh
        ``format="openfoam"``, ``topology`` a :class:`PolyTopology`, ``source`` the polyMesh
        directory.

    Raises
    ------
    FileFormatError
        A missing or malformed file, counts that disagree between files (named).
    """
    d = find_polymesh(path)
    files = {name: _mesh_file(d, name) for name in _FILES}
    ph, points = read_foam_file(files["points"])
    _, faces = read_foam_file(files["faces"])
    _, owner = read_foam_file(files["owner"])
    _, neighbour = read_foam_file(files["neighbour"])
    _, patches = read_foam_file(files["boundary"])
    offsets, fpoints = faces
    n_faces = offsets.shape[0] - 1
    if owner.shape[0] != n_faces:
        raise FileFormatError(files["owner"], f"{owner.shape[0]} owners for {n_faces} faces")
    if neighbour.shape[0] > n_faces:
        raise FileFormatError(
            files["neighbour"], f"{neighbour.shape[0]} neighbours for {n_faces} faces"
        )
    if fpoints.size and (fpoints.min() < 0 or fpoints.max() >= points.shape[0]):
        raise FileFormatError(
            files["faces"],
            f"a face refers to point {int(fpoints.max())}, but there are {points.shape[0]} points",
        )
    for name, e in patches.items():
        if e["startFace"] < 0 or e["startFace"] + e["nFaces"] > n_faces:
            raise FileFormatError(
                files["boundary"],
                f"patch {name!r} faces {e['startFace']}.."
                f"{e['startFace'] + e['nFaces'] - 1} exceed the {n_faces} faces",
            )
    topo = PolyTopology(offsets, fpoints, owner, neighbour, patches)
    extra = {
        "points_file": files["points"].name,
        "points_format": ph.get("format", "ascii"),
        "points_header": ph,
    }
    return VolumeMesh(points, (), {}, topo, d, "openfoam", extra)


# ---------------------------------------------------------------------------------------- writing
def _points_bytes(src: Path, points: NDArray) -> bytes:
    """The source points file with its coordinates replaced (same header, format, trailer)."""
    data = _open_bytes(src)
    header, pos = _header(src, data)
    n, _, start = _list_start(src, data, pos, "points")
    if n != points.shape[0]:
        raise FileFormatError(src, f"the source has {n} points, the mesh {points.shape[0]}")
    if header.get("format", "ascii") == "binary":
        _, scalar = _sizes(header, src)
        size = np.dtype(scalar).itemsize
        _, end = _binary_block(src, data, start, 3 * n * size, "points")
        body = np.ascontiguousarray(points, dtype=scalar).tobytes()
        return data[:start] + body + data[end - 1 :]
    _, end = _ascii_body(src, data, start, "points")
    rows = "\n".join(f"({x!r} {y!r} {z!r})" for x, y, z in points.tolist())
    return data[:start] + b"\n" + rows.encode() + b"\n" + data[end - 1 :]


def _encode(name: str, payload: bytes) -> bytes:
    if name.endswith(".gz"):
        return gzip.compress(payload, compresslevel=6, mtime=0)
    return payload


@contextlib.contextmanager
def _staged_directory(dest: Path, overwrite: bool):
    """Build a directory next to ``dest`` and move it into place only on success."""
    parent = dest.parent
    parent.mkdir(parents=True, exist_ok=True)
    if dest.exists() and not overwrite:
        raise InputError(f"`{dest}` exists and overwrite=False")
    tmp = parent / f".{dest.name}.{secrets.token_hex(6)}.tmp"
    tmp.mkdir()
    try:
        yield tmp
        if dest.exists():
            old = parent / f".{dest.name}.{secrets.token_hex(6)}.old"
            os.replace(dest, old)
            os.replace(tmp, dest)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _target(out: Path) -> Path:
    return out if out.name == "polyMesh" else out / "constant" / "polyMesh"


def write_polymesh(path: PathLike, mesh: VolumeMesh, *, overwrite: bool = False) -> Path:
    """Write an OpenFOAM mesh read by :func:`read_polymesh` with its (moved) points.

    Parameters
    ----------
    path : str or os.PathLike
        A case directory (the mesh goes to ``constant/polyMesh``) or a ``polyMesh`` directory.
    mesh : VolumeMesh
        With ``format="openfoam"`` and ``source`` its original polyMesh directory.
    overwrite : bool
        Whether an existing polyMesh at the destination may be replaced.

    Returns
    -------
    pathlib.Path
        The polyMesh directory written.

    Raises
    ------
    InputError
        The destination is the source, or exists and ``overwrite`` is false.
    FileFormatError
        The mesh did not come from a polyMesh, or its source changed.
    """
    if mesh.format != "openfoam" or mesh.source is None:
        raise FileFormatError(
            Path(path),
            "only a mesh read from an OpenFOAM polyMesh can be "
            "written as one (its topology files are copied from the source)",
        )
    src = Path(mesh.source)
    dest = _target(Path(path))
    if dest.exists() and dest.resolve() == src.resolve():
        raise InputError(f"refusing to overwrite the input mesh `{src}`")
    if mesh.dim != 3:
        raise InputError("OpenFOAM points are 3D")
    with _staged_directory(dest, overwrite) as tmp:
        for entry in sorted(src.iterdir()):
            if entry.is_file() and entry.name in ("points", "points.gz"):
                payload = _points_bytes(entry, np.asarray(mesh.points))
                (tmp / entry.name).write_bytes(_encode(entry.name, payload))
            elif entry.is_file():
                shutil.copyfile(entry, tmp / entry.name)
            elif entry.is_dir():
                shutil.copytree(entry, tmp / entry.name)
    return dest


def write_point_field_points(out_file: PathLike, src_file: PathLike, points: ArrayLike) -> None:
    """Write a copy of the points file ``src_file`` with new coordinates to ``out_file``."""
    src, out = Path(src_file), Path(out_file)
    out.write_bytes(_encode(out.name, _points_bytes(src, np.asarray(points, dtype=np.float64))))


_BANNER = (
    "/*--------------------------------*- C++ -*----------------------------------*\\\n"
    "  written by shapeparam\n"
    "\\*---------------------------------------------------------------------------*/\n"
)


def _foam_header(cls: str, obj: str, note: str = "") -> str:
    extra = f'    note        "{note}";\n' if note else ""
    return (
        f"{_BANNER}FoamFile\n{{\n    version     2.0;\n    format      ascii;\n"
        f'    class       {cls};\n{extra}    location    "constant/polyMesh";\n'
        f"    object      {obj};\n}}\n\n"
    )


def write_polymesh_topology(
    path: PathLike,
    points: ArrayLike,
    faces: list[ArrayLike] | tuple[NDArray, NDArray],
    owner: ArrayLike,
    neighbour: ArrayLike,
    patches: Mapping[str, Mapping[str, Any]],
    *,
    overwrite: bool = False,
) -> Path:
    """Write a complete ASCII polyMesh from arrays.

    Parameters
    ----------
    path : str or os.PathLike
        Case or polyMesh directory.
    points : (n, 3) array_like
    faces : list of (k,) int arrays, or (offsets, points)
        Internal faces first (upper-triangular order), then each patch's faces in turn.
    owner : (n_faces,) int array_like
    neighbour : (n_internal,) int array_like
    patches : dict of str to dict
        ``{"type": "wall", "nFaces": .., "startFace": .., ...}`` in order.

    Returns
    -------
    pathlib.Path
    """
    pts = np.asarray(points, dtype=np.float64)
    if isinstance(faces, tuple):
        offsets, fp = (np.asarray(a, dtype=np.int64) for a in faces)
        face_list = [fp[a:b] for a, b in itertools.pairwise(offsets)]
    else:
        face_list = [np.asarray(f, dtype=np.int64) for f in faces]
    own = np.asarray(owner, dtype=np.int64)
    nei = np.asarray(neighbour, dtype=np.int64)
    n_cells = int(max(own.max(initial=-1), nei.max(initial=-1))) + 1
    note = (
        f"nPoints:{pts.shape[0]}  nCells:{n_cells}  nFaces:{len(face_list)}  "
        f"nInternalFaces:{nei.shape[0]}"
    )
    dest = _target(Path(path))
    with _staged_directory(dest, overwrite) as tmp:
        rows = "\n".join(f"({x!r} {y!r} {z!r})" for x, y, z in pts.tolist())
        (tmp / "points").write_text(
            f"{_foam_header('vectorField', 'points')}{pts.shape[0]}\n(\n{rows}\n)\n"
        )
        body = "\n".join(f"{len(f)}(" + " ".join(map(str, f.tolist())) + ")" for f in face_list)
        (tmp / "faces").write_text(
            f"{_foam_header('faceList', 'faces')}{len(face_list)}\n(\n{body}\n)\n"
        )
        for name, arr in (("owner", own), ("neighbour", nei)):
            lines = "\n".join(map(str, arr.tolist()))
            (tmp / name).write_text(
                f"{_foam_header('labelList', name, note)}{arr.shape[0]}\n(\n{lines}\n)\n"
            )
        blocks = []
        for name, e in patches.items():
            entries = "".join(f"        {k:<15} {v};\n" for k, v in e.items())
            blocks.append(f"    {name}\n    {{\n{entries}    }}\n")
        (tmp / "boundary").write_text(
            f"{_foam_header('polyBoundaryMesh', 'boundary')}"
            f"{len(patches)}\n(\n" + "".join(blocks) + ")\n"
        )
    return dest

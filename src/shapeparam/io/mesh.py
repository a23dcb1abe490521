"""Read and write any supported geometry file, chosen by its suffix.

========  ======================  ==============  ==========  ========  =====================
suffix    format                  through         precision   comps.    sections
========  ======================  ==============  ==========  ========  =====================
``.tri``  Cart3D (ASCII, binary)  shapeparam      exact       yes       no
``.dat``  Selig / Lednicer        shapeparam      exact       n/a (2D)  n/a (one loop)
``.stl``  STL (binary, ASCII)     trimesh         float32 /   no        no
                                                  exact
``.obj``  Wavefront OBJ           trimesh         17 decimals no        no
``.off``  OFF                     trimesh         17 decimals no        no
``.ply``  PLY (binary, ASCII)     trimesh         float32     yes       no
``.glb``  binary glTF             trimesh         float32     yes       yes
``.vtu``  VTK XML                 meshio          exact       yes       no
``.vtk``  legacy VTK              meshio          exact       yes       no
========  ======================  ==============  ==========  ========  =====================

"comps." are the per-face component ids (a ``component`` face property in PLY, cell data in
VTK, JSON extras in glTF); glTF extras also carry the named sections.  trimesh formats are
loaded with ``process=False`` so that vertex order and count are kept; STL stores every
triangle's corners separately, so its exactly coincident corners are merged (in order of first
appearance) into shared vertices.  Polygons with more than three corners in OBJ, OFF and PLY
files are split into triangles by trimesh; ``.tri`` files must hold triangles.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import logging
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import FileFormatError, InputError
from ..geometry import Geometry
from ._text import read_bytes
from .airfoil_dat import read_airfoil, write_airfoil
from .atomic import atomic_write
from .cart3d import read_tri, write_tri
from .vtk import read_vtk, write_vtk

__all__ = ["SUFFIXES", "read_geometry", "read_trimesh", "write_geometry", "write_trimesh"]

PathLike = str | os.PathLike[str]
_TRIMESH = {".stl": "stl", ".obj": "obj", ".off": "off", ".ply": "ply", ".glb": "glb"}
_EXTRAS_KEY = "shapeparam"


# ---------------------------------------------------------------------------------------- trimesh
@contextlib.contextmanager
def _quiet() -> Any:
    """Keep trimesh from printing: its log records reach the user's handlers only (never the
    stderr fallback of an unconfigured logging), numpy warnings of its parsers are dropped (the
    result is validated here)."""
    logger = logging.getLogger("trimesh")
    if not any(isinstance(h, logging.NullHandler) for h in logger.handlers):
        logger.addHandler(logging.NullHandler())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def _merge_coincident(points: NDArray, faces: NDArray) -> tuple[NDArray, NDArray]:
    """Merge exactly equal vertices, numbering the merged ones in order of first appearance."""
    order = np.lexsort(points.T[::-1])  # stable: equal rows keep their original order
    ranked = points[order]
    starts = np.ones(len(ranked), dtype=bool)
    starts[1:] = (ranked[1:] != ranked[:-1]).any(axis=1)
    group = np.empty(len(points), dtype=np.int64)
    group[order] = np.cumsum(starts) - 1  # vertex -> group, groups sorted by coordinates
    first = order[starts]  # first appearance of each group
    renumber = np.empty(len(first), dtype=np.int64)
    renumber[np.argsort(first)] = np.arange(len(first))
    return points[np.sort(first)], renumber[group][faces]


def _ply_components(mesh: Any, n_faces: int) -> NDArray | None:
    try:
        data = mesh.metadata["_ply_raw"]["face"]["data"]
        comps = np.asarray(data["component"]).astype(np.int64).ravel()
    except (KeyError, ValueError, TypeError, IndexError):
        return None
    return comps if comps.shape == (n_faces,) else None


def _glb_extras(p: Path, mesh: Any, n_points: int) -> tuple[NDArray | None, dict[str, Any], str]:
    extras = mesh.metadata.get(_EXTRAS_KEY)
    if extras is None:
        return None, {}, p.stem
    if not isinstance(extras, dict):
        raise FileFormatError(p, f"glTF extras '{_EXTRAS_KEY}' must be an object")
    try:
        comps = extras.get("components")
        comps = None if comps is None else np.asarray(comps, dtype=np.int64)
        sections = {
            str(k): np.asarray(v, dtype=np.int64)
            for k, v in dict(extras.get("sections", {})).items()
        }
    except (TypeError, ValueError, OverflowError) as exc:
        raise FileFormatError(p, f"malformed glTF extras '{_EXTRAS_KEY}': {exc}") from None
    name = extras.get("name", p.stem)
    return comps, sections, str(name)


def _check_stl_size(p: Path, data: bytes) -> None:
    """A binary STL holds exactly ``84 + 50 n`` bytes for the ``n`` triangles its header declares;
    anything else that is not ASCII text is a truncated or damaged binary file."""
    if len(data) >= 84:
        n = int.from_bytes(data[80:84], "little")
        if len(data) == 84 + 50 * n:
            return
    else:
        n = None
    head = data[:1024].lstrip()
    ascii_like = head[:5].lower() == b"solid" and b"\x00" not in data[:4096]
    if ascii_like:
        return
    declared = (
        f"its header declares {n} triangles ({84 + 50 * n} bytes)"
        if n is not None
        else "shorter than the 84-byte header"
    )
    raise FileFormatError(p, f"truncated or damaged binary STL: {len(data)} bytes, {declared}")


def read_trimesh(path: PathLike) -> Geometry:
    """Read an STL, OBJ, OFF, PLY or GLB surface through trimesh.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its suffix names the format.

    Returns
    -------
    Geometry
        ``points`` (n, 3), ``faces`` (m, 3), ``components`` from a PLY ``component`` face
        property or glTF extras, sections from glTF extras.

    Raises
    ------
    FileFormatError
        The file cannot be parsed, has no triangles, has non-finite coordinates or indices out
        of range.
    """
    import trimesh

    p = Path(path)
    file_type = _TRIMESH.get(p.suffix.lower())
    if file_type is None:
        raise InputError(f"`path` {str(p)!r} is not one of {sorted(_TRIMESH)}")
    data = read_bytes(p)
    if file_type == "stl":
        _check_stl_size(p, data)
    try:
        with _quiet():
            mesh = trimesh.load(
                io.BytesIO(data),
                file_type=file_type,
                process=False,
                force="mesh",
                maintain_order=True,
                skip_materials=True,
            )
    except Exception as exc:  # trimesh's parsers raise anything (IndexError, struct.error, ...)
        detail = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc)
        raise FileFormatError(
            p, f"cannot read {file_type.upper()}: {detail or type(exc).__name__}"
        ) from exc
    if not isinstance(mesh, trimesh.Trimesh):
        raise FileFormatError(p, f"no triangle surface found (got a {type(mesh).__name__})")
    points = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise FileFormatError(p, f"no vertices (array of shape {points.shape})")
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise FileFormatError(p, f"no triangles (face array of shape {faces.shape})")
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise FileFormatError(p, f"vertex {i} has a non-finite coordinate {points[i].tolist()}")
    out_of_range = (faces < 0) | (faces >= len(points))
    if out_of_range.any():
        t = int(np.flatnonzero(out_of_range.any(axis=1))[0])
        raise FileFormatError(
            p, f"face {t} references vertex {faces[t].tolist()} outside 0..{len(points) - 1}"
        )
    comps, sections, name = None, {}, p.stem
    if file_type == "stl":
        points, faces = _merge_coincident(points, faces)
    elif file_type == "ply":
        comps = _ply_components(mesh, len(faces))
    elif file_type == "glb":
        comps, sections, name = _glb_extras(p, mesh, len(points))
    try:
        return Geometry(
            points,
            faces=faces,
            components=comps,
            sections=sections,
            name=name,
            metadata={"format": file_type},
        )
    except InputError as exc:
        raise FileFormatError(p, str(exc)) from exc


def _export(mesh: Any, file_type: str, geometry: Geometry, ascii: bool) -> bytes | str:
    """Encode ``mesh`` in ``file_type`` with trimesh's exporters (max precision they allow)."""
    import trimesh

    exporter = trimesh.exchange
    if file_type == "stl":
        return exporter.stl.export_stl_ascii(mesh) if ascii else exporter.stl.export_stl(mesh)
    if file_type == "obj":
        return exporter.obj.export_obj(
            mesh,
            include_normals=False,
            include_color=False,
            include_texture=False,
            write_texture=False,
            digits=17,
            header="written by shapeparam",
        )
    if file_type == "off":
        return exporter.off.export_off(mesh, digits=17)
    if file_type == "ply":
        if geometry.components is not None:
            mesh.face_attributes["component"] = np.asarray(geometry.components, dtype=np.int64)
        return exporter.ply.export_ply(mesh, encoding="ascii" if ascii else "binary")
    extras: dict[str, Any] = {"name": geometry.name}
    if geometry.components is not None:
        extras["components"] = geometry.components.tolist()
    if geometry.sections:
        extras["sections"] = {k: v.tolist() for k, v in geometry.sections.items()}
    mesh.metadata[_EXTRAS_KEY] = extras
    return exporter.gltf.export_glb(trimesh.Scene(mesh))


def write_trimesh(
    path: PathLike, geometry: Geometry, *, ascii: bool = False, overwrite: bool = True
) -> Path:
    """Write a 3D triangulation as STL, OBJ, OFF, PLY or GLB through trimesh, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; its suffix names the format.
    geometry : Geometry
        A 3D triangulation.
    ascii : bool
        ASCII instead of binary encoding, for STL (then exact) and PLY.
    overwrite : bool
        Whether an existing file may be replaced.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    import trimesh

    p = Path(path)
    file_type = _TRIMESH.get(p.suffix.lower())
    if file_type is None:
        raise InputError(f"`path` {str(p)!r} is not one of {sorted(_TRIMESH)}")
    if geometry.dim != 3 or geometry.faces is None:
        raise InputError(
            f"`geometry` {geometry.name!r} must be a 3D triangulation to be written as "
            f"{file_type.upper()}"
        )
    mesh = trimesh.Trimesh(
        np.array(geometry.points), np.array(geometry.faces), process=False, validate=False
    )
    with _quiet():
        payload = _export(mesh, file_type, geometry, ascii)
    data = payload.encode("utf-8") if isinstance(payload, str) else payload
    with atomic_write(p, mode="wb", overwrite=overwrite) as fh:
        fh.write(data)
    return p


def read_cad_surface(path: PathLike, tolerance: float | None = None) -> Geometry:
    """A STEP/IGES model as its tessellation (needs the ``cad`` extra).

    The triangulation's linear deflection defaults to ``1e-3`` of the model's largest extent;
    each vertex knows its CAD face and ``(u, v)`` (see :func:`shapeparam.cad.tessellate.tessellate`).
    """
    from ..cad.model import read_cad
    from ..cad.tessellate import tessellate

    model = read_cad(path)
    if tolerance is None:
        lo, hi = model.bounding_box()
        tolerance = 1e-3 * float(max(hi - lo)) or 1e-3
    geo = tessellate(model, tolerance)
    return Geometry(geo.points, geo.faces, name=Path(path).stem, metadata=dict(geo.metadata))


# ---------------------------------------------------------------------------------------- dispatch
_READERS: dict[str, Callable[..., Geometry]] = {
    **{s: read_cad_surface for s in (".step", ".stp", ".iges", ".igs")},
    ".tri": read_tri,
    ".dat": read_airfoil,
    **{s: read_trimesh for s in _TRIMESH},
    ".vtu": read_vtk,
    ".vtk": read_vtk,
}
_WRITERS: dict[str, Callable[..., Path]] = {
    ".tri": write_tri,
    ".dat": write_airfoil,
    **{s: write_trimesh for s in _TRIMESH},
    ".vtu": write_vtk,
    ".vtk": write_vtk,
}
#: suffixes :func:`read_geometry` and :func:`write_geometry` understand
SUFFIXES: tuple[str, ...] = tuple(_READERS)


def _lookup(table: dict[str, Callable[..., Any]], path: Path, verb: str) -> Callable[..., Any]:
    fn = table.get(path.suffix.lower())
    if fn is None:
        raise InputError(
            f"cannot {verb} {str(path)!r}: unknown suffix {path.suffix or '(none)'!r}; "
            f"supported: {', '.join(sorted(table))}"
        )
    return fn


def read_geometry(path: PathLike) -> Geometry:
    """Read a geometry file, the format chosen by its suffix (see the module table).

    Parameters
    ----------
    path : str or os.PathLike
        ``.tri``, ``.dat``, ``.stl``, ``.obj``, ``.off``, ``.ply``, ``.glb``, ``.vtu``, ``.vtk``;
        ``.step``/``.stp``/``.iges``/``.igs`` are tessellated (extra ``shapeparam[cad]``).

    Returns
    -------
    Geometry
        ``metadata["format"]`` names the format read.

    Raises
    ------
    InputError
        Unknown suffix (the message lists the supported ones).
    FileFormatError
        Unreadable or malformed file (the message names the file and, where known, the line).
    """
    p = Path(path)
    reader = _lookup(_READERS, p, "read")
    try:
        return reader(p)
    except FileFormatError:
        raise
    except InputError as exc:  # a geometry the file holds but shapeparam refuses: name the file
        raise FileFormatError(p, str(exc)) from exc


def write_geometry(
    path: PathLike, geometry: Geometry, *, overwrite: bool = True, **options: Any
) -> Path:
    """Write a geometry file, the format chosen by its suffix; atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination (suffixes as for :func:`read_geometry`).
    geometry : Geometry
        What to write (a 3D triangulation, or a 2D airfoil for ``.dat``).
    overwrite : bool
        Whether an existing file may be replaced.
    **options
        Options of the format's writer: ``binary``, ``precision``, ``endian``, ``scalars``
        (``.tri``); ``layout``, ``name`` (``.dat``); ``ascii`` (STL, PLY); ``point_data``,
        ``binary`` (VTK).

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    InputError
        Unknown suffix or option, or a geometry the format cannot hold.
    """
    p = Path(path)
    writer = _lookup(_WRITERS, p, "write")
    allowed = [
        name
        for name, par in inspect.signature(writer).parameters.items()
        if name not in ("path", "geometry", "overwrite")
    ]
    if name := next((k for k in options if k not in allowed), None):
        raise InputError(
            f"unknown option `{name}` for {p.suffix} files; valid options: "
            f"{', '.join(allowed) or 'none'}"
        )
    if writer is write_vtk:
        return write_vtk(
            p, geometry, options.pop("point_data", None), overwrite=overwrite, **options
        )
    return writer(p, geometry, overwrite=overwrite, **options)

"""VTK output for ParaView (``.vtu`` XML and legacy ``.vtk``, through meshio), with point data.

:func:`write_vtk` writes a geometry with per-vertex fields — the displacement of a deformation,
the sensitivity of the surface to each parameter — so they can be coloured and warped in
ParaView.  Triangulations become ``triangle`` cells (with the per-face ``component`` ids as cell
data), 2D polylines ``line`` cells in the plane ``z = 0`` (their 2-vectors padded to 3), point
sets ``vertex`` cells.  :func:`read_vtk` reads such a file back.

Binary output (the default) stores float64 and reads back bit-identical; ASCII output is for
debugging and keeps meshio's printed precision.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FileFormatError, InputError
from ..geometry import Geometry
from ._text import read_bytes
from .atomic import atomic_write

__all__ = ["VTK_SUFFIXES", "read_vtk", "write_vtk"]

PathLike = str | os.PathLike[str]
VTK_SUFFIXES = {".vtu": "vtu", ".vtk": "vtk"}


def _file_format(path: Path) -> str:
    fmt = VTK_SUFFIXES.get(path.suffix.lower())
    if fmt is None:
        raise InputError(
            f"`path` {str(path)!r}: VTK output needs the suffix .vtu (XML) or .vtk (legacy)"
        )
    return fmt


def _field(name: Any, values: ArrayLike, geometry: Geometry) -> NDArray:
    if not isinstance(name, str) or not name or any(c.isspace() for c in name):
        raise InputError(f"`point_data` name {name!r} must be a non-empty string without spaces")
    arr = np.asarray(values, dtype=np.float64)
    n = geometry.n_points
    if arr.ndim not in (1, 2) or arr.shape[0] != n:
        raise InputError(
            f"`point_data[{name!r}]` must be an (n,) or (n, k) array with n = {n}, got shape "
            f"{arr.shape}"
        )
    bad = ~np.isfinite(arr.reshape(n, -1)).all(axis=1)
    if bad.any():
        raise InputError(
            f"`point_data[{name!r}]` has a non-finite value at vertex {int(np.flatnonzero(bad)[0])}"
        )
    if arr.ndim == 2 and geometry.dim == 2 and arr.shape[1] == 2:  # 2D vectors → 3D for ParaView
        arr = np.concatenate([arr, np.zeros((n, 1))], axis=1)
    return arr


def _mesh(geometry: Geometry, point_data: Mapping[str, ArrayLike] | None) -> Any:
    import meshio

    pts = np.asarray(geometry.points, dtype=np.float64)
    if geometry.dim == 2:
        pts = np.concatenate([pts, np.zeros((len(pts), 1))], axis=1)
    cell_data: dict[str, list[NDArray]] = {}
    if geometry.faces is not None:
        cells = [("triangle", np.asarray(geometry.faces, dtype=np.int64))]
        if geometry.components is not None:
            cell_data["component"] = [np.asarray(geometry.components, dtype=np.int64)]
    elif geometry.dim == 2 and geometry.n_points > 1:
        cells = [("line", geometry.edges.astype(np.int64))]
    else:
        cells = [("vertex", np.arange(geometry.n_points, dtype=np.int64)[:, None])]
    data = {name: _field(name, v, geometry) for name, v in dict(point_data or {}).items()}
    return meshio.Mesh(pts, cells, point_data=data, cell_data=cell_data)


def write_vtk(
    path: PathLike,
    geometry: Geometry,
    point_data: Mapping[str, ArrayLike] | None = None,
    *,
    binary: bool = True,
    overwrite: bool = True,
) -> Path:
    """Write a geometry and per-vertex fields as ``.vtu`` or legacy ``.vtk``, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; the suffix (``.vtu`` or ``.vtk``) chooses the flavour.
    geometry : Geometry
        Surface (triangles), 2D polyline (lines at z = 0) or point set.
    point_data : mapping of str to (n,) or (n, k) array_like, optional
        Per-vertex fields, e.g. ``{"displacement": T - T0, "dT_dthickness": S}``.  Names must
        not contain whitespace.  2-vectors of a 2D geometry are padded to 3.
    binary : bool
        Binary (exact float64) or ASCII (debugging) encoding.
    overwrite : bool
        Whether an existing file may be replaced.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    InputError
        Wrong suffix, a field of the wrong length, a non-finite value, a bad field name.
    """
    import meshio

    p = Path(path)
    fmt = _file_format(p)
    mesh = _mesh(geometry, point_data)
    with tempfile.TemporaryDirectory(prefix="shapeparam-vtk-") as tmp:
        scratch = Path(tmp) / f"out.{fmt}"
        with contextlib.redirect_stderr(io.StringIO()):  # meshio warns about ASCII on stderr
            meshio.write(scratch, mesh, file_format=fmt, binary=binary)
        payload = scratch.read_bytes()
    with atomic_write(p, mode="wb", overwrite=overwrite) as fh:
        fh.write(payload)
    return p


def read_vtk(path: PathLike) -> Geometry:
    """Read a ``.vtu``/``.vtk`` file written by :func:`write_vtk` (or any triangle/line mesh).

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    Geometry
        A 3D triangulation when the file has triangle cells (``components`` from the cell data
        ``component``), else a 2D polyline when it has line cells and every z is 0 (``closed``
        when the last line returns to the first vertex), else a point set.  The point data are in
        ``metadata["point_data"]`` (3-vectors of a 2D polyline trimmed back to 2).

    Raises
    ------
    FileFormatError
        Unreadable or malformed file, NaN coordinates, indices out of range.
    """
    import meshio

    p = Path(path)
    fmt = _file_format(p)
    read_bytes(p)  # uniform errors for a missing or empty file
    reader = meshio.vtu.read if fmt == "vtu" else meshio.vtk.read  # meshio.read may sys.exit
    sink = io.StringIO()
    try:
        with contextlib.redirect_stderr(sink), contextlib.redirect_stdout(sink):
            mesh = reader(str(p))
    except Exception as exc:  # meshio raises anything from deep inside its parsers
        detail = f"missing {exc}" if isinstance(exc, KeyError) else str(exc)
        raise FileFormatError(
            p, f"cannot read {fmt.upper()}: {detail or type(exc).__name__}"
        ) from exc
    try:
        return _geometry(p, mesh)
    except InputError as exc:
        raise FileFormatError(p, str(exc)) from exc


def _geometry(p: Path, mesh: Any) -> Geometry:
    pts = np.asarray(mesh.points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[0] == 0 or pts.shape[1] not in (2, 3):
        raise FileFormatError(p, f"no usable points (array of shape {pts.shape})")
    blocks = {block.type: k for k, block in enumerate(mesh.cells)}
    point_data = {k: np.asarray(v, dtype=np.float64) for k, v in mesh.point_data.items()}
    meta: dict[str, Any] = {"format": "vtk", "point_data": point_data}
    if "triangle" in blocks:
        k = blocks["triangle"]
        faces = np.asarray(mesh.cells[k].data, dtype=np.int64)
        comps = mesh.cell_data.get("component")
        comp = None if comps is None else np.asarray(comps[k]).astype(np.int64).ravel()
        if pts.shape[1] == 2:
            pts = np.concatenate([pts, np.zeros((len(pts), 1))], axis=1)
        return Geometry(pts, faces=faces, components=comp, name=p.stem, metadata=meta)
    flat = pts.shape[1] == 2 or bool(np.all(pts[:, 2] == 0.0))
    if "line" in blocks and flat:
        lines = np.asarray(mesh.cells[blocks["line"]].data, dtype=np.int64)
        n = len(pts)
        closed = lines.shape[0] == n and lines.shape[1] == 2 and lines[-1].tolist() == [n - 1, 0]
        for key, v in point_data.items():
            if v.ndim == 2 and v.shape[1] == 3 and np.all(v[:, 2] == 0.0):
                point_data[key] = v[:, :2]
        return Geometry(pts[:, :2], closed=closed, name=p.stem, metadata=meta)
    return Geometry(pts, name=p.stem, metadata=meta)

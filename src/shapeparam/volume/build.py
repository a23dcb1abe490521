"""Build meshes in code: structured hexahedral blocks, and element meshes as OpenFOAM polyMeshes.

Small meshes generated here (rather than downloaded) feed the tests and the quick CFD runs.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..io.foam import PolyTopology, write_polymesh_topology
from ..io.volume_mesh import CellBlock, VolumeMesh
from .topology import element_topology

__all__ = ["element_to_poly", "polymesh_from_elements", "structured_hex_mesh"]

PathLike = str | os.PathLike[str]


def structured_hex_mesh(grid: ArrayLike, *, periodic_i: bool = False) -> VolumeMesh:
    """A hexahedral mesh of a structured block of points.

    Parameters
    ----------
    grid : (ni, nj, nk, 3) array_like
        Point coordinates; cell ``(i, j, k)`` has corners ``(i..i+1, j..j+1, k..k+1)``, ordered
        so that a grid whose ``(i, j, k)`` axes are right-handed gives positive volumes.
    periodic_i : bool
        Close the block in ``i`` (an O-grid): the last cell layer joins ``i = ni - 1`` to
        ``i = 0``.

    Returns
    -------
    VolumeMesh
        Points in C order of ``(i, j, k)``; markers ``imin``, ``imax`` (unless periodic),
        ``jmin``, ``jmax``, ``kmin``, ``kmax`` with quad faces.
    """
    g = np.asarray(grid, dtype=np.float64)
    if g.ndim != 4 or g.shape[3] != 3 or min(g.shape[:3]) < 2:
        raise InputError(f"`grid` must be (ni, nj, nk, 3) with every n >= 2, got {g.shape}")
    ni, nj, nk = g.shape[:3]
    idx = np.arange(ni * nj * nk).reshape(ni, nj, nk)
    if periodic_i:
        idx = np.concatenate([idx, idx[:1]], axis=0)
    a = idx[:-1, :-1, :-1]
    b = idx[1:, :-1, :-1]
    c = idx[1:, 1:, :-1]
    d = idx[:-1, 1:, :-1]
    hexes = np.stack(
        [a, b, c, d, idx[:-1, :-1, 1:], idx[1:, :-1, 1:], idx[1:, 1:, 1:], idx[:-1, 1:, 1:]],
        axis=-1,
    ).reshape(-1, 8)

    def quads(p00, p10, p11, p01):
        return np.stack([p00, p10, p11, p01], axis=-1).reshape(-1, 4)

    markers = {
        "jmin": quads(idx[:-1, 0, :-1], idx[1:, 0, :-1], idx[1:, 0, 1:], idx[:-1, 0, 1:]),
        "jmax": quads(idx[:-1, -1, :-1], idx[:-1, -1, 1:], idx[1:, -1, 1:], idx[1:, -1, :-1]),
        "kmin": quads(idx[:-1, :-1, 0], idx[:-1, 1:, 0], idx[1:, 1:, 0], idx[1:, :-1, 0]),
        "kmax": quads(idx[:-1, :-1, -1], idx[1:, :-1, -1], idx[1:, 1:, -1], idx[:-1, 1:, -1]),
    }
    if not periodic_i:
        markers["imin"] = quads(idx[0, :-1, :-1], idx[0, :-1, 1:], idx[0, 1:, 1:], idx[0, 1:, :-1])
        markers["imax"] = quads(
            idx[-1, :-1, :-1], idx[-1, 1:, :-1], idx[-1, 1:, 1:], idx[-1, :-1, 1:]
        )
    return VolumeMesh(
        g.reshape(-1, 3),
        (CellBlock("hexahedron", hexes),),
        {k: (CellBlock("quad", v),) for k, v in markers.items()},
    )


def element_to_poly(mesh: VolumeMesh, patch_types: Mapping[str, str] | None = None) -> PolyTopology:
    """The OpenFOAM topology of a 3D element mesh, its boundary faces grouped by marker.

    Parameters
    ----------
    mesh : VolumeMesh
        3D cells; every boundary face must belong to exactly one marker.
    patch_types : dict of str to str, optional
        OpenFOAM patch type per marker (``wall``, ``patch``, ``empty``, ...); default
        ``patch``.

    Raises
    ------
    InputError
        A boundary face in no marker (the first is named by its points).
    """
    topo, _ = element_topology(mesh)
    types = dict(patch_types or {})
    ni = topo.n_internal_faces
    nb = topo.n_faces - ni
    bface = np.arange(ni, topo.n_faces)
    keys = [
        np.sort(topo.face_points[topo.face_offsets[f] : topo.face_offsets[f + 1]]).tobytes()
        for f in bface
    ]
    where = {k: i for i, k in enumerate(keys)}
    label = np.full(nb, -1)
    names = list(mesh.markers)
    for mi, name in enumerate(names):
        for blk in mesh.markers[name]:
            for row in np.sort(blk.connectivity, axis=1):
                i = where.get(row.tobytes())
                if i is None:
                    raise InputError(f"marker {name!r}: face {row.tolist()} is not on the boundary")
                label[i] = mi
    if (label < 0).any():
        f = int(bface[np.flatnonzero(label < 0)[0]])
        pts = topo.face_points[topo.face_offsets[f] : topo.face_offsets[f + 1]].tolist()
        raise InputError(f"boundary face with points {pts} belongs to no marker")
    order = np.argsort(label, kind="stable")
    faces = np.concatenate([np.arange(ni), bface[order]])
    sizes = topo.face_sizes()[faces]
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    fpts = np.concatenate(
        [topo.face_points[topo.face_offsets[f] : topo.face_offsets[f + 1]] for f in faces]
    )
    owner = topo.owner[faces]
    patches, start = {}, ni
    for mi, name in enumerate(names):
        n = int((label == mi).sum())
        entry: dict = {"type": types.get(name, "patch")}
        if entry["type"] in ("wall", "empty"):
            entry["inGroups"] = f"1({entry['type']})"
        entry.update({"nFaces": n, "startFace": start})
        patches[name] = entry
        start += n
    return PolyTopology(offsets, fpts, owner, topo.neighbour, patches)


def polymesh_from_elements(
    path: PathLike,
    mesh: VolumeMesh,
    patch_types: Mapping[str, str] | None = None,
    *,
    overwrite: bool = False,
) -> Path:
    """Write a 3D element mesh as an ASCII OpenFOAM polyMesh (markers become patches).

    Returns
    -------
    pathlib.Path
        The polyMesh directory.
    """
    topo = element_to_poly(mesh, patch_types)
    return write_polymesh_topology(
        path,
        mesh.points,
        (topo.face_offsets, topo.face_points),
        topo.owner,
        topo.neighbour,
        topo.patches,
        overwrite=overwrite,
    )

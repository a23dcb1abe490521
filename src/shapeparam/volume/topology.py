"""Element cells → face-based polyhedral topology (the OpenFOAM description of a mesh).

Every cell type is a polyhedron given by its faces, listed here with outward normals for the
VTK corner order (the order of SU2, VTU and meshio).  :func:`element_topology` matches the faces
of neighbouring cells, so element meshes and OpenFOAM meshes share one quality code
(:mod:`shapeparam.volume.quality`).  A 2D mesh (triangles, quads in the plane) is extruded
by a unit depth into prisms and hexahedra first (:func:`extrude_2d`), as OpenFOAM does.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..io.foam import PolyTopology
from ..io.volume_mesh import CellBlock, VolumeMesh

__all__ = ["CELL_FACES", "CORNER_EDGES", "element_topology", "extrude_2d", "mesh_topology"]

#: faces of each cell type, corners ordered so that the right-hand normal points out
CELL_FACES: dict[str, tuple[tuple[int, ...], ...]] = {
    "tetra": ((0, 2, 1), (0, 1, 3), (1, 2, 3), (0, 3, 2)),
    "pyramid": ((0, 3, 2, 1), (0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)),
    "wedge": ((0, 1, 2), (3, 5, 4), (0, 3, 4, 1), (1, 4, 5, 2), (2, 5, 3, 0)),
    "hexahedron": (
        (0, 3, 2, 1),
        (4, 5, 6, 7),
        (0, 1, 5, 4),
        (1, 2, 6, 5),
        (2, 3, 7, 6),
        (3, 0, 4, 7),
    ),
}
#: per corner, its three edge neighbours in right-handed order (positive for a valid cell);
#: the pyramid's apex (4 edges) is left out
CORNER_EDGES: dict[str, tuple[tuple[int, int, int, int], ...]] = {
    "tetra": ((0, 1, 2, 3), (1, 2, 0, 3), (2, 0, 1, 3), (3, 0, 2, 1)),
    "pyramid": ((0, 1, 3, 4), (1, 2, 0, 4), (2, 3, 1, 4), (3, 0, 2, 4)),
    "wedge": ((0, 2, 1, 3), (1, 0, 2, 4), (2, 1, 0, 5), (3, 4, 5, 0), (4, 5, 3, 1), (5, 3, 4, 2)),
    "hexahedron": (
        (0, 1, 3, 4),
        (1, 2, 0, 5),
        (2, 3, 1, 6),
        (3, 0, 2, 7),
        (4, 7, 5, 0),
        (5, 4, 6, 1),
        (6, 5, 7, 2),
        (7, 6, 4, 3),
    ),
}


def extrude_2d(mesh: VolumeMesh, depth: float = 1.0) -> VolumeMesh:
    """Extrude a 2D mesh (triangles, quads in the xy-plane) into one layer of 3D cells.

    Points ``i`` (z = 0) and ``i + n`` (z = ``depth``); triangles become prisms, quads hexahedra
    (their corner order fixed so that cells of positive area give positive volume); the
    markers' lines become quads.

    Parameters
    ----------
    mesh : VolumeMesh
        With ``dim == 2``.
    depth : float

    Returns
    -------
    VolumeMesh
        3D, ``2 n`` points.
    """
    if mesh.dim != 2:
        raise InputError("extrude_2d needs a 2D mesh")
    n = mesh.n_points
    pts = np.vstack(
        [
            np.column_stack([mesh.points, np.zeros(n)]),
            np.column_stack([mesh.points, np.full(n, float(depth))]),
        ]
    )
    cells = []
    for b in mesh.cells:
        c = b.connectivity
        if b.type == "triangle":  # VTK wedge: base (0,1,2) normal away from the top
            base = c[:, [0, 2, 1]]
            cells.append(CellBlock("wedge", np.hstack([base, base + n])))
        elif b.type == "quad":
            cells.append(CellBlock("hexahedron", np.hstack([c, c + n])))
        else:
            raise InputError(f"cannot extrude {b.type} cells")
    markers = {}
    for name, blocks in mesh.markers.items():
        quads = [
            np.column_stack(
                [
                    b.connectivity[:, 0],
                    b.connectivity[:, 1],
                    b.connectivity[:, 1] + n,
                    b.connectivity[:, 0] + n,
                ]
            )
            for b in blocks
            if b.type == "line"
        ]
        markers[name] = (CellBlock("quad", np.vstack(quads)),) if quads else ()
    return VolumeMesh(pts, tuple(cells), markers)


def element_topology(mesh: VolumeMesh) -> tuple[PolyTopology, NDArray]:
    """Faces, owner and neighbour of a 3D element mesh.

    Parameters
    ----------
    mesh : VolumeMesh
        3D cells (tetra, pyramid, wedge, hexahedron).

    Returns
    -------
    topology : PolyTopology
        Internal faces first (owner < neighbour, sorted), then the boundary faces (one patch
        ``"boundary"``).
    cell_of_block : (n_cells,) int ndarray
        The block index of every cell (cells numbered block after block).

    Raises
    ------
    InputError
        A face shared by more than two cells (non-manifold mesh).
    """
    keys, faces, owners = [], [], []
    cell0 = 0
    block_of = []
    for bi, b in enumerate(mesh.cells):
        if b.type not in CELL_FACES:
            raise InputError(f"{b.type} cells are not volume cells")
        m = len(b)
        block_of.append(np.full(m, bi))
        for f in CELL_FACES[b.type]:
            corners = b.connectivity[:, list(f)]
            faces.extend(corners)
            owners.append(np.arange(cell0, cell0 + m))
            k = np.sort(corners, axis=1)
            if k.shape[1] == 3:
                k = np.column_stack([k, np.full(m, -1)])
            keys.append(k)
        cell0 += m
    if not keys:
        empty = np.zeros(0, dtype=np.int64)
        return PolyTopology(np.zeros(1, dtype=np.int64), empty, empty, empty, {}), empty
    key = np.vstack(keys)
    own = np.concatenate(owners)
    order = np.lexsort(key.T[::-1])
    ks = key[order]
    same = (ks[1:] == ks[:-1]).all(axis=1)
    if (same[1:] & same[:-1]).any():
        i = int(np.flatnonzero(same[1:] & same[:-1])[0])
        raise InputError(
            f"a face with points {ks[i + 1][ks[i + 1] >= 0].tolist()} is shared by "
            "more than two cells"
        )
    first = np.flatnonzero(same)
    a, b = order[first], order[first + 1]  # the two sides of every internal face
    paired = np.zeros(len(own), dtype=bool)
    paired[a] = paired[b] = True
    ca, cb = own[a], own[b]
    use_a = ca < cb
    f_int = np.where(use_a, a, b)
    o_int = np.minimum(ca, cb)
    n_int = np.maximum(ca, cb)
    srt = np.lexsort((n_int, o_int))
    f_int, o_int, n_int = f_int[srt], o_int[srt], n_int[srt]
    f_bnd = np.flatnonzero(~paired)
    f_bnd = f_bnd[np.argsort(own[f_bnd], kind="stable")]
    chosen = np.concatenate([f_int, f_bnd])
    sizes = np.array([len(faces[i]) for i in chosen], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    fpts = np.concatenate([faces[i] for i in chosen]) if len(chosen) else np.zeros(0, np.int64)
    owner = np.concatenate([o_int, own[f_bnd]])
    patches = {
        "boundary": {"type": "patch", "nFaces": int(f_bnd.size), "startFace": int(f_int.size)}
    }
    topo = PolyTopology(
        offsets, fpts.astype(np.int64), owner.astype(np.int64), n_int.astype(np.int64), patches
    )
    return topo, np.concatenate(block_of) if block_of else np.zeros(0, dtype=np.int64)


def mesh_topology(mesh: VolumeMesh) -> PolyTopology:
    """The face-based topology of any 3D mesh (read from OpenFOAM, or built from elements)."""
    if mesh.topology is not None:
        return mesh.topology
    return element_topology(mesh)[0]

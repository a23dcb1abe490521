"""The discrete surface of a CAD model: an OpenCASCADE tessellation, vertices merged across faces.

The parameterization is built on this triangulation, as on any other surface.  Every vertex
remembers the face it was made on and its ``(u, v)`` there (``metadata["cad_face"]``,
``metadata["cad_uv"]``), so the deformed triangulation can be compared with the deformed CAD
surface point by point.  Vertices on an edge shared by two faces are merged (within
``1e-9`` of the model size) and keep the first face that made them.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from ..geometry import Geometry
from ._ocp import ocp
from .model import CadModel

__all__ = ["tessellate"]


def tessellate(model: CadModel, tolerance: float = 1e-3, *, angle: float = 0.3) -> Geometry:
    """Triangulate a CAD model.

    Parameters
    ----------
    model : CadModel
    tolerance : float
        Largest distance between a triangle and the CAD surface (OpenCASCADE's linear
        deflection), in model units.
    angle : float
        Angular deflection in radians.

    Returns
    -------
    Geometry
        A 3D triangulation with ``metadata["cad_face"]`` ``(n,)`` int and
        ``metadata["cad_uv"]`` ``(n, 2)`` float.

    Raises
    ------
    InputError
        A non-positive tolerance, or a face OpenCASCADE could not triangulate (named).
    """
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise InputError(f"`tolerance` must be positive, got {tolerance}")
    o = ocp()
    mesher = o.BRepMesh_IncrementalMesh(model.shape, float(tolerance), False, float(angle), True)
    mesher.Perform()
    pts, uvs, fids, tris = [], [], [], []
    offset = 0
    for face in model.faces:
        loc = o.TopLoc_Location()
        tri = o.BRep_Tool.Triangulation_s(face.shape, loc)
        if tri is None or tri.NbNodes() == 0:
            raise InputError(f"face {face.index}: OpenCASCADE produced no triangulation")
        n = tri.NbNodes()
        P = np.array([[tri.Node(i).X(), tri.Node(i).Y(), tri.Node(i).Z()] for i in range(1, n + 1)])
        UV = np.array([[tri.UVNode(i).X(), tri.UVNode(i).Y()] for i in range(1, n + 1)])
        T = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)]) - 1
        if face.shape.Orientation() == o.TopAbs_REVERSED:
            T = T[:, ::-1]
        pts.append(P)
        uvs.append(UV)
        fids.append(np.full(n, face.index))
        tris.append(T + offset)
        offset += n
    P = np.concatenate(pts)
    UV = np.concatenate(uvs)
    F = np.concatenate(fids)
    T = np.concatenate(tris)
    size = float(np.ptp(P, axis=0).max()) or 1.0
    tree = cKDTree(P)
    pairs = tree.query_pairs(1e-9 * size, output_type="ndarray")
    rep = np.arange(len(P))
    for a, b in sorted(map(tuple, np.sort(pairs, axis=1))):  # union to the smallest index
        ra, rb = rep[a], rep[b]
        while rep[ra] != ra:
            ra = rep[ra]
        while rep[rb] != rb:
            rb = rep[rb]
        rep[max(ra, rb)] = min(ra, rb)
    for i in range(len(rep)):
        r = rep[i]
        while rep[r] != r:
            r = rep[r]
        rep[i] = r
    keep, new_index = np.unique(rep, return_inverse=True)
    faces = new_index[T]
    good = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    return Geometry(
        P[keep],
        faces[good],
        name="cad-tessellation",
        metadata={"cad_face": F[keep], "cad_uv": UV[keep]},
    )

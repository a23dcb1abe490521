"""A CAD model as shapeparam sees it: B-spline faces, the edges they share, and the OCC shape.

:func:`read_cad` reads a STEP or IGES file through OpenCASCADE, converts every face to a
B-spline/NURBS surface (``BRepBuilderAPI_NurbsConvert``) and records

* per face (:class:`CadFace`): its surface as plain arrays (:class:`~shapeparam.cad.surface.BSplineSurface`:
  poles, weights, knots, degrees), its parameter bounds and the OCC face (trims stay in the
  face's wires and pcurves);
* per edge (:class:`CadEdge`): its 3D curve as a B-spline, its parameter range and the faces
  that meet there, with, for each face, whether the edge is an iso-parametric boundary of that
  face (:class:`EdgeUse`) — what the watertight refit needs.

Everything downstream (tessellation, pole transfer, refit, writing) works from this object.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import FileFormatError, InputError
from ._ocp import from_array1, from_array2, ocp
from .surface import BSplineCurve, BSplineSurface

__all__ = ["CAD_SUFFIXES", "CadEdge", "CadFace", "CadModel", "EdgeUse", "read_cad"]

#: File suffixes read as CAD, and the reader for each.
CAD_SUFFIXES = {".step": "step", ".stp": "step", ".iges": "iges", ".igs": "iges"}


@dataclass(frozen=True)
class EdgeUse:
    """How one face uses one edge.

    Attributes
    ----------
    face : int
        Face index.
    axis : {"u", "v", None}
        The face parameter held constant along the edge (``"u"``: the edge is a ``u = const``
        boundary, running along ``v``); ``None`` when the edge is no iso-parametric line.
    side : {0, -1, None}
        ``0`` if the constant is the face's lower bound, ``-1`` the upper.
    scale, offset : float
        The running face parameter as ``scale * t + offset`` of the edge parameter ``t``.
    """

    face: int
    axis: str | None
    side: int | None
    scale: float = 1.0
    offset: float = 0.0


@dataclass(eq=False)
class CadEdge:
    """An edge of the model.

    Attributes
    ----------
    index : int
    curve : BSplineCurve or None
        Its 3D curve (``None`` for a degenerate edge).
    bounds : (float, float)
        The edge's parameter range on ``curve``.
    uses : list of EdgeUse
        The faces that meet at the edge (two for an inner edge of a closed shell).
    shape : TopoDS_Edge
    """

    index: int
    curve: BSplineCurve | None
    bounds: tuple[float, float]
    uses: list[EdgeUse]
    shape: Any = field(repr=False)

    @property
    def faces(self) -> tuple[int, ...]:
        """Indices of the faces that meet at this edge."""
        return tuple(u.face for u in self.uses)

    def pcurve_uv(self, face: CadFace, t: NDArray) -> NDArray:
        """``(m, 2)`` face parameters of the edge at edge parameters ``t`` (from its pcurve)."""
        o = ocp()
        c2d = o.BRep_Tool.CurveOnSurface_s(self.shape, face.shape, 0.0, 0.0)
        out = np.empty((len(t), 2))
        for k, tk in enumerate(t):
            p = c2d.Value(float(tk))
            out[k] = (p.X(), p.Y())
        return out


@dataclass(eq=False)
class CadFace:
    """A face of the model, with its B-spline surface.

    Attributes
    ----------
    index : int
    surface : BSplineSurface
    uv_bounds : (u0, u1, v0, v1)
        The face's extent in its surface's parameters (its trims' bounding box).
    edges : list of int
        Indices of its edges.
    shape : TopoDS_Face
    """

    index: int
    surface: BSplineSurface
    uv_bounds: tuple[float, float, float, float]
    edges: list[int]
    shape: Any = field(repr=False)

    @property
    def n_poles(self) -> int:
        """Number of poles of the face's surface."""
        nu, nv = self.surface.shape
        return nu * nv


@dataclass(eq=False)
class CadModel:
    """A CAD model: faces as B-spline surfaces, their shared edges, the OCC shape.

    Attributes
    ----------
    shape : TopoDS_Shape
        The model after conversion of every face to a B-spline surface.
    faces : list of CadFace
    edges : list of CadEdge
    path : Path or None
        The file it was read from.
    """

    shape: Any = field(repr=False)
    faces: list[CadFace]
    edges: list[CadEdge]
    path: Path | None = None

    @classmethod
    def from_shape(cls, shape: Any, *, path: Path | None = None) -> CadModel:
        """Convert an OCC shape (faces to B-splines) and record faces and edges.

        Raises
        ------
        InputError
            A face whose surface cannot be converted to a B-spline, named by its index.
        """
        o = ocp()
        name = f"{path}" if path else "shape"
        try:
            nurbs = o.BRepBuilderAPI_NurbsConvert(shape, True).Shape()
        except Exception as exc:
            raise InputError(
                f"{name}: OpenCASCADE cannot convert the faces to B-splines: {exc}"
            ) from exc
        face_shapes: list[Any] = []
        exp = o.TopExp_Explorer(nurbs, o.TopAbs_FACE)
        while exp.More():
            face_shapes.append(o.TopoDS.Face(exp.Current()))
            exp.Next()
        if not face_shapes:
            raise InputError(f"{name}: the model has no faces")
        faces = [_face(o, k, f, name) for k, f in enumerate(face_shapes)]
        emap = o.IndexedDataMap_TopoDS_Shape_List_TopoDS_Shape_TopTools_ShapeMapHasher()
        o.TopExp.MapShapesAndAncestors_s(nurbs, o.TopAbs_EDGE, o.TopAbs_FACE, emap)
        edges = []
        for i in range(1, emap.Extent() + 1):
            eshape = o.TopoDS.Edge(emap.FindKey(i))
            owners = []
            for anc in emap.FindFromIndex(i):
                for k, f in enumerate(face_shapes):
                    if f.IsSame(anc) and k not in owners:
                        owners.append(k)
            edge = _edge(o, len(edges), eshape, [faces[k] for k in owners])
            for k in owners:
                faces[k].edges.append(edge.index)
            edges.append(edge)
        return cls(nurbs, faces, edges, path)

    @property
    def shared_edges(self) -> list[CadEdge]:
        """Edges where two or more faces meet."""
        return [e for e in self.edges if len(e.uses) >= 2]

    def bounding_box(self) -> tuple[NDArray, NDArray]:
        """``(lo, hi)`` corners of the box around every pole of every face."""
        P = np.concatenate([f.surface.poles.reshape(-1, 3) for f in self.faces])
        return P.min(axis=0), P.max(axis=0)

    def summary(self) -> dict[str, Any]:
        """Counts, degrees and the bounding box, for ``shapeparam inspect``."""
        lo, hi = self.bounding_box()
        return {
            "file": str(self.path) if self.path else None,
            "faces": len(self.faces),
            "edges": len(self.edges),
            "shared_edges": len(self.shared_edges),
            "surface_types": sorted(
                {
                    ("NURBS" if f.surface.weights is not None else "B-spline")
                    + f" {f.surface.degree_u}x{f.surface.degree_v}"
                    for f in self.faces
                }
            ),
            "poles": int(sum(f.n_poles for f in self.faces)),
            "bounding_box": [lo.tolist(), hi.tolist()],
        }


def _surface_arrays(o: Any, s: Any) -> BSplineSurface:
    if s.IsUPeriodic():
        s.SetUNotPeriodic()
    if s.IsVPeriodic():
        s.SetVNotPeriodic()
    nu, nv, pu, pv = s.NbUPoles(), s.NbVPoles(), s.UDegree(), s.VDegree()
    ku = o.Array1_double(1, nu + pu + 1)
    kv = o.Array1_double(1, nv + pv + 1)
    s.UKnotSequence(ku)
    s.VKnotSequence(kv)
    poles = from_array2(s.Poles(), kind="pnt")
    weights = None
    if s.IsURational() or s.IsVRational():
        w = o.Array2_double(1, nu, 1, nv)
        s.Weights(w)
        weights = from_array2(w)
    return BSplineSurface(poles, from_array1(ku), from_array1(kv), pu, pv, weights)


def _face(o: Any, k: int, fshape: Any, name: str) -> CadFace:
    surf = o.BRep_Tool.Surface_s(fshape)
    if not isinstance(surf, o.Geom_BSplineSurface):
        raise InputError(
            f"{name}: face {k} has a {type(surf).__name__} surface that could not be converted "
            "to a B-spline"
        )
    # a located face (STEP assemblies) gets its surface as a transformed copy: global coordinates
    return CadFace(
        k, _surface_arrays(o, surf.Copy()), tuple(o.BRepTools.UVBounds_s(fshape)), [], fshape
    )


def _curve_arrays(o: Any, c: Any) -> BSplineCurve | None:
    if not isinstance(c, o.Geom_BSplineCurve):
        return None
    if c.IsPeriodic():
        c.SetNotPeriodic()
    n, p = c.NbPoles(), c.Degree()
    kn = o.Array1_double(1, n + p + 1)
    c.KnotSequence(kn)
    poles = from_array1(c.Poles(), kind="pnt")
    weights = None
    if c.IsRational():
        w = o.Array1_double(1, n)
        c.Weights(w)
        weights = from_array1(w)
    return BSplineCurve(poles, from_array1(kn), p, weights)


def _edge(o: Any, index: int, eshape: Any, faces: list[CadFace]) -> CadEdge:
    first, last = o.BRep_Tool.Range_s(eshape)
    curve = None
    if not o.BRep_Tool.Degenerated_s(eshape):
        c = o.BRep_Tool.Curve_s(eshape, 0.0, 0.0)
        curve = _curve_arrays(o, c.Copy()) if c is not None else None
    edge = CadEdge(index, curve, (float(first), float(last)), [], eshape)
    t = np.linspace(first, last, 7)
    for f in faces:
        uv = edge.pcurve_uv(f, t)
        edge.uses.append(_use(f, uv, t))
    return edge


def _use(face: CadFace, uv: NDArray, t: NDArray) -> EdgeUse:
    u0, u1, v0, v1 = face.uv_bounds
    span = max(u1 - u0, v1 - v0, 1e-300)
    for axis, col, lo, hi in (("u", 0, u0, u1), ("v", 1, v0, v1)):
        c = uv[:, col]
        if np.ptp(c) <= 1e-9 * span:
            run = uv[:, 1 - col]
            A = np.vstack([t, np.ones_like(t)]).T
            (a, b), *_ = np.linalg.lstsq(A, run, rcond=None)
            if np.max(np.abs(A @ [a, b] - run)) > 1e-9 * span:
                return EdgeUse(face.index, None, None)
            side = 0 if abs(c[0] - lo) <= abs(c[0] - hi) else -1
            return EdgeUse(face.index, axis, side, float(a), float(b))
    return EdgeUse(face.index, None, None)


def read_cad(path: str | os.PathLike[str]) -> CadModel:
    """Read a STEP (``.step``/``.stp``) or IGES (``.iges``/``.igs``) file.

    Parameters
    ----------
    path : str or PathLike

    Returns
    -------
    CadModel

    Raises
    ------
    FileFormatError
        The file does not exist, is not a regular file, has another suffix, or OpenCASCADE
        cannot read it or finds no shape in it.
    CadUnavailableError
        ``cadquery-ocp`` is not installed (extra ``shapeparam[cad]``).
    """
    p = Path(path)
    kind = CAD_SUFFIXES.get(p.suffix.lower())
    if kind is None:
        raise FileFormatError(
            p,
            f"not a CAD file: suffix {p.suffix!r}, expected one of "
            f"{', '.join(sorted(CAD_SUFFIXES))}",
        )
    if not p.exists():
        raise FileFormatError(p, "no such file")
    if not p.is_file():
        raise FileFormatError(p, "not a regular file")
    o = ocp()
    reader = o.STEPControl_Reader() if kind == "step" else o.IGESControl_Reader()
    status = reader.ReadFile(str(p))
    if status != o.IFSelect_RetDone:
        raise FileFormatError(p, f"OpenCASCADE cannot read it as {kind.upper()} (status {status})")
    if reader.TransferRoots() == 0:
        raise FileFormatError(p, f"the {kind.upper()} file holds no shape OpenCASCADE can transfer")
    shape = reader.OneShape()
    if shape is None or shape.IsNull():
        raise FileFormatError(p, f"the {kind.upper()} file holds no shape")
    try:
        return CadModel.from_shape(shape, path=p)
    except InputError as exc:
        raise FileFormatError(p, str(exc).removeprefix(f"{p}: ")) from exc

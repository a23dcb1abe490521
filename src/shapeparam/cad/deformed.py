"""A deformed CAD model: new face surfaces and edge curves, their deviation, and the OCC shape.

Both ways back to CAD (:func:`~shapeparam.cad.transfer.pole_transfer` and
:func:`~shapeparam.cad.refit.refit`) return a :class:`DeformedCad`.  It measures itself against
the lattice deformation it stands for (:meth:`DeformedCad.report`):

* per face, the maximum and RMS distance between the new CAD surface and the deformed dense
  sampling of the old one, point by point at the same ``(u, v)`` (an upper bound of the
  geometric distance: any drift in parameter counts too);
* per shared edge, the gap: the largest distance between the two faces' new surfaces along the
  edge, each evaluated on its own pcurve.

:meth:`DeformedCad.to_shape` writes the new geometry into a copy of the model's topology (same
faces, edges and vertices, same pcurves), so the face count and the topology are unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ._ocp import ocp, to_array1, to_array2
from .model import CadModel
from .surface import BSplineCurve, BSplineSurface

__all__ = ["DeformedCad", "FaceDeviation", "PointMap", "apply_to", "as_point_map", "face_samples"]

#: A deformation of space: ``(m, 3)`` points in, ``(m, 3)`` deformed points out.
PointMap = Callable[[NDArray], NDArray]


def as_point_map(deformation: Any) -> PointMap:
    """A :data:`PointMap` from a callable or a solved :class:`~shapeparam.ShapeModel`.

    A model deforms any point by its deformer and current control displacements
    (``model.deformer.deform(points, model.D)``).
    """
    if hasattr(deformation, "deformer") and hasattr(deformation, "D"):
        model = deformation

        def apply(points: NDArray) -> NDArray:
            return np.asarray(model.deformer.deform(points, model.D), dtype=np.float64)

        return apply
    if callable(deformation):
        return deformation
    raise InputError(
        "`deformation` must be a callable (m, 3) -> (m, 3) or a ShapeModel, got "
        f"{type(deformation).__name__}"
    )


def apply_to(f: PointMap, points: NDArray, what: str) -> NDArray:
    """``f(points)``, with an embedding failure (points outside the lattice) naming ``what``."""
    from ..errors import EmbeddingError

    try:
        return np.asarray(f(points), dtype=np.float64)
    except EmbeddingError as exc:
        raise EmbeddingError(f"{what} leaves the deformation's domain: {exc}") from exc


def face_samples(
    face_bounds: tuple[float, float, float, float], n: int = 41
) -> tuple[NDArray, NDArray]:
    """A dense ``n × n`` grid of parameters over a face's bounds, as ``(u, v)`` vectors."""
    u0, u1, v0, v1 = face_bounds
    return np.linspace(u0, u1, n), np.linspace(v0, v1, n)


@dataclass(frozen=True)
class FaceDeviation:
    """Distance between a face's new CAD surface and the deformed dense sampling.

    Attributes
    ----------
    face : int
    max, rms : float
        Over the face's dense sample grid, in model units.
    poles : int
        Poles of the new surface.
    """

    face: int
    max: float
    rms: float
    poles: int


@dataclass(eq=False)
class DeformedCad:
    """The deformed geometry of a CAD model.

    Attributes
    ----------
    model : CadModel
        The model before deformation (topology, pcurves).
    surfaces : list of BSplineSurface
        The new surface of each face.
    curves : list of BSplineCurve or None
        The new 3D curve of each edge (``None`` for degenerate edges).
    deformation : PointMap
        The deformation the new geometry stands for.
    method : str
        ``"pole transfer"`` or ``"refit"``.
    info : dict
        Method details (refinement rounds, knots inserted).
    """

    model: CadModel
    surfaces: list[BSplineSurface]
    curves: list[BSplineCurve | None]
    deformation: PointMap = field(repr=False)
    method: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ measures
    def face_deviation(self, n: int = 41) -> list[FaceDeviation]:
        """Per face: the distance to the deformed dense sampling (see the module docstring)."""
        out = []
        for face, new in zip(self.model.faces, self.surfaces):
            u, v = face_samples(face.uv_bounds, n)
            old = face.surface.evaluate_grid(u, v).reshape(-1, 3)
            target = self.deformation(old)
            got = new.evaluate_grid(u, v).reshape(-1, 3)
            d = np.linalg.norm(got - target, axis=1)
            out.append(
                FaceDeviation(
                    face.index,
                    float(d.max()),
                    float(np.sqrt(np.mean(d**2))),
                    int(new.shape[0] * new.shape[1]),
                )
            )
        return out

    def edge_gaps(self, n: int = 41) -> dict[int, float]:
        """Per shared edge: the largest distance between the faces that meet there."""
        gaps = {}
        for edge in self.model.shared_edges:
            t = np.linspace(*edge.bounds, n)
            pts = [
                self.surfaces[u.face].evaluate(*edge.pcurve_uv(self.model.faces[u.face], t).T)
                for u in edge.uses
            ]
            gap = max(
                float(np.linalg.norm(a - b, axis=1).max())
                for i, a in enumerate(pts)
                for b in pts[i + 1 :]
            )
            gaps[edge.index] = gap
        return gaps

    def report(self, n: int = 41) -> dict[str, Any]:
        """Deviation per face, gaps per shared edge, and their maxima."""
        faces = self.face_deviation(n)
        gaps = self.edge_gaps(n)
        return {
            "method": self.method,
            "faces": [f.__dict__ for f in faces],
            "max_deviation": max(f.max for f in faces),
            "rms_deviation": float(np.sqrt(np.mean([f.rms**2 for f in faces]))),
            "max_gap": max(gaps.values(), default=0.0),
            "gaps": gaps,
            "poles": sum(f.poles for f in faces),
            **self.info,
        }

    # ------------------------------------------------------------------ back to OCC
    def to_shape(self) -> Any:
        """The deformed model as an OCC shape with the original topology.

        Returns
        -------
        TopoDS_Shape
            A copy of the model's shape whose faces carry the new surfaces, edges the new
            curves and vertices the deformed points; pcurves are kept.
        """
        o = ocp()
        copy = o.BRepBuilderAPI_Copy(self.model.shape, True, False).Shape()
        faces = []
        exp = o.TopExp_Explorer(copy, o.TopAbs_FACE)
        while exp.More():
            faces.append(o.TopoDS.Face(exp.Current()))
            exp.Next()
        emap = o.IndexedDataMap_TopoDS_Shape_List_TopoDS_Shape_TopTools_ShapeMapHasher()
        o.TopExp.MapShapesAndAncestors_s(copy, o.TopAbs_EDGE, o.TopAbs_FACE, emap)
        if len(faces) != len(self.surfaces) or emap.Extent() != len(self.curves):
            raise InputError("the copied shape does not match the model's faces and edges")
        builder = o.BRep_Builder()
        tol = 1e-7
        for f, s in zip(faces, self.surfaces):
            # pcurves are stored per (edge, surface): read them off the old surface first
            pcurves = []
            ex = o.TopExp_Explorer(f, o.TopAbs_EDGE)
            while ex.More():
                e = o.TopoDS.Edge(ex.Current())
                c1 = o.BRep_Tool.CurveOnSurface_s(e, f, 0.0, 0.0)
                c2 = None
                if o.BRep_Tool.IsClosed_s(e, f):
                    c2 = o.BRep_Tool.CurveOnSurface_s(o.TopoDS.Edge(e.Reversed()), f, 0.0, 0.0)
                pcurves.append((e, c1, c2, o.BRep_Tool.Range_s(e, f)))
                ex.Next()
            builder.UpdateFace(f, _occ_surface(s), o.TopLoc_Location(), tol)
            for e, c1, c2, (first, last) in pcurves:
                if c2 is not None:
                    builder.UpdateEdge(e, c1, c2, f, tol)
                else:
                    builder.UpdateEdge(e, c1, f, tol)
                builder.Range(e, f, first, last)
        vmap = o.IndexedMap_TopoDS_Shape_TopTools_ShapeMapHasher()
        o.TopExp.MapShapes_s(copy, o.TopAbs_VERTEX, vmap)
        for i in range(1, vmap.Extent() + 1):
            v = o.TopoDS.Vertex(vmap.FindKey(i))
            p = o.BRep_Tool.Pnt_s(v)
            q = self.deformation(np.array([[p.X(), p.Y(), p.Z()]]))[0]
            builder.UpdateVertex(v, o.gp_Pnt(*map(float, q)), tol)
        for i, curve in enumerate(self.curves):
            if curve is None:
                continue
            e = o.TopoDS.Edge(emap.FindKey(i + 1))
            builder.UpdateEdge(e, _occ_curve(curve), tol)
        o.BRepLib.SameParameter_s(copy, tol, True)
        return copy


def _mults(knots: NDArray) -> tuple[NDArray, NDArray]:
    vals, mult = np.unique(np.round(knots, 14), return_counts=True)
    # keep the exact first occurrence of each distinct knot
    exact = np.array([knots[np.argmin(np.abs(knots - v))] for v in vals])
    return exact, mult


def _occ_surface(s: BSplineSurface) -> Any:
    o = ocp()
    ku, mu = _mults(s.knots_u)
    kv, mv = _mults(s.knots_v)
    args = [to_array2(s.poles, kind="pnt")]
    if s.weights is not None:
        args.append(to_array2(s.weights))
    args += [
        to_array1(ku),
        to_array1(kv),
        to_array1(mu, kind="int"),
        to_array1(mv, kind="int"),
        int(s.degree_u),
        int(s.degree_v),
    ]
    return o.Geom_BSplineSurface(*args)


def _occ_curve(c: BSplineCurve) -> Any:
    o = ocp()
    k, m = _mults(c.knots)
    args = [to_array1(c.poles, kind="pnt")]
    if c.weights is not None:
        args.append(to_array1(c.weights))
    args += [to_array1(k), to_array1(m, kind="int"), int(c.degree)]
    return o.Geom_BSplineCurve(*args)

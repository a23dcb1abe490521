"""The one place that imports OpenCASCADE (the ``cadquery-ocp`` wheel, extra ``shapeparam[cad]``).

Every other module of :mod:`shapeparam.cad` calls :func:`ocp` and reads the classes it needs
from the returned namespace, so that ``import shapeparam.cad`` works without OpenCASCADE and a
missing extra gives one clear error.
"""

from __future__ import annotations

import importlib
from functools import cache
from types import SimpleNamespace

import numpy as np
from numpy.typing import NDArray

from ..errors import ShapeParamError

__all__ = ["CadUnavailableError", "from_array1", "from_array2", "ocp", "to_array1", "to_array2"]


class CadUnavailableError(ShapeParamError, ImportError):
    """OpenCASCADE's Python bindings are not installed: ``pip install 'shapeparam[cad]'``."""


_NAMES = {
    "gp": ["gp_Pnt", "gp_Pnt2d"],
    "collections": [
        "Array1_gp_Pnt",
        "Array2_gp_Pnt",
        "Array1_double",
        "Array2_double",
        "Array1_int",
        "IndexedDataMap_TopoDS_Shape_List_TopoDS_Shape_TopTools_ShapeMapHasher",
        "IndexedMap_TopoDS_Shape_TopTools_ShapeMapHasher",
    ],
    "Geom": ["Geom_BSplineSurface", "Geom_BSplineCurve"],
    "GeomAPI": ["GeomAPI_PointsToBSpline"],
    "BRep": ["BRep_Tool", "BRep_Builder"],
    "BRepTools": ["BRepTools"],
    "BRepBuilderAPI": [
        "BRepBuilderAPI_NurbsConvert",
        "BRepBuilderAPI_MakeEdge",
        "BRepBuilderAPI_MakeWire",
        "BRepBuilderAPI_Copy",
        "BRepBuilderAPI_Sewing",
    ],
    "BRepOffsetAPI": ["BRepOffsetAPI_ThruSections"],
    "BRepMesh": ["BRepMesh_IncrementalMesh"],
    "BRepCheck": ["BRepCheck_Analyzer"],
    "BRepLib": ["BRepLib"],
    "TopExp": ["TopExp_Explorer", "TopExp"],
    "TopAbs": ["TopAbs_FACE", "TopAbs_EDGE", "TopAbs_VERTEX", "TopAbs_REVERSED"],
    "TopoDS": ["TopoDS"],
    "TopLoc": ["TopLoc_Location"],
    "STEPControl": ["STEPControl_Reader", "STEPControl_Writer", "STEPControl_AsIs"],
    "IGESControl": ["IGESControl_Reader", "IGESControl_Writer"],
    "IFSelect": ["IFSelect_RetDone"],
    "ShapeFix": ["ShapeFix_Shape"],
    "GeomAbs": ["GeomAbs_C2"],
}


@cache
def ocp() -> SimpleNamespace:
    """The OpenCASCADE classes shapeparam uses, as attributes of one namespace.

    Raises
    ------
    CadUnavailableError
        ``cadquery-ocp`` is not installed or does not load.
    """
    ns = SimpleNamespace()
    try:
        for module, names in _NAMES.items():
            mod = importlib.import_module(f"OCP.{module}")
            for name in names:
                setattr(ns, name, getattr(mod, name))
        _silence()
    except (ImportError, AttributeError) as exc:
        raise CadUnavailableError(
            "CAD support needs OpenCASCADE's Python bindings (cadquery-ocp >= 8.0): "
            f"pip install 'shapeparam[cad]' ({type(exc).__name__}: {exc})"
        ) from exc
    return ns


def _silence() -> None:
    """Keep OpenCASCADE's reader/writer chatter off stdout: the library never prints."""
    from OCP.Message import Message, Message_Gravity

    for printer in Message.DefaultMessenger_s().Printers():
        printer.SetTraceLevel(Message_Gravity.Message_Fail)


def from_array1(arr: object, *, kind: str = "double") -> NDArray:
    """A 1-based OCP ``Array1`` of doubles, ints or gp_Pnt as a numpy array."""
    lo, hi = arr.Lower(), arr.Upper()
    if kind == "pnt":
        return np.array(
            [[arr.Value(i).X(), arr.Value(i).Y(), arr.Value(i).Z()] for i in range(lo, hi + 1)],
            dtype=np.float64,
        )
    return np.array(
        [arr.Value(i) for i in range(lo, hi + 1)], dtype=np.int64 if kind == "int" else np.float64
    )


def from_array2(arr: object, *, kind: str = "double") -> NDArray:
    """A 1-based OCP ``Array2`` of doubles or gp_Pnt as a numpy array ``(rows, cols[, 3])``."""
    r0, r1, c0, c1 = arr.LowerRow(), arr.UpperRow(), arr.LowerCol(), arr.UpperCol()
    if kind == "pnt":
        out = np.empty((r1 - r0 + 1, c1 - c0 + 1, 3))
        for i in range(r0, r1 + 1):
            for j in range(c0, c1 + 1):
                p = arr.Value(i, j)
                out[i - r0, j - c0] = (p.X(), p.Y(), p.Z())
        return out
    return np.array(
        [[arr.Value(i, j) for j in range(c0, c1 + 1)] for i in range(r0, r1 + 1)], dtype=np.float64
    )


def to_array1(values: NDArray, *, kind: str = "double") -> object:
    """A numpy vector (or ``(n, 3)`` points with ``kind="pnt"``) as a 1-based OCP ``Array1``."""
    o = ocp()
    v = np.asarray(values)
    n = v.shape[0]
    if kind == "pnt":
        arr = o.Array1_gp_Pnt(1, n)
        for i, p in enumerate(v):
            arr.SetValue(i + 1, o.gp_Pnt(float(p[0]), float(p[1]), float(p[2])))
        return arr
    arr = o.Array1_int(1, n) if kind == "int" else o.Array1_double(1, n)
    for i, x in enumerate(v):
        arr.SetValue(i + 1, int(x) if kind == "int" else float(x))
    return arr


def to_array2(values: NDArray, *, kind: str = "double") -> object:
    """A numpy ``(rows, cols[, 3])`` array as a 1-based OCP ``Array2``."""
    o = ocp()
    v = np.asarray(values, dtype=np.float64)
    rows, cols = v.shape[:2]
    if kind == "pnt":
        arr = o.Array2_gp_Pnt(1, rows, 1, cols)
        for i in range(rows):
            for j in range(cols):
                p = v[i, j]
                arr.SetValue(i + 1, j + 1, o.gp_Pnt(float(p[0]), float(p[1]), float(p[2])))
        return arr
    arr = o.Array2_double(1, rows, 1, cols)
    for i in range(rows):
        for j in range(cols):
            arr.SetValue(i + 1, j + 1, float(v[i, j]))
    return arr

"""shapeparam — constraint-based shape parameterization of discrete surfaces.

The designer picks what matters on the surface (pilot points, thicknesses, volumes, straight
edges, rigid sections); the engine solves for the smooth, energy-minimal lattice deformation that
meets them exactly, with exact sensitivities.

``import shapeparam`` is cheap: submodules and the plugin registry load on first use.

Examples
--------
>>> import shapeparam as sp
>>> foil = sp.airfoil.naca4("0012", n=101)
>>> model = sp.ShapeModel(foil, deformer=sp.Lattice.around(foil, shape=(8, 4)), energy="elastic")
>>> top = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"))
>>> le = model.add(sp.PilotPoint(foil.nearest((0.0, 0.0))))
>>> result = model.solve({top: 0.08})
>>> bool(abs(result.points[top.vertices[0], 1] - 0.08) < 1e-12)
True
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# public name -> "module:attribute" (loaded lazily, PEP 562)
_LAZY = {
    "ShapeParamError": "shapeparam.errors:ShapeParamError",
    "Geometry": "shapeparam.geometry:Geometry",
    "Deformer": "shapeparam.core.deformer:Deformer",
    "CompositeDeformer": "shapeparam.core.deformer:CompositeDeformer",
    "Energy": "shapeparam.core.energy:Energy",
    "ShapeParameter": "shapeparam.core.parameter:ShapeParameter",
    "Constraint": "shapeparam.core.parameter:Constraint",
    "ShapeModel": "shapeparam.core.model:ShapeModel",
    "Design": "shapeparam.core.design:Design",
    "SolveResult": "shapeparam.core.result:SolveResult",
    "Lattice": "shapeparam.lattice.lattice:Lattice",
    "CurvilinearLattice": "shapeparam.lattice.curvilinear:CurvilinearLattice",
    "NestedLattice": "shapeparam.lattice.nested:NestedLattice",
    "MultiBlockLattice": "shapeparam.lattice.multiblock:MultiBlockLattice",
    "PilotPoint": "shapeparam.constraints.linear:PilotPoint",
    "RelativePosition": "shapeparam.constraints.linear:RelativePosition",
    "FixedRegion": "shapeparam.constraints.linear:FixedRegion",
    "LinearConstraint": "shapeparam.constraints.linear:LinearConstraint",
    "Distance": "shapeparam.constraints.distance:Distance",
    "EnclosedArea": "shapeparam.constraints.area:EnclosedArea",
    "SurfaceArea": "shapeparam.constraints.surface_area:SurfaceArea",
    "EnclosedVolume": "shapeparam.constraints.volume:EnclosedVolume",
    "Angle": "shapeparam.constraints.angle:Angle",
    "Collinearity": "shapeparam.constraints.collinear:Collinearity",
    "Planarity": "shapeparam.constraints.planarity:Planarity",
    "get_registry": "shapeparam.registry:get_registry",
}
_SUBMODULES = {
    "airfoil",
    "benchmark",
    "errors",
    "executors",
    "flow",
    "geometry",
    "registry",
    "core",
    "lattice",
    "constraints",
    "io",
    "plotting",
    "wing",
    "case",
    "testing",
}

__all__ = sorted(_LAZY) + sorted(_SUBMODULES)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module, _, attr = _LAZY[name].partition(":")
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"shapeparam.{name}")
    raise AttributeError(f"module 'shapeparam' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__

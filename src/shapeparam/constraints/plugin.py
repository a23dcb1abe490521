"""Built-in plugin: the linear and the nonlinear shape parameters."""

from __future__ import annotations

from ..hookspecs import hookimpl
from ..registry import Registry

#: nonlinear parameters: registry name -> "module:Class" (imported on first use)
NONLINEAR = {
    "distance": "shapeparam.constraints.distance:Distance",
    "enclosed-area": "shapeparam.constraints.area:EnclosedArea",
    "surface-area": "shapeparam.constraints.surface_area:SurfaceArea",
    "volume": "shapeparam.constraints.volume:EnclosedVolume",
    "angle": "shapeparam.constraints.angle:Angle",
    "collinearity": "shapeparam.constraints.collinear:Collinearity",
    "planarity": "shapeparam.constraints.planarity:Planarity",
}

_DESCRIPTIONS = {
    "distance": "Distance |v_i - v_j| between two vertices.",
    "enclosed-area": "Area enclosed by a closed 2D polyline or a planar 3D loop.",
    "surface-area": "Surface area of a triangulation or of some of its faces.",
    "volume": "Volume enclosed by a closed oriented triangulation.",
    "angle": "Angle between two vertex-defined directions (radians).",
    "collinearity": "Offsets of a chain's interior vertices from its end line (0 = straight).",
    "planarity": "Distances of a vertex set from its plane (0 = planar).",
}


@hookimpl
def shapeparam_register_constraints(registry: Registry) -> None:
    """Register pilot point, relative position, fixed region, general linear, and the nonlinear
    distance, areas, volume, angle, collinearity and planarity parameters."""
    from . import linear

    for cls in (
        linear.PilotPoint,
        linear.RelativePosition,
        linear.FixedRegion,
        linear.LinearConstraint,
    ):
        registry.add_parameter(cls.kind, cls)
    for name, path in NONLINEAR.items():
        registry.add_parameter(name, path, description=_DESCRIPTIONS[name])

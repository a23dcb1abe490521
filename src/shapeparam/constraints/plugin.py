"""Built-in plugin: the linear shape parameters."""

from __future__ import annotations

from ..hookspecs import hookimpl
from ..registry import Registry


@hookimpl
def shapeparam_register_constraints(registry: Registry) -> None:
    """Register pilot point, relative position, fixed region and general linear parameters."""
    from . import linear

    for cls in (linear.PilotPoint, linear.RelativePosition, linear.FixedRegion,
                linear.LinearConstraint):
        registry.add_constraint(cls.kind, cls)

"""shapeparam plugin hooks: register the leading-edge radius.

The entry point in ``pyproject.toml`` points here::

    [project.entry-points.shapeparam]
    example-constraints = "shapeparam_example_constraints.plugin"
"""

from __future__ import annotations

from shapeparam.hookspecs import hookimpl


@hookimpl
def shapeparam_register_constraints(registry) -> None:
    """Register :class:`~shapeparam_example_constraints.radius.LeadingEdgeRadius`."""
    registry.add_parameter(
        "leading-edge-radius",
        "shapeparam_example_constraints.radius:LeadingEdgeRadius",
        description="radius of the circle through the leading-edge vertex and its neighbours",
    )

"""Built-in plugin: the ``shapeparam studio`` command (registered through the command hook)."""

from __future__ import annotations

from ..hookspecs import hookimpl
from ..registry import Registry


@hookimpl
def shapeparam_register_commands(registry: Registry) -> None:
    """Register ``shapeparam studio`` (imported only when run)."""
    registry.add_command(
        "studio",
        "shapeparam.studio.cli:studio",
        help="Build a parameterization interactively in the browser.",
    )

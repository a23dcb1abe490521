"""Hook specifications: how a plugin adds deformers, energies and shape parameters.

A plugin is any module (or object) with functions marked ``@shapeparam.hookspecs.hookimpl``.  It
is found through the entry-point group ``shapeparam``::

    # the plugin's pyproject.toml
    [project.entry-points.shapeparam]
    rbf = "shapeparam_rbf.plugin"

Each hook receives the :class:`~shapeparam.registry.Registry` and calls its public ``add_*``
methods; a plugin never touches private state.  Hooks are called once, when the registry is
first built (lazily, on first use — importing shapeparam does no plugin work).

Examples
--------
>>> from shapeparam.hookspecs import hookimpl
>>> class MyPlugin:
...     @hookimpl
...     def shapeparam_register_constraints(self, registry):
...         registry.add_constraint("my-thing", object)  # doctest: +SKIP
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:  # pragma: no cover
    from .registry import Registry

__all__ = ["PROJECT", "hookimpl", "hookspec", "ShapeparamHookSpecs"]

#: The pluggy project name and the entry-point group.
PROJECT = "shapeparam"

hookspec = pluggy.HookspecMarker(PROJECT)
#: Decorator for plugin hook implementations.
hookimpl = pluggy.HookimplMarker(PROJECT)


class ShapeparamHookSpecs:
    """The hooks a shapeparam plugin may implement (all optional)."""

    @hookspec
    def shapeparam_register_deformers(self, registry: Registry) -> None:
        """Register deformation backends.

        Parameters
        ----------
        registry : Registry
            Call ``registry.add_deformer(name, cls_or_import_path, description=...)`` once per
            backend.  ``cls`` must be a concrete subclass of
            :class:`shapeparam.core.deformer.Deformer`; an import path ``"pkg.mod:Class"`` is
            loaded on first use, so a missing heavy dependency only marks the backend
            unavailable.

        Returns
        -------
        None
            All implementations are called; return values are ignored.
        """

    @hookspec
    def shapeparam_register_energies(self, registry: Registry) -> None:
        """Register deformation energies (``registry.add_energy(name, cls, ...)``).

        ``cls`` must be a concrete subclass of :class:`shapeparam.core.energy.Energy`.
        """

    @hookspec
    def shapeparam_register_constraints(self, registry: Registry) -> None:
        """Register shape parameters (``registry.add_constraint(name, cls, ...)``).

        ``cls`` must be a concrete subclass of
        :class:`shapeparam.core.parameter.ShapeParameter`.
        """

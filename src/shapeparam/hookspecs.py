"""Hook specifications: how a plugin adds deformers, energies, shape parameters, flow solvers,
commands and benchmark configurations.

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
...         registry.add_parameter("my-thing", object)  # doctest: +SKIP
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:  # pragma: no cover
    from .registry import Registry

__all__ = ["PROJECT", "ShapeparamHookSpecs", "hookimpl", "hookspec"]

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
        """Register shape parameters (``registry.add_parameter(name, cls, ...)``).

        ``cls`` must be a concrete subclass of
        :class:`shapeparam.core.parameter.ShapeParameter`.
        """

    @hookspec
    def shapeparam_register_flow_solvers(self, registry: Registry) -> None:
        """Register flow solvers (``registry.add_flow_solver(name, cls, ...)``).

        ``cls`` must be a concrete subclass of :class:`shapeparam.flow.FlowSolver` (or an import
        path ``"pkg.mod:Class"``, loaded on first use).  A solver whose executable is missing
        still registers; :meth:`~shapeparam.flow.FlowSolver.unavailable_reason` says why it
        cannot run.
        """

    @hookspec
    def shapeparam_register_commands(self, registry: Registry) -> None:
        """Register command-line commands (``registry.add_command(name, target, ...)``).

        ``target`` is an import path ``"pkg.mod:attr"`` of a :class:`click.Command`, imported only
        when the command runs (so ``shapeparam --help`` stays fast and a broken plugin cannot
        break other commands).  ``group="demo"`` adds a ``shapeparam demo NAME`` demonstration;
        ``group=None`` a top-level command.  ``shapeparam --help`` lists each plugin command with
        the distribution that added it.
        """

    @hookspec
    def shapeparam_register_benchmarks(self, registry: Registry) -> None:
        """Register benchmark configurations of a backend (``registry.add_benchmark(...)``).

        Each call names a deformer, an energy and ``for_geometry`` options per benchmark problem
        (``"airfoil"``, ``"wing"``, ``"large"`` of :mod:`shapeparam.benchmark.problems`);
        ``shapeparam bench`` and ``benchmarks/bench_backends.py`` run every configuration whose
        deformer is available, so the harness names no backend.  A deformer with no registered
        configuration runs with its defaults and the least-squares energy.
        """

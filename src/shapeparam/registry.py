"""The plugin registry: deformers, energies, shape parameters, flow solvers, commands and
benchmark configurations by name.

The registry is built lazily by :func:`get_registry` on first use: the built-in plugins (listed in
:data:`DEFAULT_PLUGINS`, registered through the very same hooks as outside plugins) and every
entry point of the group ``shapeparam`` are loaded, and their hooks called with the
:class:`Registry`.  Tests build a fresh one with :func:`build_registry`.

Environment
-----------
``SHAPEPARAM_DISABLE_PLUGINS``
    Comma-separated entry-point or distribution names to skip.
``SHAPEPARAM_DISABLE_PLUGIN_AUTOLOAD``
    If set (to anything but ``""``/``"0"``), no entry points are loaded, only built-ins.
"""

from __future__ import annotations

import importlib
import inspect
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any

import pluggy

from .errors import PluginError, UnknownNameError
from .hookspecs import PROJECT, ShapeparamHookSpecs

__all__ = [
    "COMMAND_GROUPS",
    "DEFAULT_PLUGINS",
    "HOOKS",
    "Entry",
    "Registry",
    "build_registry",
    "get_registry",
    "reset_registry",
]

#: Built-in plugin modules, registered exactly like outside plugins.
DEFAULT_PLUGINS: tuple[str, ...] = (
    "shapeparam.core.plugin",
    "shapeparam.lattice.plugin",
    "shapeparam.constraints.plugin",
    "shapeparam.cli.plugin",
    "shapeparam.studio.plugin",
)

_KINDS = ("deformer", "energy", "parameter", "flow_solver", "command", "benchmark")

#: kinds renamed for one name per concept: old name -> new name (the old one warns)
_OLD_KINDS = {"constraint": "parameter"}


def _kind(kind: str) -> str:
    """``kind``, with a deprecated old name mapped to the current one (and a warning)."""
    if kind in _OLD_KINDS:
        import warnings

        warnings.warn(
            f"registry kind {kind!r} is deprecated and will be removed in the next release; "
            f"use {_OLD_KINDS[kind]!r} (shape parameters)",
            DeprecationWarning,
            stacklevel=3,
        )
        return _OLD_KINDS[kind]
    return kind


#: Groups a command may be registered in (``None``: top level; ``"demo"``: ``shapeparam demo``).
COMMAND_GROUPS: tuple[str | None, ...] = (None, "demo")

#: The hooks called by :func:`build_registry`, in this order.
HOOKS: tuple[str, ...] = (
    "shapeparam_register_deformers",
    "shapeparam_register_energies",
    "shapeparam_register_constraints",
    "shapeparam_register_flow_solvers",
    "shapeparam_register_commands",
    "shapeparam_register_benchmarks",
)


def _base_class(kind: str) -> type:
    if kind == "deformer":
        from .core.deformer import Deformer

        return Deformer
    if kind == "energy":
        from .core.energy import Energy

        return Energy
    if kind == "flow_solver":
        from .flow import FlowSolver

        return FlowSolver
    if kind == "command":
        import click

        return click.Command
    if kind == "benchmark":
        from .benchmark.config import BenchmarkConfig

        return BenchmarkConfig
    from .core.parameter import ShapeParameter

    return ShapeParameter


@dataclass
class Entry:
    """One registered name.

    Attributes
    ----------
    kind : {"deformer", "energy", "parameter", "flow_solver", "command", "benchmark"}
    name : str
        The name users select it by (for a command in a group: ``"demo airfoil-opt"``).
    target : type or str
        The class, or an import path ``"module:attr"`` loaded on first use.
    plugin : str
        Name of the plugin that registered it.
    distribution : str or None
        Distribution (package) that provides the plugin, with ``version``.
    description : str
        One line for listings.
    """

    kind: str
    name: str
    target: Any
    plugin: str
    distribution: str | None = None
    version: str | None = None
    description: str = ""
    error: BaseException | None = field(default=None, repr=False)
    group: str | None = None

    @property
    def command_name(self) -> str:
        """For a command: its name inside its group (``"airfoil-opt"``); else :attr:`name`."""
        return self.name.split(" ", 1)[1] if self.group else self.name

    @property
    def source(self) -> str:
        """Human-readable origin: distribution and version, or the plugin name."""
        if self.distribution:
            return f"{self.distribution} {self.version or ''}".strip() + f" (plugin {self.plugin})"
        return f"plugin {self.plugin}"

    @property
    def available(self) -> bool:
        """Whether the target loads (imports) and passes validation."""
        try:
            self.load()
        except Exception:  # noqa: BLE001 - any failure makes it unavailable
            return False
        return True

    def load(self) -> type:
        """The registered class, importing it on first use.

        Raises
        ------
        PluginError
            The import failed (the original exception is chained) or the class is invalid.
        """
        if self.error is not None:
            reason = (
                self.error
                if isinstance(self.error, PluginError)
                else f"{type(self.error).__name__}: {self.error}"
            )
            raise PluginError(
                f"{self.kind} {self.name!r} from {self.source} is unavailable: {reason}"
            ) from self.error
        if isinstance(self.target, str):
            module, _, attr = self.target.partition(":")
            try:
                obj = getattr(importlib.import_module(module), attr)
            except Exception as exc:
                self.error = exc
                raise PluginError(
                    f"{self.kind} {self.name!r} from {self.source} is unavailable: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
            try:
                _validate_class(self.kind, self.name, obj, self.source)
            except PluginError as exc:
                self.error = exc
                raise
            self.target = obj
        return self.target


def _validate_class(kind: str, name: str, obj: Any, source: str) -> None:
    base = _base_class(kind)
    if kind == "command":
        if not isinstance(obj, base):
            raise PluginError(
                f"{source} registered command {name!r} as {obj!r}, which is not a click.Command"
            )
        return
    if kind == "benchmark":
        if not isinstance(obj, base):
            raise PluginError(
                f"{source} registered benchmark {name!r} as {obj!r}, which is not a "
                "shapeparam.benchmark.BenchmarkConfig"
            )
        return
    if not (inspect.isclass(obj) and issubclass(obj, base)):
        raise PluginError(
            f"{source} registered {kind} {name!r} as {obj!r}, which is not a subclass of "
            f"{base.__module__}.{base.__qualname__}"
        )
    if inspect.isabstract(obj):
        missing = sorted(getattr(obj, "__abstractmethods__", ()))
        raise PluginError(
            f"{source} registered {kind} {name!r} as {obj.__qualname__}, which leaves abstract "
            f"methods unimplemented: {', '.join(missing)}"
        )


class Registry:
    """Names of deformers, energies, shape parameters, flow solvers, commands and benchmark
    configurations, filled by plugin hooks.

    Plugins call :meth:`add_deformer`, :meth:`add_energy`, :meth:`add_parameter`,
    :meth:`add_flow_solver`, :meth:`add_command` and :meth:`add_benchmark`; users call
    :meth:`deformer`, :meth:`energy`, :meth:`parameter`, :meth:`flow_solver` (the class),
    :meth:`commands`, :meth:`benchmarks`, :meth:`entries` and :meth:`available`.
    """

    def __init__(self) -> None:
        self._entries: dict[str, dict[str, Entry]] = {k: {} for k in _KINDS}
        self._current: tuple[str, str | None, str | None] = ("<direct>", None, None)
        self.failed_plugins: dict[str, BaseException] = {}

    # ------------------------------------------------------------------ plugin side
    def add_deformer(self, name: str, cls: type | str, *, description: str = "") -> None:
        """Register a deformer class (or ``"module:Class"``) under ``name``."""
        self._add("deformer", name, cls, description)

    def add_energy(self, name: str, cls: type | str, *, description: str = "") -> None:
        """Register an energy class (or ``"module:Class"``) under ``name``."""
        self._add("energy", name, cls, description)

    def add_parameter(self, name: str, cls: type | str, *, description: str = "") -> None:
        """Register a shape-parameter class (or ``"module:Class"``) under ``name``."""
        self._add("parameter", name, cls, description)

    def add_constraint(self, name: str, cls: type | str, *, description: str = "") -> None:
        """Deprecated name of :meth:`add_parameter`."""
        _warn_renamed("add_constraint", "add_parameter")
        self._add("parameter", name, cls, description)

    def add_flow_solver(self, name: str, cls: type | str, *, description: str = "") -> None:
        """Register a flow solver class (or ``"module:Class"``) under ``name``.

        The class must subclass :class:`shapeparam.flow.FlowSolver`.
        """
        self._add("flow_solver", name, cls, description)

    def add_command(
        self, name: str, target: str, *, help: str = "", group: str | None = None
    ) -> None:
        """Register a command-line command.

        Parameters
        ----------
        name : str
            The command's name (``"airfoil-opt"``), unique within its group.
        target : str
            Import path ``"package.module:attr"`` of a :class:`click.Command`, imported only
            when the command is run or its help is shown.
        help : str
            One line for ``shapeparam --help`` (the command is not imported to list it).
        group : {None, "demo"}
            ``None`` for a top-level command, ``"demo"`` for ``shapeparam demo NAME``.
        """
        if group not in COMMAND_GROUPS:
            plugin, dist, version = self._current
            source = Entry("command", str(name), target, plugin, dist, version).source
            raise PluginError(
                f"{source} registered command {name!r} in unknown group {group!r}; "
                f"choose from {COMMAND_GROUPS}"
            )
        if not isinstance(target, str):
            plugin, dist, version = self._current
            source = Entry("command", str(name), target, plugin, dist, version).source
            raise PluginError(
                f"{source} registered command {name!r} as {target!r}; commands are registered "
                "by import path 'package.module:attr' so that listing them imports nothing"
            )
        key = f"{group} {name}" if group else name
        self._add("command", key, target, help, group=group)

    def add_benchmark(
        self,
        label: str,
        *,
        deformer: str,
        energy: str,
        options: dict[str, dict[str, Any]] | None = None,
        problems: tuple[str, ...] | None = None,
        model_options: dict[str, Any] | None = None,
        description: str = "",
    ) -> None:
        """Register a benchmark configuration of a backend for ``shapeparam bench``.

        Parameters
        ----------
        label : str
            Row label, unique (``"rbf-bending"``).
        deformer, energy : str
            Registry names; the configuration runs only where ``deformer`` is available.
        options : dict of problem name to dict, optional
            ``for_geometry`` options per benchmark problem (``"airfoil"``, ``"wing"``,
            ``"large"``); a missing problem uses the backend's defaults.
        problems : tuple of str, optional
            Restrict to these problems.
        model_options : dict, optional
            Extra :class:`~shapeparam.core.model.ShapeModel` keywords (``tol``, ``max_iter``).
        description : str
            One line for listings (default: ``"<deformer> + <energy>"``).
        """
        from .benchmark.config import BenchmarkConfig

        cfg = BenchmarkConfig(
            str(label),
            str(deformer),
            str(energy),
            dict(options or {}),
            None if problems is None else tuple(problems),
            dict(model_options or {}),
        )
        self._add("benchmark", label, cfg, description or f"{deformer} + {energy}")

    def benchmarks(self) -> list[Entry]:
        """The benchmark entries, sorted by label (``entry.load()`` is the configuration)."""
        return self.entries("benchmark")

    def commands(self, group: str | None = None) -> list[Entry]:
        """The command entries of one group (``None``: top level), sorted by name."""
        return [e for e in self.entries("command") if e.group == group]

    def _add(
        self, kind: str, name: str, target: Any, description: str, *, group: str | None = None
    ) -> None:
        plugin, dist, version = self._current
        entry = Entry(kind, str(name), target, plugin, dist, version, description, group=group)
        if not isinstance(name, str) or not name or (kind != "command" and " " in name):
            raise PluginError(f"{entry.source} registered a {kind} with an invalid name {name!r}")
        if not isinstance(target, str):
            _validate_class(kind, name, target, entry.source)
        elif ":" not in target:
            raise PluginError(
                f"{entry.source} registered {kind} {name!r} as {target!r}; "
                "an import path must look like 'package.module:Class'"
            )
        old = self._entries[kind].get(name)
        if old is not None:
            raise PluginError(
                f"{kind} {name!r} is registered twice: by {old.source} and by {entry.source}"
            )
        if not description and not isinstance(target, str) and inspect.isclass(target):
            doc = inspect.getdoc(target) or ""
            entry.description = doc.splitlines()[0] if doc else ""
        self._entries[kind][name] = entry

    # ------------------------------------------------------------------ user side
    def entries(self, kind: str | None = None) -> list[Entry]:
        """All entries (available or not), sorted by kind then name."""
        kinds = _KINDS if kind is None else (_kind(kind),)
        return [self._entries[k][n] for k in kinds for n in sorted(self._entries[k])]

    def available(self, kind: str | None = None) -> list[str]:
        """Names whose class loads, for one kind (``"deformer"`` ...) or all kinds."""
        return [e.name for e in self.entries(kind) if e.available]

    def get(self, kind: str, name: str) -> Entry:
        """The entry registered as ``name``; :class:`UnknownNameError` lists the choices."""
        kind = _kind(kind)
        if kind not in _KINDS:
            raise UnknownNameError(f"unknown registry kind {kind!r}; choose from {_KINDS}")
        try:
            return self._entries[kind][name]
        except KeyError:
            choices = ", ".join(sorted(self._entries[kind])) or "none installed"
            raise UnknownNameError(f"unknown {kind} {name!r}; available: {choices}") from None

    def deformer(self, name: str) -> type:
        """The deformer class registered as ``name``."""
        return self.get("deformer", name).load()

    def energy(self, name: str) -> type:
        """The energy class registered as ``name``."""
        return self.get("energy", name).load()

    def parameter(self, name: str) -> type:
        """The shape-parameter class registered as ``name``."""
        return self.get("parameter", name).load()

    def constraint(self, name: str) -> type:
        """Deprecated name of :meth:`parameter`."""
        _warn_renamed("constraint", "parameter")
        return self.get("parameter", name).load()

    def flow_solver(self, name: str) -> type:
        """The flow-solver class registered as ``name``."""
        return self.get("flow_solver", name).load()


def _warn_renamed(old: str, new: str) -> None:
    import warnings

    warnings.warn(
        f"Registry.{old} is deprecated and will be removed in the next release; use Registry.{new}",
        DeprecationWarning,
        stacklevel=3,
    )


def _disabled() -> set[str]:
    raw = os.environ.get("SHAPEPARAM_DISABLE_PLUGINS", "")
    return {s.strip() for s in raw.split(",") if s.strip()}


def _load_entry_points(
    pm: pluggy.PluginManager, registry: Registry, origins: dict[str, tuple[str, str]]
) -> None:
    disabled = _disabled()
    for ep in metadata.entry_points(group=PROJECT):
        dist = getattr(ep, "dist", None)
        dist_name = dist.metadata["name"] if dist is not None else None
        if ep.name in disabled or (dist_name and dist_name in disabled):
            continue
        if pm.has_plugin(ep.name) or pm.is_blocked(ep.name):
            continue
        try:
            plugin = ep.load()
        except Exception as exc:  # noqa: BLE001 - a broken plugin must not break shapeparam
            registry.failed_plugins[ep.name] = exc
            continue
        pm.register(plugin, name=ep.name)
        if dist is not None:
            origins[ep.name] = (dist_name, dist.version)


def build_registry(
    plugins: Iterable[Any] = (),
    *,
    builtins: bool = True,
    entry_points: bool | None = None,
) -> Registry:
    """Build a fresh registry.

    Parameters
    ----------
    plugins : iterable
        Extra plugin objects or modules to register (tests use this).
    builtins : bool
        Register :data:`DEFAULT_PLUGINS`.
    entry_points : bool, optional
        Load the ``shapeparam`` entry-point group; default: unless
        ``SHAPEPARAM_DISABLE_PLUGIN_AUTOLOAD`` is set.

    Returns
    -------
    Registry

    Raises
    ------
    PluginError
        A plugin registered something invalid or a duplicate name, or implements a hook that
        does not exist (pluggy ``check_pending``).
    """
    pm = pluggy.PluginManager(PROJECT)
    pm.add_hookspecs(ShapeparamHookSpecs)
    registry = Registry()
    origins: dict[str, tuple[str, str]] = {}  # plugin name -> (distribution, version)
    if builtins:
        from . import __version__

        for modname in DEFAULT_PLUGINS:
            pm.register(importlib.import_module(modname), name=modname)
            origins[modname] = ("shapeparam", __version__)
    for i, plugin in enumerate(plugins):
        name = getattr(plugin, "__name__", None) or f"{type(plugin).__name__}-{i}"
        pm.register(plugin, name=name)
    if entry_points is None:
        entry_points = os.environ.get("SHAPEPARAM_DISABLE_PLUGIN_AUTOLOAD", "") in ("", "0")
    if entry_points:
        _load_entry_points(pm, registry, origins)
    try:
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        raise PluginError(f"invalid shapeparam plugin: {exc}") from exc
    for hook_name in HOOKS:
        caller = getattr(pm.hook, hook_name)
        for impl in caller.get_hookimpls():  # registration order
            dist, version = origins.get(impl.plugin_name, (None, None))
            registry._current = (impl.plugin_name, dist, version)  # noqa: SLF001
            try:
                impl.function(registry=registry)
            except PluginError:
                raise
            except Exception as exc:
                raise PluginError(
                    f"plugin {impl.plugin_name} failed in {hook_name}: {type(exc).__name__}: {exc}"
                ) from exc
            finally:
                registry._current = ("<direct>", None, None)  # noqa: SLF001
    return registry


_REGISTRY: Registry | None = None


def get_registry() -> Registry:
    """The process-wide registry, built on first call."""
    global _REGISTRY
    if _REGISTRY is None:
        _REGISTRY = build_registry()
    return _REGISTRY


def reset_registry() -> None:
    """Forget the process-wide registry (the next :func:`get_registry` rebuilds it)."""
    global _REGISTRY
    _REGISTRY = None

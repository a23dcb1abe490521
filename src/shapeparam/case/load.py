"""Reading a parameterization file into a :class:`~shapeparam.case.case.Case`.

The file layout (TOML)::

    version = 1                       # optional; the format version
    name = "naca0012"                 # optional
    description = "..."               # optional
    geometry = "naca0012.dat"         # required; relative to this file

    [deformer]                        # see shapeparam.case.components
    name = "lattice"
    shape = [18, 7]

    [energy]
    name = "elastic"

    [solver]                          # optional
    method = "auto"

    [[parameter]]                     # see shapeparam.case.parameters
    name = "le"
    kind = "pilot-point"
    at = [0.0, 0.0]

Every problem is reported as :class:`~shapeparam.errors.FileFormatError` naming the file, the
line and the key, with the valid choices where there are some.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..core.model import ShapeModel
from ..errors import FileFormatError, ShapeParamError
from ..geometry import Geometry
from ._fields import Node, Source
from .case import Case
from .components import build_deformer, build_energy, read_solver
from .parameters import ROLES, build_entry, check_name

__all__ = ["FORMAT_VERSION", "TOP_KEYS", "Progress", "load_case"]

FORMAT_VERSION = 1
TOP_KEYS = (
    "version",
    "name",
    "description",
    "geometry",
    "deformer",
    "energy",
    "solver",
    "parameter",
)

#: ``progress(stage, done, total)``: called as loading advances (the CLI draws a bar with it)
Progress = Callable[[str, int, int], None]


def _quiet(stage: str, done: int, total: int) -> None:
    """The default progress callback: nothing (the library never prints)."""


def _read_geometry(root: Node, base: Path) -> tuple[Geometry, Path]:
    from ..io import read_geometry

    rel = root.string("geometry")
    path = base / rel
    try:
        return read_geometry(path), path
    except ShapeParamError as exc:
        raise root.error("geometry", str(exc)) from None


def _target(node: Node) -> Any:
    """``None`` for "keep", else a number or a list of numbers."""
    value = node.raw("target", "keep")
    if value == "keep":
        return None
    if isinstance(value, list):
        return node.numbers("target")
    if isinstance(value, str):
        raise node.error("target", f'must be "keep" or a number, got {value!r}')
    return node.number("target")


def _interval(node: Node, key: str, value: Any, where: str) -> tuple[float, float]:
    ok = (
        isinstance(value, list)
        and len(value) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    )
    if not ok:
        raise node.error(
            key, f"{where} must be [low, high] (use -inf/inf for no bound), got {value!r}"
        )
    lo, hi = float(value[0]), float(value[1])
    if np.isnan(lo) or np.isnan(hi) or lo > hi:
        raise node.error(key, f"{where}: [{lo}, {hi}] is not an interval")
    return lo, hi


def _bounds(node: Node, name: str, components: list[str]) -> dict[str, tuple[float, float]]:
    """Bounds by quantity label: ``[low, high]`` for all components or a table by component."""
    if "bounds" not in node:
        return {}
    value = node.raw("bounds")
    out: dict[str, tuple[float, float]] = {}
    if isinstance(value, dict):
        table = node.table("bounds")
        table.check_keys(components)
        for comp, interval in table.data.items():
            out[f"{name}.{comp}"] = _interval(node, "bounds", interval, f"bounds of `{comp}`")
        return out
    lo_hi = _interval(node, "bounds", value, "`bounds`")
    return {f"{name}.{c}": lo_hi for c in components}


def _check_in_bounds(
    node: Node, bounds: dict[str, tuple[float, float]], values: dict[str, float]
) -> None:
    key = "target" if "target" in node else "bounds"
    for label, (lo, hi) in bounds.items():
        v = values[label]
        if not lo <= v <= hi:
            raise node.error(key, f"`{label}` = {v!r} lies outside its bounds [{lo}, {hi}]")


def _group_target(node: Node, group: Any) -> dict[str, float]:
    value = node.raw("target", "keep")
    if value == "keep":
        return {}
    if not isinstance(value, dict):
        raise node.error(
            "target",
            'a section group\'s target is "keep" or a table of inputs '
            f"like {{ ry = 0.05 }} ({', '.join(group.keys)}), got {value!r}",
        )
    table = node.table("target")
    table.check_keys(group.keys)
    return {f"{group.name}.{k}": table.number(k) for k in table}


def _parameters(
    root: Node, case: Case, registry: Any, progress: Progress, done: int, total: int
) -> None:
    value = root.raw("parameter", [])
    if isinstance(value, dict):
        raise root.error(
            "parameter",
            "write each parameter as a [[parameter]] table (double brackets: an array of tables)",
        )
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise root.error("parameter", "must be an array of [[parameter]] tables")
    model = case.model
    geometry = model.geometry
    for i in range(len(value)):
        progress("adding parameters", done + i, total)
        node = root.entry("parameter", i, label=f"[[parameter]] {i + 1}")
        name = check_name(node)
        node.label = f"parameter {name!r}"
        if name in model.names:
            raise node.error("name", f"a parameter named {name!r} is already defined")
        entry = build_entry(node, geometry, registry, name)
        role = node.string("role", "constraint", choices=ROLES)
        if entry.group is not None:
            group = entry.group
            inputs = _group_target(node, group)
            bounds = {}
            if "bounds" in node:
                table = node.table("bounds")
                if not isinstance(node.raw("bounds"), dict):
                    raise node.error("bounds", "a section group's bounds are a table by input")
                table.check_keys(group.keys)
                bounds = {
                    f"{name}.{k}": _interval(node, "bounds", v, f"bounds of `{k}`")
                    for k, v in table.data.items()
                }
            x = group.initial()
            for label, v in inputs.items():
                x[group.inputs.index(label)] = v
            _add(node, model, entry.parameter, name, group.evaluate(x))
            try:
                case.design.add(group)
                case.design.set(inputs)
            except ShapeParamError as exc:
                raise node.blame(exc) from None
            case.groups[name] = group
            values = dict(zip(group.inputs, x.tolist()))
        else:
            _add(node, model, entry.parameter, name, _target(node))
            labels = entry.parameter.labels()
            bounds = _bounds(node, name, labels)
            values = {f"{name}.{c}": float(v) for c, v in zip(labels, model.targets[name])}
        if bounds and role != "design-variable":
            raise node.error(
                "bounds",
                'only design variables have bounds; set role = "design-variable" or remove them',
            )
        _check_in_bounds(node, bounds, values)
        case.roles[name] = role
        case.bounds.update(bounds)
        case.specs[name] = (id(entry.parameter), entry.spec)
        # the table as written (selectors, not vertices), for single parameters and groups alike
        written = {
            k: v for k, v in node.data.items() if k not in ("name", "target", "role", "bounds")
        }
        case.selectors[name] = (id(entry.parameter), written)


def _add(node: Node, model: ShapeModel, parameter: Any, name: str, target: Any) -> None:
    try:
        model.add(parameter, name=name, target=target)
    except ShapeParamError as exc:
        raise node.blame(exc) from None


def load_case(
    path: str | os.PathLike[str], *, registry: Any = None, progress: Progress | None = None
) -> Case:
    """Read a parameterization file.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file.  Relative file names in it are relative to its directory.
    registry : Registry, optional
        Where deformer, energy and parameter kinds are looked up; default the process-wide
        registry (built-ins and installed plugins).
    progress : callable, optional
        ``progress(stage, done, total)`` called as loading advances (the library never prints;
        the CLI shows a progress bar with it).

    Returns
    -------
    Case
        The model with its parameters at their targets (not solved yet), roles, bounds,
        section groups and source files.

    Raises
    ------
    FileFormatError
        Anything wrong in the file — syntax, an unknown key or name (with suggestions), a bad
        value, a selection that finds nothing, a target outside its bounds — naming the file,
        the line and the key; or an unreadable geometry file.

    Examples
    --------
    >>> import pathlib
    >>> case = load_case(pathlib.Path("examples/cases/naca0012.toml"))  # doctest: +SKIP
    >>> [q.label for q in case.design_variables()]  # doctest: +SKIP
    ['top.y', 'bottom.y', 't30.dy']
    """
    from ..registry import get_registry

    report = progress or _quiet
    registry = registry or get_registry()
    src = Source.read(path)
    root = src.root()
    root.check_keys(TOP_KEYS)
    version = root.integer("version", FORMAT_VERSION)
    if version != FORMAT_VERSION:
        raise root.error(
            "version",
            f"format version {version} is not supported (this "
            f"shapeparam reads version {FORMAT_VERSION})",
        )
    base = src.path.parent
    entries = root.raw("parameter", [])
    total = 3 + (len(entries) if isinstance(entries, list) else 0)
    report("reading the geometry", 0, total)
    geometry, geometry_path = _read_geometry(root, base)
    report("building the deformer", 1, total)
    deformer, files = build_deformer(root, geometry, registry, base)
    energy = build_energy(root, registry)
    options = read_solver(root)
    report("embedding the surface", 2, total)
    try:
        model = ShapeModel(geometry, deformer, energy, registry=registry, **options)
    except FileFormatError:
        raise
    except ShapeParamError as exc:
        raise root.error("deformer", f"{exc}") from None
    case = Case(
        model=model,
        path=src.path,
        geometry_path=geometry_path,
        files=files,
        name=root.string("name", ""),
        description=root.string("description", ""),
        baseline=geometry,
    )
    if _has_groups(entries):
        from ..core.design import Design

        case.design = Design(model)
    _parameters(root, case, registry, report, 3, total)
    report("ready", total, total)
    return case


def _has_groups(entries: Any) -> bool:
    return isinstance(entries, list) and any(
        isinstance(e, dict) and e.get("kind") == "section-group" for e in entries
    )

"""The ``[deformer]``, ``[energy]`` and ``[solver]`` tables of a parameterization file.

``[deformer]``
    ``name`` (default ``"lattice"``), then the deformer's options.  For the lattice:

    ========== ============================================================================
    ``shape``  control points per axis: ``[18, 7]``, ``"18x7"`` or one integer (default 4)
    ``padding`` margin around the geometry, a fraction of its largest extent (default 0.1)
    ``box``    an explicit box instead: ``{ origin = [...], lengths = [...] }``
    ``rotation`` the box axes as the columns of a ``d x d`` orthonormal matrix
    ``convention`` ``"clamped"`` (default) or ``"blender"``
    ``outside`` ``"error"``, ``"ignore"`` or ``"extrapolate"`` (points outside the box)
    ``file``   a pyGeo Plot3D FFD file to reuse (relative to the case file), with ``block``
    ========== ============================================================================

    Every backend is read the same way: the keys other than ``name`` are the options of its
    ``for_geometry`` (checked against its declared ``option_names`` and ``option_choices``;
    its ``path_options`` are relative to the case file), and a saved case writes back what the
    deformer's :meth:`~shapeparam.core.deformer.Deformer.get_options` says.  Several
    ``[[deformer]]`` tables make a :class:`~shapeparam.core.deformer.CompositeDeformer` (a global
    lattice plus a local one, paper Fig. 1b).  ``deformer = "lattice"`` is short for a table with
    only a name.
``[energy]``
    ``name`` (default ``"least-squares"``) and the energy's constructor options, e.g.
    ``poisson_ratio = 0.3`` for ``"elastic"``; ``energy = "elastic"`` is the short form.
``[solver]``
    ``method`` (``"auto"``, ``"dense"``, ``"sparse"``), ``tol``, ``max_iter``.

Each builder has an ``encode_*`` counterpart that writes the table back for :func:`save_case`.
"""

from __future__ import annotations

import inspect
from pathlib import Path as FilePath
from typing import Any

from ..core.deformer import CompositeDeformer, Deformer
from ..core.energy import Energy
from ..errors import FileFormatError, InputError, PluginError, ShapeParamError, UnknownNameError
from ..geometry import Geometry
from ._emit import plain
from ._fields import Node, suggest

__all__ = [
    "SOLVER_METHODS",
    "build_deformer",
    "build_energy",
    "encode_deformer",
    "encode_energy",
    "encode_solver",
    "read_solver",
]

SOLVER_METHODS = ("auto", "dense", "sparse")


def _registry_names(registry: Any, kind: str) -> list[str]:
    return [e.name for e in registry.entries(kind)]


def _lookup(node: Node, registry: Any, kind: str, name: str) -> type:
    try:
        return registry.get(kind, name).load()
    except UnknownNameError:
        raise node.error(
            "name", f"unknown {kind} {name!r}" + suggest(name, _registry_names(registry, kind))
        ) from None
    except PluginError as exc:
        raise node.error("name", str(exc)) from None


def _as_node(parent: Node, key: str, value: Any, index: int | None = None) -> Node:
    """The table at ``parent[key]`` (or its entry ``index``); a bare string is its name."""
    label = f"[{key}]" if index is None else f"[[{key}]] {index + 1}"
    path = parent.path + ((key,) if index is None else (key, index))
    if isinstance(value, str):
        return Node(parent.source, path, {"name": value}, label=label)
    if not isinstance(value, dict):
        raise parent.error(key, f"must be a table or a name, got {value!r}")
    return Node(parent.source, path, dict(value), label=label)


# ---------------------------------------------------------------------------------- deformer
def _one_deformer(
    node: Node, geometry: Geometry, registry: Any, base: FilePath
) -> tuple[Deformer, list]:
    """One ``[deformer]`` table: the same path for every backend.

    The keys are checked against the backend's declared ``option_names`` and
    ``option_choices`` (with suggestions), its ``path_options`` are resolved relative to the
    case file, and the rest is handed to ``for_geometry``; a library error is reported at the
    key it names.
    """
    name = node.string("name", "lattice")
    cls = _lookup(node, registry, "deformer", name)
    if cls.option_names is not None:
        node.check_keys(["name", *cls.option_names])
    for key, choices in cls.option_choices.items():
        node.string(key, None, choices=choices)
    options = {k: v for k, v in node.data.items() if k != "name"}
    files = []
    for key in cls.path_options:
        if key in options:
            options[key] = base / node.string(key)
            files.append(options[key])
    try:
        return cls.for_geometry(geometry, **options), files
    except TypeError as exc:
        raise node.error(None, f"bad options for deformer {name!r}: {exc}") from None
    except FileFormatError as exc:
        key = next((k for k in cls.path_options if k in options), None)
        raise node.error(key, str(exc)) from None
    except ShapeParamError as exc:
        raise node.blame(exc) from None


def build_deformer(
    root: Node, geometry: Geometry, registry: Any, base: FilePath
) -> tuple[Deformer, list[FilePath]]:
    """The deformer of a case file, and the extra files it read.

    Parameters
    ----------
    root : Node
        The document.
    geometry : Geometry
        The baseline the deformer is built around.
    registry : Registry
    base : pathlib.Path
        Directory that relative file names are relative to.
    """
    value = root.raw("deformer", "lattice")
    if isinstance(value, list):
        if not value:
            raise root.error("deformer", "an empty array of deformers")
        parts, files = [], []
        for i, entry in enumerate(value):
            part, used = _one_deformer(
                _as_node(root, "deformer", entry, i), geometry, registry, base
            )
            parts.append(part)
            files += used
        return (parts[0] if len(parts) == 1 else CompositeDeformer(parts)), files
    return _one_deformer(_as_node(root, "deformer", value), geometry, registry, base)


def _encode_one(deformer: Deformer) -> dict[str, Any]:
    """``name`` plus the deformer's own description of itself (:meth:`Deformer.get_options`)."""
    try:
        options = deformer.get_options()
        return {"name": deformer.name, **plain(dict(options))}
    except TypeError as exc:
        raise InputError(f"cannot save deformer {deformer.name!r}: {exc}") from None


def encode_deformer(deformer: Deformer) -> dict[str, Any] | list[dict[str, Any]]:
    """The ``[deformer]`` table (or ``[[deformer]]`` list) that rebuilds ``deformer``.

    Raises
    ------
    InputError
        A deformer that does not record its construction options.
    """
    if isinstance(deformer, CompositeDeformer):
        return [_encode_one(p) for p in deformer.parts]
    return _encode_one(deformer)


# ---------------------------------------------------------------------------------- energy
def _init_options(cls: type) -> list[str]:
    params = inspect.signature(cls.__init__).parameters.values()
    return [
        p.name
        for p in params
        if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]


def build_energy(root: Node, registry: Any) -> Energy:
    """The energy of a case file (``[energy]`` table or name)."""
    node = _as_node(root, "energy", root.raw("energy", "least-squares"))
    name = node.string("name", "least-squares")
    cls = _lookup(node, registry, "energy", name)
    accepted = _init_options(cls)
    node.check_keys(["name", *accepted])
    options = {k: v for k, v in node.data.items() if k != "name"}
    try:
        return cls(**options)
    except TypeError as exc:
        raise node.error(None, f"bad options for energy {name!r}: {exc}") from None
    except ShapeParamError as exc:
        raise node.blame(exc) from None


def encode_energy(energy: Energy) -> dict[str, Any]:
    """The ``[energy]`` table that rebuilds ``energy`` (its describe() restricted to options)."""
    accepted = set(_init_options(type(energy)))
    desc = energy.describe()
    out = {"name": energy.name}
    out.update({k: v for k, v in desc.items() if k in accepted and v is not None})
    return plain(out)


# ---------------------------------------------------------------------------------- solver
def read_solver(root: Node) -> dict[str, Any]:
    """``solver``, ``tol``, ``max_iter`` keyword arguments of :class:`ShapeModel`."""
    if "solver" not in root:
        return {}
    node = root.table("solver", label="[solver]")
    node.check_keys(("method", "tol", "max_iter"))
    out: dict[str, Any] = {}
    if "method" in node:
        out["solver"] = node.string("method", choices=SOLVER_METHODS)
    if "tol" in node:
        out["tol"] = node.number("tol", low=0.0)
    if "max_iter" in node:
        out["max_iter"] = node.integer("max_iter", low=1)
    return out


def encode_solver(model: Any) -> dict[str, Any]:
    """The ``[solver]`` table of a model."""
    return {"method": model.solver, "tol": float(model.tol), "max_iter": int(model.max_iter)}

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

    Any other registered deformer gets its options passed to ``for_geometry``.  Several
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

import numpy as np

from ..core.deformer import CompositeDeformer, Deformer
from ..core.energy import Energy
from ..errors import FileFormatError, InputError, PluginError, ShapeParamError, UnknownNameError
from ..geometry import Geometry
from ._emit import plain
from ._fields import Node, suggest

__all__ = [
    "build_deformer",
    "build_energy",
    "read_solver",
    "encode_deformer",
    "encode_energy",
    "encode_solver",
    "SOLVER_METHODS",
    "LATTICE_KEYS",
]

SOLVER_METHODS = ("auto", "dense", "sparse")
LATTICE_KEYS = ("name", "shape", "padding", "box", "rotation", "convention", "outside", "file",
                "block")


def _registry_names(registry: Any, kind: str) -> list[str]:
    return [e.name for e in registry.entries(kind)]


def _lookup(node: Node, registry: Any, kind: str, name: str) -> type:
    try:
        return registry.get(kind, name).load()
    except UnknownNameError:
        raise node.error("name", f"unknown {kind} {name!r}"
                         + suggest(name, _registry_names(registry, kind))) from None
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
def _lattice_shape(node: Node, d: int) -> tuple[int, ...]:
    value = node.raw("shape", 4)
    if isinstance(value, str):
        try:
            value = [int(s) for s in value.lower().split("x")]
        except ValueError:
            raise node.error("shape", f"{value!r} is not a shape like \"18x7\"") from None
    if isinstance(value, int) and not isinstance(value, bool):
        value = [value] * d
    if (not isinstance(value, list) or len(value) != d
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        raise node.error("shape", f"must be {d} integers (one per axis of the {d}D geometry), "
                                  f"got {value!r}")
    if min(value) < 2:
        raise node.error("shape", f"needs at least 2 control points per axis, got {value}")
    return tuple(value)


def _lattice(node: Node, cls: type, geometry: Geometry, base: FilePath) -> tuple[Deformer, list]:
    from ..lattice.bspline import CONVENTIONS

    node.check_keys(LATTICE_KEYS)
    d = geometry.dim
    kw: dict[str, Any] = {}
    kw["convention"] = node.string("convention", "clamped", choices=sorted(CONVENTIONS))
    if "outside" in node:
        kw["outside"] = node.string("outside", choices=("error", "ignore", "extrapolate"))
    if "file" in node:
        for key in ("shape", "padding", "box", "rotation"):
            if key in node:
                raise node.error(key, "comes from the Plot3D `file`; remove it")
        from ..io.plot3d import read_lattice

        path = base / node.string("file")
        block = node.integer("block", None, low=0)
        try:
            lattice = read_lattice(path, block=block, **kw)
        except ShapeParamError as exc:
            raise node.error("file", str(exc)) from None
        if lattice.dim != d:
            raise node.error("file", f"{path} holds a {lattice.dim}D lattice for a {d}D geometry")
        return lattice, [path]
    if "block" in node:
        raise node.error("block", "only applies with `file`")
    shape = _lattice_shape(node, d)
    if "rotation" in node:
        kw["rotation"] = node.matrix("rotation", columns=d)
    try:
        if "box" in node:
            if "padding" in node:
                raise node.error("padding", "give either `padding` or an explicit `box`")
            box = node.table("box")
            box.check_keys(("origin", "lengths"))
            return cls(box.numbers("origin", size=d), box.numbers("lengths", size=d), shape,
                       **kw), []
        padding = node.raw("padding", 0.1)
        if isinstance(padding, list):
            padding = node.numbers("padding", size=d)
        else:
            padding = node.number("padding", 0.1, low=0.0)
        return cls.around(geometry, shape, padding, **kw), []
    except FileFormatError:
        raise
    except InputError as exc:
        raise node.blame(exc) from None


def _one_deformer(node: Node, geometry: Geometry, registry: Any, base: FilePath
                  ) -> tuple[Deformer, list]:
    name = node.string("name", "lattice")
    cls = _lookup(node, registry, "deformer", name)
    if hasattr(cls, "around") and name == "lattice":
        return _lattice(node, cls, geometry, base)
    options = {k: v for k, v in node.data.items() if k != "name"}
    try:
        return cls.for_geometry(geometry, **options), []
    except TypeError as exc:
        raise node.error(None, f"bad options for deformer {name!r}: {exc}") from None
    except ShapeParamError as exc:
        raise node.blame(exc) from None


def build_deformer(root: Node, geometry: Geometry, registry: Any, base: FilePath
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
            part, used = _one_deformer(_as_node(root, "deformer", entry, i), geometry, registry,
                                       base)
            parts.append(part)
            files += used
        return (parts[0] if len(parts) == 1 else CompositeDeformer(parts)), files
    return _one_deformer(_as_node(root, "deformer", value), geometry, registry, base)


def _identity(R: np.ndarray) -> bool:
    return bool(np.array_equal(R, np.eye(R.shape[0])))


def _encode_one(deformer: Deformer) -> dict[str, Any]:
    from ..lattice.lattice import Lattice

    options = getattr(deformer, "_options", None)
    if isinstance(deformer, Lattice):
        if options is not None:
            out = {"name": "lattice", **plain(dict(options))}
            if "rotation" in out and _identity(np.asarray(out["rotation"])):
                del out["rotation"]
            out["shape"] = list(deformer.shape)
            return out
        desc = deformer.describe()
        out = {"name": "lattice", "shape": desc["shape"],
               "box": {"origin": desc["origin"], "lengths": desc["lengths"]},
               "convention": desc["convention"], "outside": desc["outside"]}
        if not _identity(np.asarray(desc["rotation"])):
            out["rotation"] = desc["rotation"]
        return out
    if options is None:
        raise InputError(
            f"cannot save deformer {deformer.name!r}: it does not record the options it was "
            "built with (`_options`, see Deformer.rebuilt), so a file cannot rebuild it"
        )
    try:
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
    return [p.name for p in params if p.name != "self"
            and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]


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

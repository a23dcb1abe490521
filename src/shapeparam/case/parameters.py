r"""The ``[[parameter]]`` tables of a parameterization file: build shape parameters, write them back.

Every entry has the keys

=========== ==================================================================================
``name``    unique; letters, digits, ``_`` and ``-`` (it labels results, ``--set`` and fields)
``kind``    a registered shape parameter (``shapeparam backends``) or one of :data:`SPECIAL`
``target``  ``"keep"`` (default: the baseline value), a number, or one number per component
``bounds``  ``[low, high]`` for every component, or ``{ y = [low, high], ... }`` by component
``role``    ``"constraint"`` (default) or ``"design-variable"``; only design variables have bounds
=========== ==================================================================================

and the arguments of the kind's class (looked up in the registry, so plugin kinds work too),
each given directly or through a *selector* that finds the vertices on the geometry:

* ``vertex`` — a vertex index, or ``at = [x, y(, z)]`` (the nearest vertex), or ``station = f``
  with ``side = "upper"|"lower"`` (a chord station, see :mod:`shapeparam.case.places`);
* ``vertex_i``/``vertex_j`` — indices, or ``at_i``/``at_j``, or ``station = f`` (upper, lower);
* ``vertices``/``loop``/``chain`` — indices, or ``section = "name"`` (a loop of the geometry;
  ``"all"``; ``"upper"``/``"lower"`` of an airfoil), ``plane`` (the loop a plane cuts),
  ``near = [[x, y, z], ...]`` (nearest vertices) or ``along = { from = [...], to = [...] }``
  (the vertices on a segment, in order);
* ``faces`` — triangles, or ``"all"`` (the default);
* ``matrix`` — rows of numbers, or ``{ shape = [m, n], rows = [...], cols = [...], values = [...] }``.

Chord stations of a 3D section need ``section = "name"`` or
``plane = { origin = [...], normal = [...] }`` (optionally ``chord_axis`` and ``up``).

Special kinds (:data:`SPECIAL`):

``thickness``
    A relative position between the upper and lower vertex at ``station``, along the thickness
    axis (``components`` default ``"y"`` in 2D, ``"z"`` in 3D) — paper Eq. 1.
``straight-edge``
    Vertices kept on the segment between the first and the last (paper Fig. 8a):
    :func:`shapeparam.wing.parameters.straight_edge`, a linear constraint.
``section-group``
    A wing section moved as a rigid body (paper §4): a
    :class:`~shapeparam.wing.section_group.SectionGroup` on the loop of ``section`` or
    ``plane``, with ``n`` pinned vertices (default 10, or ``"all"``), ``pivot_fraction`` (0.25)
    and ``thickness`` (add the thickness-scale input).  Its ``target`` is a table of inputs
    (``{ ry = 0.05, tz = 0.3 }``; the others stay at rest), its ``bounds`` too.
"""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from ..core.parameter import ShapeParameter
from ..errors import FileFormatError, InputError, PluginError, ShapeParamError, UnknownNameError
from ..geometry import Geometry
from . import places
from ._emit import plain
from ._fields import Node, suggest

__all__ = [
    "COMMON_KEYS",
    "ROLES",
    "SPECIAL",
    "ParameterEntry",
    "build_entry",
    "check_name",
    "encode_parameter",
]

ROLES = ("constraint", "design-variable")
SPECIAL = ("section-group", "straight-edge", "thickness")
COMMON_KEYS = ("name", "kind", "target", "bounds", "role")

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*\Z")
_LISTS = ("vertices", "loop", "chain")
_STATION_KEYS = ("station", "section", "plane", "chord_axis", "up")
_LIST_KEYS = ("section", "plane", "chord_axis", "near", "along")


@dataclass
class ParameterEntry:
    """One parameter built from its table.

    Attributes
    ----------
    parameter : ShapeParameter
        Not yet added to a model.
    spec : dict
        ``kind`` and the resolved constructor arguments (vertex indices), TOML-able: what
        :func:`~shapeparam.case.save_case` writes.
    group : SectionGroup or None
        For ``section-group`` entries.
    """

    parameter: ShapeParameter
    spec: dict[str, Any]
    group: Any = None
    notes: list[str] = field(default_factory=list)


def check_name(node: Node) -> str:
    """The entry's ``name``: present, well formed."""
    name = node.string("name")
    if not _NAME.match(name):
        raise node.error(
            "name",
            f"{name!r} is not a valid name: use letters, digits, '_' and '-', "
            "starting with a letter (it labels results and --set NAME=VALUE)",
        )
    return name


# ---------------------------------------------------------------------------------- selectors
def _plane(node: Node) -> tuple[list[float], list[float]]:
    plane = node.table("plane")
    plane.check_keys(("origin", "normal"))
    return plane.numbers("origin", size=3), plane.numbers("normal", size=3)


def _section(node: Node, geometry: Geometry, name: str) -> Any:
    """The 3D section a station or group refers to (``section`` or ``plane``)."""
    if geometry.dim != 3:
        raise node.error("section", "sections by name or plane are for 3D geometries")
    has_sec, has_plane = "section" in node, "plane" in node
    if has_sec == has_plane:
        raise node.error(
            None,
            'give the section by `section = "name"` or by '
            "`plane = { origin = [...], normal = [...] }` (one of them)",
        )
    chord_axis = node.numbers("chord_axis", [1.0, 0.0, 0.0], size=3)
    try:
        if has_sec:
            sec_name = node.string("section")
            if sec_name not in geometry.sections:
                raise node.error(
                    "section",
                    f"no section {sec_name!r} in the geometry"
                    + suggest(sec_name, geometry.sections),
                )
            return places.wing_section(geometry, section=sec_name, chord_axis=chord_axis)
        return places.wing_section(geometry, plane=_plane(node), chord_axis=chord_axis, name=name)
    except FileFormatError:
        raise
    except ShapeParamError as exc:
        raise node.error("plane" if has_plane else "section", str(exc)) from None


def _station(node: Node, geometry: Geometry, name: str) -> tuple[int, int]:
    """Upper and lower vertex at ``station`` (2D airfoil, or a 3D section)."""
    f = node.number("station", low=0.0, high=1.0)
    try:
        if geometry.dim == 2:
            for key in ("section", "plane", "chord_axis", "up"):
                if key in node:
                    raise node.error(key, "a 2D airfoil is one section: remove it")
            return places.chord_station(geometry, f)
        sec = _section(node, geometry, name)
        up = node.numbers("up", [0.0, 0.0, 1.0], size=3)
        return places.section_station(geometry, sec, f, up=up)
    except FileFormatError:
        raise
    except ShapeParamError as exc:
        raise node.error("station", str(exc)) from None


def _index(node: Node, key: str, geometry: Geometry) -> int:
    """A vertex index, checked against the geometry."""
    i = node.integer(key)
    if not 0 <= i < geometry.n_points:
        raise node.error(key, f"vertex {i} is out of range 0..{geometry.n_points - 1}")
    return i


def _point(node: Node, key: str, geometry: Geometry) -> int:
    return geometry.nearest(node.numbers(key, size=geometry.dim))


def _vertex_list(node: Node, key: str, geometry: Geometry, name: str) -> NDArray:
    """A list of vertices: indices, or a section, a plane, nearest points, a segment."""
    given = [k for k in (key, "section", "plane", "near", "along") if k in node]
    if len(given) > 1:
        raise node.error(
            given[1], f"give the vertices one way, not both `{given[0]}` and `{given[1]}`"
        )
    if not given:
        raise node.error(
            None,
            f"missing key `{key}` (vertex indices), or select the vertices "
            "with `section`, `plane`, `near` or `along`",
        )
    how = given[0]
    try:
        if how == key:
            value = node.raw(key)
            if value == "all":
                return np.arange(geometry.n_points, dtype=np.int64)
            idx = np.asarray(node.integers(key, min_size=1), dtype=np.int64)
            bad = idx[(idx < 0) | (idx >= geometry.n_points)]
            if bad.size:
                raise node.error(
                    key, f"vertex {int(bad[0])} is out of range 0..{geometry.n_points - 1}"
                )
            return idx
        if how == "section":
            sec = node.string("section")
            if sec == "all":
                return np.arange(geometry.n_points, dtype=np.int64)
            if geometry.dim == 2 and sec in places.SIDES and sec not in geometry.sections:
                upper, lower = places.airfoil_sides(geometry)
                return upper if sec == "upper" else lower
            if sec not in geometry.sections:
                choices = list(geometry.sections) + ["all"]
                if geometry.dim == 2:
                    choices += list(places.SIDES)
                raise node.error(
                    "section", f"no section {sec!r} in the geometry" + suggest(sec, choices)
                )
            return np.asarray(geometry.sections[sec], dtype=np.int64)
        if how == "plane":
            return np.asarray(_section(node, geometry, name).loop, dtype=np.int64)
        if how == "near":
            pts = node.matrix("near", columns=geometry.dim)
            return geometry.nearest_many(pts)
        seg = node.table("along")
        seg.check_keys(("from", "to", "tolerance"))
        return places.vertices_along(
            geometry,
            seg.numbers("from", size=geometry.dim),
            seg.numbers("to", size=geometry.dim),
            tolerance=seg.number("tolerance", None, low=0.0),
        )
    except FileFormatError:
        raise
    except ShapeParamError as exc:
        raise node.error(how, str(exc)) from None


def _faces(node: Node, geometry: Geometry) -> NDArray:
    value = node.raw("faces", "all")
    if value == "all":
        if geometry.faces is None:
            raise node.error("faces", "the geometry has no faces")
        return np.asarray(geometry.faces)
    if not isinstance(value, list) or not all(
        isinstance(f, list) and len(f) == 3 and all(isinstance(v, int) for v in f) for f in value
    ):
        raise node.error("faces", f'must be "all" or triangles [[i, j, k], ...], got {value!r}')
    return np.asarray(value, dtype=np.int64)


def _matrix(node: Node) -> Any:
    value = node.raw("matrix")
    if isinstance(value, dict):
        m = node.table("matrix")
        m.check_keys(("shape", "rows", "cols", "values"))
        shape = m.integers("shape", size=2)
        rows, cols = m.integers("rows"), m.integers("cols")
        vals = m.numbers("values")
        if not len(rows) == len(cols) == len(vals):
            raise node.error(
                "matrix",
                f"`rows`, `cols` and `values` must have the same length, "
                f"got {len(rows)}, {len(cols)}, {len(vals)}",
            )
        try:
            return sps.csr_array((vals, (rows, cols)), shape=tuple(shape))
        except ValueError as exc:
            raise node.error("matrix", str(exc)) from None
    return node.matrix("matrix")


def _components(node: Node) -> Any:
    value = node.raw("components")
    if isinstance(value, str):
        return value
    return node.integers("components")


# ---------------------------------------------------------------------------------- generic kinds
def _init_parameters(cls: type) -> list[inspect.Parameter]:
    sig = inspect.signature(cls.__init__)
    return [
        p
        for p in sig.parameters.values()
        if p.name not in ("self", "name") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]


def _accepted_keys(params: list[inspect.Parameter]) -> set[str]:
    names = {p.name for p in params}
    keys = set(COMMON_KEYS) | names
    if "vertex" in names:
        keys |= {"at", "side", *_STATION_KEYS}
    if "vertex_i" in names or "vertex_j" in names:
        keys |= {"at_i", "at_j", *_STATION_KEYS}
    if names & set(_LISTS):
        keys |= set(_LIST_KEYS)
    return keys


def _resolve_vertex(node: Node, geometry: Geometry, name: str) -> int:
    given = [k for k in ("vertex", "at", "station") if k in node]
    if len(given) != 1:
        raise node.error(
            given[1] if given else None,
            "give the vertex one way: `vertex = <index>`, `at = [coordinates]` or "
            "`station = <chord fraction>` with `side`",
        )
    if given[0] == "vertex":
        return _index(node, "vertex", geometry)
    if given[0] == "at":
        return _point(node, "at", geometry)
    side = node.string("side", choices=places.SIDES)
    up, lo = _station(node, geometry, name)
    return up if side == "upper" else lo


def _resolve_pair(node: Node, geometry: Geometry, name: str) -> tuple[int, int]:
    if "station" in node:
        for key in ("vertex_i", "vertex_j", "at_i", "at_j"):
            if key in node:
                raise node.error(key, "`station` already gives both vertices; remove it")
        return _station(node, geometry, name)
    out = []
    for direct, near in (("vertex_i", "at_i"), ("vertex_j", "at_j")):
        if (direct in node) == (near in node):
            raise node.error(
                direct if direct in node else None,
                f"give `{direct}` (an index) or `{near}` (coordinates), or `station` for both",
            )
        out.append(
            _index(node, direct, geometry) if direct in node else _point(node, near, geometry)
        )
    return out[0], out[1]


def _generic(node: Node, kind: str, cls: type, geometry: Geometry, name: str) -> ParameterEntry:
    params = _init_parameters(cls)
    node.check_keys(_accepted_keys(params))
    names = {p.name for p in params}
    kwargs: dict[str, Any] = {}
    if "vertex" in names:
        kwargs["vertex"] = _resolve_vertex(node, geometry, name)
    if "vertex_i" in names and "vertex_j" in names:
        kwargs["vertex_i"], kwargs["vertex_j"] = _resolve_pair(node, geometry, name)
    for p in params:
        key = p.name
        if key in kwargs:
            continue
        if key in _LISTS:
            kwargs[key] = _vertex_list(node, key, geometry, name)
        elif key == "faces":
            kwargs[key] = _faces(node, geometry)
        elif key == "matrix":
            kwargs[key] = _matrix(node)
        elif key == "components" and key in node:
            kwargs[key] = _components(node)
        elif key in node:
            kwargs[key] = node.raw(key)
        elif p.default is inspect.Parameter.empty:
            raise node.error(None, f"missing key `{key}` (kind {kind!r} needs it)")
    try:
        parameter = cls(**kwargs, name=name)
    except FileFormatError:
        raise
    except (ShapeParamError, TypeError, ValueError) as exc:
        raise node.blame(exc) from None
    spec = {"kind": kind, **_spec_args(kwargs, geometry)}
    return ParameterEntry(parameter, spec)


def _spec_args(kwargs: dict[str, Any], geometry: Geometry) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in kwargs.items():
        if (
            key == "faces"
            and geometry.faces is not None
            and np.array_equal(np.asarray(value), geometry.faces)
        ):
            out[key] = "all"
        elif key == "matrix":
            out[key] = _encode_matrix(value)
        elif isinstance(value, np.ndarray | np.generic):
            out[key] = value.tolist()
        else:
            out[key] = value
    return plain(out)


def _encode_matrix(matrix: Any) -> dict[str, Any]:
    M = sps.coo_array(sps.csr_array(matrix) if sps.issparse(matrix) else np.atleast_2d(matrix))
    return {
        "shape": list(M.shape),
        "rows": M.row.tolist(),
        "cols": M.col.tolist(),
        "values": M.data.astype(np.float64).tolist(),
    }


# ---------------------------------------------------------------------------------- special kinds
def _thickness(node: Node, geometry: Geometry, name: str, registry: Any) -> ParameterEntry:
    node.check_keys({*COMMON_KEYS, "components", *_STATION_KEYS})
    if "station" not in node:
        raise node.error(None, "missing key `station` (chord fraction of the thickness)")
    up, lo = _station(node, geometry, name)
    comps = _components(node) if "components" in node else ("y" if geometry.dim == 2 else "z")
    cls = registry.parameter("relative-position")
    try:
        parameter = cls(up, lo, comps, name=name)
    except ShapeParamError as exc:
        raise node.blame(exc) from None
    return ParameterEntry(
        parameter,
        plain({"kind": "relative-position", "vertex_i": up, "vertex_j": lo, "components": comps}),
    )


def _straight_edge(node: Node, geometry: Geometry, name: str) -> ParameterEntry:
    node.check_keys({*COMMON_KEYS, "vertices", *_LIST_KEYS})
    from ..wing.parameters import straight_edge

    verts = _vertex_list(node, "vertices", geometry, name)
    try:
        parameter = straight_edge(geometry, verts, name=name)
    except ShapeParamError as exc:
        raise node.blame(exc) from None
    return ParameterEntry(parameter, {"kind": "straight-edge", "vertices": verts.tolist()})


_GROUP_KEYS = (
    "section",
    "plane",
    "chord_axis",
    "n",
    "pivot_fraction",
    "thickness",
    "vertices",
    "pivot",
    "thickness_axis",
)


def _section_group(node: Node, geometry: Geometry, name: str) -> ParameterEntry:
    node.check_keys({*COMMON_KEYS, *_GROUP_KEYS})
    from ..wing.section_group import SectionGroup

    if geometry.dim != 3:
        raise node.error("kind", "section groups are for 3D geometries (wings)")
    try:
        if "vertices" in node:  # resolved form, as written by save_case
            for key in ("section", "plane", "n", "pivot_fraction", "thickness"):
                if key in node:
                    raise node.error(key, "does not apply with explicit `vertices` and `pivot`")
            verts = np.asarray(node.integers("vertices", min_size=1), dtype=np.int64)
            geometry.check_vertices(verts, what=f"section group {name!r}")
            axis = node.numbers("thickness_axis", None, size=3)
            group = SectionGroup(
                name,
                verts,
                geometry.points[verts],
                node.numbers("pivot", size=3),
                thickness_axis=axis,
            )
        else:
            for key in ("pivot", "thickness_axis"):
                if key in node:
                    raise node.error(key, "only applies with explicit `vertices`")
            sec = _section(node, geometry, name)
            n = node.raw("n", 10)
            if n != "all":
                n = node.integer("n", 10, low=4)
            group = SectionGroup.from_section(
                sec,
                geometry.points,
                n=n,
                name=name,
                pivot_fraction=node.number("pivot_fraction", 0.25),
                thickness=node.boolean("thickness", False),
            )
    except FileFormatError:
        raise
    except ShapeParamError as exc:
        raise node.blame(exc) from None
    return ParameterEntry(group.parameter(), encode_group(group), group=group)


def encode_group(group: Any) -> dict[str, Any]:
    """The resolved ``section-group`` table of a :class:`SectionGroup` (without target)."""
    spec: dict[str, Any] = {
        "kind": "section-group",
        "vertices": group.vertices.tolist(),
        "pivot": group.pivot.tolist(),
    }
    if group.thickness_axis is not None:
        spec["thickness_axis"] = group.thickness_axis.tolist()
    return spec


# ---------------------------------------------------------------------------------- entry point
def _kinds(registry: Any) -> list[str]:
    return sorted({e.name for e in registry.entries("parameter")} | set(SPECIAL))


def build_entry(node: Node, geometry: Geometry, registry: Any, name: str) -> ParameterEntry:
    """Build the shape parameter of one ``[[parameter]]`` table (not yet added to a model).

    Raises
    ------
    FileFormatError
        Unknown kind or key (with suggestions), a bad value, a selection that finds nothing,
        or the parameter class rejecting its arguments — naming the file, line and key.
    """
    kinds = _kinds(registry)
    kind = node.string("kind")
    if kind not in kinds:
        raise node.error("kind", f"unknown parameter kind {kind!r}" + suggest(kind, kinds))
    try:
        if kind == "thickness":
            return _thickness(node, geometry, name, registry)
        if kind == "straight-edge":
            return _straight_edge(node, geometry, name)
        if kind == "section-group":
            return _section_group(node, geometry, name)
    except ImportError as exc:
        raise node.error(
            "kind", f"kind {kind!r} needs shapeparam.wing, which failed to import: {exc}"
        ) from None
    try:
        cls = registry.parameter(kind)
    except (UnknownNameError, PluginError) as exc:
        raise node.error("kind", str(exc)) from None
    return _generic(node, kind, cls, geometry, name)


def encode_parameter(parameter: ShapeParameter, geometry: Geometry) -> dict[str, Any]:
    """The resolved table (``kind`` and constructor arguments) that rebuilds ``parameter``.

    Uses ``parameter.describe()``: every constructor argument must be found there (the
    built-in parameters and :func:`shapeparam.constraints._common.describe_with` do this);
    ``vertex``/``vertex_i``/``vertex_j`` are read from ``vertices`` and a ``matrix`` attribute
    is written as sparse triplets.

    Raises
    ------
    InputError
        A constructor argument that describe() does not give.
    """
    desc = parameter.describe()
    kind = desc.get("kind", parameter.kind)
    verts = list(desc.get("vertices", parameter.vertices.tolist()))
    args: dict[str, Any] = {}
    for p in _init_parameters(type(parameter)):
        key = p.name
        if key in desc and desc[key] is not None:
            args[key] = desc[key]
        elif key == "vertex" and verts:
            args[key] = int(verts[0])
        elif key in ("vertex_i", "vertex_j") and len(verts) == 2:
            args[key] = int(verts[0 if key == "vertex_i" else 1])
        elif key == "matrix" and getattr(parameter, "matrix", None) is not None:
            args[key] = parameter.matrix
        elif p.default is inspect.Parameter.empty:
            raise InputError(
                f"cannot save parameter {parameter.name!r} of kind {kind!r}: its describe() "
                f"does not give the constructor argument `{key}`"
            )
    try:
        return {"kind": kind, **_spec_args(args, geometry)}
    except TypeError as exc:
        raise InputError(f"cannot save parameter {parameter.name!r}: {exc}") from None


#: old public names kept for one release: name -> (new name, where it is now)
_DEPRECATED = {
    "Entry": ("ParameterEntry", "shapeparam.case.parameters.ParameterEntry"),
}


def __getattr__(name: str):  # PEP 562: deprecated aliases warn on use
    if name in _DEPRECATED:
        import warnings

        new, where = _DEPRECATED[name]
        warnings.warn(
            f"{__name__}.{name} is deprecated and will be removed in the next release; use {where}",
            DeprecationWarning,
            stacklevel=2,
        )
        return globals()[new]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

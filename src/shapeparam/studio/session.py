"""One designer's studio session: the document, the solved case, undo/redo, save and export.

A :class:`Session` is plain Python (no web framework): the server hands it the page's actions
as dictionaries and sends back what :meth:`Session.apply` returns.  Every action either
succeeds — the document, the case and the last solve move together and the previous document
goes on the undo stack — or raises a :class:`~shapeparam.errors.ShapeParamError` and changes
nothing: the last good state stays shown.  :class:`ActionError` adds the *culprit* (a parameter
name, a quantity label, ``"deformer"``, ``"save"``...) so the page can put the message next to
it.

Target moves of linear parameters under a quadratic energy are solved in place (one cached
factorization, a matrix–vector product and the surface apply).  Anything else — a nonlinear
parameter, a local–global energy, a new parameter set — is solved on a fresh case read from the
new document, so a running solve can be abandoned (:meth:`Session.cancel`) without touching the
committed state.
"""

from __future__ import annotations

import base64
import copy
import inspect
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..case import SPECIAL, Case, save_case
from ..errors import InputError, ShapeParamError
from . import document as docs
from .paths import confine

__all__ = ["ActionError", "Cancelled", "Session", "palette"]

#: Constructor arguments that take vertex indices (the page fills them from picked vertices).
VERTEX_ARGS = {
    "vertex": 1,
    "vertex_i": 1,
    "vertex_j": 1,
    "before": 1,
    "after": 1,
    "vertices": -1,
    "loop": -1,
    "chain": -1,
    "first": 2,
    "second": 2,
}
#: Arguments of the case file's special kinds (:data:`shapeparam.case.SPECIAL`).
SPECIAL_ARGS = {
    "thickness": ["station", "components"],
    "straight-edge": ["vertices"],
    "section-group": ["plane", "section", "n", "pivot_fraction", "thickness"],
}
SPECIAL_HELP = {
    "thickness": "Relative position of the upper and lower vertex at a chord station (Eq. 1).",
    "straight-edge": "Vertices kept on the segment between the first and the last (Fig. 8a).",
    "section-group": "A wing section moved as a rigid body (paper §4).",
}
EXPORT_SUFFIXES = {2: (".dat",), 3: (".stl", ".obj", ".vtu")}
#: How many undo steps are kept.
UNDO_DEPTH = 200


class ActionError(ShapeParamError):
    """An action of the page failed; :attr:`culprit` names what to show the message next to."""

    def __init__(self, message: str, culprit: str | None = None) -> None:
        super().__init__(message)
        self.culprit = culprit


class Cancelled(ShapeParamError):
    """The action was cancelled while it ran; nothing was committed."""


def palette(registry: Any) -> list[dict[str, Any]]:
    """The shape-parameter kinds a designer can add: registered ones (plugins' too) and specials.

    Parameters
    ----------
    registry : Registry

    Returns
    -------
    list of dict
        ``{"kind", "description", "args", "vertex_args", "linear", "origin"}`` per kind;
        ``vertex_args`` maps an argument to the number of vertices it takes (−1: any).
    """
    out = []
    for entry in registry.entries("parameter"):
        item = {
            "kind": entry.name,
            "description": entry.description,
            "origin": entry.distribution or entry.plugin,
            "available": entry.available,
        }
        try:
            cls = entry.load()
            args = [n for n in inspect.signature(cls).parameters if n != "name"]
            item["linear"] = bool(getattr(cls, "linear", False))
        except Exception as exc:  # noqa: BLE001 - an unavailable plugin kind is listed as such
            args, item["available"], item["error"] = [], False, str(exc)
        item["args"] = args
        item["vertex_args"] = {a: VERTEX_ARGS[a] for a in args if a in VERTEX_ARGS}
        out.append(item)
    for kind in SPECIAL:
        args = SPECIAL_ARGS.get(kind, [])
        out.append(
            {
                "kind": kind,
                "description": SPECIAL_HELP.get(kind, ""),
                "args": args,
                "vertex_args": {a: VERTEX_ARGS[a] for a in args if a in VERTEX_ARGS},
                "linear": kind != "section-group",
                "origin": "shapeparam",
                "available": True,
            }
        )
    return out


def _b64(array: NDArray) -> str:
    """Float32 little-endian bytes of ``array``, base64 (what the page's typed arrays read)."""
    return base64.b64encode(np.ascontiguousarray(array, dtype="<f4").tobytes()).decode("ascii")


class Session:
    """The designer's case, its solved state and its history.

    Parameters
    ----------
    doc : dict
        The starting document (:mod:`shapeparam.studio.document`).
    workdir : pathlib.Path
        The only directory saves and exports may write into.
    sources : list of pathlib.Path
        Files the session was started with: never overwritten.
    registry : Registry, optional
        For the palette, deformers and energies; default the process-wide one.
    temporary_geometry : bool
        The geometry file is temporary (an upload): a save writes the geometry next to the case.

    Raises
    ------
    ShapeParamError
        The document does not load or solve.
    """

    def __init__(
        self,
        doc: dict[str, Any],
        *,
        workdir: Path,
        sources: list[Path] = (),
        registry: Any = None,
        temporary_geometry: bool = False,
    ) -> None:
        from ..registry import get_registry

        self.temporary_geometry = bool(temporary_geometry)
        self.registry = registry or get_registry()
        self.workdir = Path(workdir).resolve()
        self.sources = [Path(p).resolve() for p in sources]
        self._scratch = tempfile.TemporaryDirectory(prefix="shapeparam-studio-")
        self.scratch = Path(self._scratch.name)
        self.written: set[Path] = set()
        self.undo_stack: list[dict[str, Any]] = []
        self.redo_stack: list[dict[str, Any]] = []
        self._gesture: str | None = None
        self._generation = 0
        self._lock = threading.RLock()
        self.colour: dict[str, Any] = {"by": "none"}
        self.doc = copy.deepcopy(doc)
        self.case, self.result = self._build(self.doc)
        self.baseline = self.case.model.geometry.points.copy()

    # ------------------------------------------------------------------ building
    def _build(self, doc: dict[str, Any]) -> tuple[Case, Any]:
        try:
            case = docs.to_case(doc, self.scratch)
        except ShapeParamError as exc:
            raise ActionError(str(exc), _culprit(str(exc), doc)) from None
        try:
            result = case.solve()
        except ShapeParamError as exc:
            raise ActionError(f"the solve failed: {exc}", _culprit(str(exc), doc)) from None
        return case, result

    def close(self) -> None:
        """Remove the scratch directory."""
        self._scratch.cleanup()

    @property
    def linear(self) -> bool:
        """Whether target moves are one cached linear solve (linear parameters, quadratic K)."""
        model = self.case.model
        return bool(
            model.energy.is_quadratic and all(getattr(p, "linear", False) for p in model.parameters)
        )

    # ------------------------------------------------------------------ actions
    def apply(self, action: dict[str, Any]) -> dict[str, Any]:
        """Perform one action of the page and return the reply to send.

        Parameters
        ----------
        action : dict
            ``{"action": NAME, ...}``; see the ``do_*`` methods for each action's keys.

        Returns
        -------
        dict
            ``{"kind": "state" | "update" | "saved" | ..., ...}``.

        Raises
        ------
        ActionError
            With the culprit; nothing changed.
        Cancelled
            :meth:`cancel` was called while it ran; nothing changed.
        """
        name = action.get("action")
        method = getattr(self, f"do_{str(name).replace('-', '_')}", None)
        if not isinstance(name, str) or method is None:
            raise ActionError(f"unknown action {name!r}", "action")
        generation = self._generation
        try:
            return method(action, generation)
        except (ActionError, Cancelled):
            raise
        except ShapeParamError as exc:
            raise ActionError(str(exc), _culprit(str(exc), self.doc)) from None

    def cancel(self) -> int:
        """Abandon the running action: its result will not be committed.

        Returns
        -------
        int
            The new generation.
        """
        self._generation += 1
        return self._generation

    def _commit(
        self,
        generation: int,
        doc: dict[str, Any],
        case: Case,
        result: Any,
        *,
        gesture: str | None = None,
    ) -> None:
        with self._lock:
            if generation != self._generation:
                raise Cancelled("cancelled: the last good state is kept")
            if gesture is None or gesture != self._gesture:
                self.undo_stack.append(self.doc)
                del self.undo_stack[:-UNDO_DEPTH]
            self._gesture = gesture
            self.redo_stack.clear()
            self.doc, self.case, self.result = doc, case, result

    def do_state(self, action: dict[str, Any], generation: int) -> dict[str, Any]:
        """The full state (geometry, parameters, palette...)."""
        return self.state()

    def do_add_parameter(self, action: dict[str, Any], generation: int) -> dict[str, Any]:
        """Add ``{"entry": {"name", "kind", ...}}`` — a ``[[parameter]]`` table."""
        entry = action.get("entry")
        if not isinstance(entry, dict) or not isinstance(entry.get("kind"), str):
            raise ActionError("a new parameter needs a table with `kind`", "palette")
        entry = dict(entry)
        entry.setdefault("name", self._fresh_name(entry["kind"]))
        names = [e.get("name") for e in self.doc.get("parameter", [])]
        if entry["name"] in names:
            raise ActionError(f"a parameter named {entry['name']!r} exists already", "palette")
        doc = copy.deepcopy(self.doc)
        doc.setdefault("parameter", []).append(entry)
        try:
            case, result = self._build(doc)
        except ActionError as exc:
            raise ActionError(str(exc), "palette") from None
        self._commit(generation, doc, case, result)
        return self.state()

    def do_remove_parameter(self, action: dict[str, Any], generation: int) -> dict[str, Any]:
        """Remove ``{"name"}``."""
        name = action.get("name")
        docs.parameter_entry(self.doc, name)
        doc = copy.deepcopy(self.doc)
        doc["parameter"] = [e for e in doc["parameter"] if e.get("name") != name]
        case, result = self._build(doc)
        self._commit(generation, doc, case, result)
        return self.state()

    def do_set_options(self, action: dict[str, Any], generation: int) -> dict[str, Any]:
        """Switch ``{"deformer": {...}, "energy": {...}, "solver": {...}}`` (each optional)."""
        doc = copy.deepcopy(self.doc)
        for key in ("deformer", "energy", "solver"):
            if key in action:
                if not isinstance(action[key], dict):
                    raise ActionError(f"`{key}` must be a table", key)
                doc[key] = action[key]
        try:
            case, result = self._build(doc)
        except ActionError as exc:
            raise ActionError(
                str(exc),
                exc.culprit
                if exc.culprit not in (None, "case")
                else next((k for k in ("deformer", "energy", "solver") if k in action), "deformer"),
            ) from None
        self._commit(generation, doc, case, result)
        return self.state()

    def do_set_target(self, action: dict[str, Any], generation: int) -> dict[str, Any]:
        """Move targets: ``{"targets": {label or name: value}, "gesture": id}``.

        Consecutive moves with the same ``gesture`` (one drag) make one undo step.
        """
        assign = action.get("targets")
        if not isinstance(assign, dict) or not assign:
            raise ActionError("`targets` must map quantity labels to values", "targets")
        gesture = action.get("gesture")
        culprit = next(iter(assign))
        t0 = time.perf_counter()
        if self.linear and not self.case.groups:
            case = self.case
            old = {q.label: q.value for q in case.quantities()}
            try:
                case.set(assign)
                _check_bounds(case, assign)
                result = case.solve()
            except ShapeParamError as exc:
                case.set({k: v for k, v in old.items() if k in _labels(case)})
                raise ActionError(
                    str(exc), getattr(exc, "culprit", None) or _culprit(str(exc), self.doc, culprit)
                ) from None
            doc = self._record_targets(case)
            try:
                self._commit(generation, doc, case, result, gesture=gesture)
            except Cancelled:
                case.set(old)
                case.solve()
                raise
        else:
            case = docs.to_case(self.doc, self.scratch)
            try:
                case.set(assign)
                _check_bounds(case, assign)
                result = case.solve()
            except ShapeParamError as exc:
                raise ActionError(
                    str(exc), getattr(exc, "culprit", None) or _culprit(str(exc), self.doc, culprit)
                ) from None
            doc = self._record_targets(case)
            self._commit(generation, doc, case, result, gesture=gesture)
        reply = self.update()
        reply["solve_ms"] = 1e3 * (time.perf_counter() - t0)
        return reply

    def do_undo(self, action: dict[str, Any], generation: int) -> dict[str, Any]:
        """Go back one step."""
        return self._step(self.undo_stack, self.redo_stack, generation, "undo")

    def do_redo(self, action: dict[str, Any], generation: int) -> dict[str, Any]:
        """Go forward one step."""
        return self._step(self.redo_stack, self.undo_stack, generation, "redo")

    def _step(self, source: list, sink: list, generation: int, what: str) -> dict[str, Any]:
        if not source:
            raise ActionError(f"nothing to {what}", what)
        doc = source[-1]
        case, result = self._build(doc)
        with self._lock:
            if generation != self._generation:
                raise Cancelled("cancelled: the last good state is kept")
            source.pop()
            sink.append(self.doc)
            self.doc, self.case, self.result = doc, case, result
            self._gesture = None
        return self.state()

    def do_colour(self, action: dict[str, Any], generation: int) -> dict[str, Any]:
        """Colour the surface ``{"by": "none" | "displacement" | "sensitivity", "label"}``."""
        by = action.get("by", "none")
        if by not in ("none", "displacement", "sensitivity"):
            raise ActionError(f"cannot colour by {by!r}", "colour")
        colour = {"by": by}
        if by == "sensitivity":
            label = action.get("label")
            labels = [q.label for q in self.case.quantities()]
            if label not in labels:
                raise ActionError(f"no design variable {label!r} to colour by", "colour")
            colour["label"] = label
        self.colour = colour
        return self.update()

    def do_save(self, action: dict[str, Any], generation: int) -> dict[str, Any]:
        """Save the case ``{"path": "name.toml", "overwrite": bool}`` inside the working dir."""
        path = self._output(action, (".toml",), "save")
        geometry = None
        if self.temporary_geometry:
            geometry = path.with_suffix(".tri" if self.case.model.geometry.dim == 3 else ".dat")
            if geometry.exists() and geometry.resolve() not in self.written:
                raise ActionError(f"`{geometry.name}` exists; choose another name", "save")
        try:
            save_case(self.case, path, geometry=geometry, overwrite=path.exists())
        except ShapeParamError as exc:
            raise ActionError(str(exc), "save") from None
        self.written.add(path)
        if geometry is not None:
            self.written.add(geometry.resolve())
        return {"kind": "saved", "path": str(path.relative_to(self.workdir))}

    def do_export(self, action: dict[str, Any], generation: int) -> dict[str, Any]:
        """Write the deformed surface ``{"path": "name.stl|obj|vtu|dat"}`` in the working dir."""
        from ..io import write_geometry

        dim = self.case.model.geometry.dim
        path = self._output(action, EXPORT_SUFFIXES[dim], "export")
        try:
            write_geometry(path, self.case.model.deformed_geometry(), overwrite=path.exists())
        except ShapeParamError as exc:
            raise ActionError(str(exc), "export") from None
        self.written.add(path)
        return {"kind": "exported", "path": str(path.relative_to(self.workdir))}

    def _output(self, action: dict[str, Any], suffixes: tuple[str, ...], culprit: str) -> Path:
        try:
            path = confine(action.get("path"), self.workdir, suffixes)
        except InputError as exc:
            raise ActionError(str(exc), culprit) from None
        if path in self.sources:
            raise ActionError(
                f"`{path.name}` is a file the studio was started with; it is never "
                "overwritten — choose another name",
                culprit,
            )
        if path.exists() and not (action.get("overwrite") and path in self.written):
            raise ActionError(
                f"`{path.name}` exists; choose another name (only files saved in "
                "this session may be overwritten, with `overwrite`)",
                culprit,
            )
        return path

    # ------------------------------------------------------------------ helpers
    def _fresh_name(self, kind: str) -> str:
        names = {e.get("name") for e in self.doc.get("parameter", [])}
        stem = "".join(c if c.isalnum() or c in "_-" else "-" for c in kind) or "p"
        i = 1
        while f"{stem}{i}" in names:
            i += 1
        return f"{stem}{i}"

    def _record_targets(self, case: Case) -> dict[str, Any]:
        """The document with the case's current targets and group inputs written in."""
        doc = dict(self.doc)  # only the parameter tables change: copy those
        doc["parameter"] = [dict(e) for e in self.doc.get("parameter", [])]
        targets = case.model.targets
        values = case.design.values if case.design is not None else {}
        for entry in doc.get("parameter", []):
            name = entry.get("name")
            if name in case.groups:
                inputs = case.groups[name].inputs
                entry["target"] = {label.split(".", 1)[1]: float(values[label]) for label in inputs}
            elif name in targets:
                t = [float(v) for v in targets[name]]
                entry["target"] = t[0] if len(t) == 1 else t
        return doc

    # ------------------------------------------------------------------ what the page sees
    def state(self) -> dict[str, Any]:
        """Everything the page shows: geometry, baseline, lattice, parameters, palette, options."""
        model = self.case.model
        geometry = model.geometry
        out = self.update()
        out.update(
            {
                "kind": "state",
                "dim": geometry.dim,
                "n_points": geometry.n_points,
                "faces": None
                if geometry.faces is None
                else np.asarray(geometry.faces).ravel().tolist(),
                "closed": bool(getattr(geometry, "closed", False)),
                "baseline": _b64(self.baseline),
                "palette": palette(self.registry),
                "deformers": self.registry.available("deformer"),
                "energies": self.registry.available("energy"),
                "options": {
                    k: copy.deepcopy(self.doc.get(k)) for k in ("deformer", "energy", "solver")
                },
                "entries": copy.deepcopy(self.doc.get("parameter", [])),
                "lattice_rest": self._lattice(rest=True),
                "name": self.doc.get("name", ""),
            }
        )
        return out

    def update(self) -> dict[str, Any]:
        """What changes when targets move: surface, lattice, values, residuals, colour."""
        model, result = self.case.model, self.result
        params = []
        quantities = {q.label: q for q in self.case.quantities()}
        for p in model.parameters:
            if p.name in self.case.groups:
                labels = list(self.case.groups[p.name].inputs)
                params.append(
                    {
                        "name": p.name,
                        "kind": "section-group",
                        "labels": labels,
                        "targets": [quantities[lab].value for lab in labels],
                        "values": [quantities[lab].value for lab in labels],
                        "residuals": [float(np.max(np.abs(result.residuals[p.name])))]
                        * len(labels),
                        "bounds": [
                            [_finite(quantities[lab].lower), _finite(quantities[lab].upper)]
                            for lab in labels
                        ],
                        "role": self.case.role(p.name),
                        "vertices": np.asarray(p.vertices).tolist(),
                        "linear": False,
                    }
                )
                continue
            labels = [f"{p.name}.{c}" for c in p.labels()]
            params.append(
                {
                    "name": p.name,
                    "kind": _kind(self.doc, p.name),
                    "labels": labels,
                    "targets": [float(v) for v in model.targets[p.name]],
                    "values": [float(v) for v in result.values[p.name]],
                    "residuals": [float(v) for v in np.abs(result.residuals[p.name])],
                    "bounds": [
                        [_finite(quantities[lab].lower), _finite(quantities[lab].upper)]
                        if lab in quantities
                        else [None, None]
                        for lab in labels
                    ],
                    "role": self.case.role(p.name),
                    "vertices": np.asarray(p.vertices).tolist(),
                    "linear": bool(getattr(p, "linear", False)),
                }
            )
        max_res = max(
            (float(np.max(np.abs(r))) for r in result.residuals.values() if r.size), default=0.0
        )
        return {
            "kind": "update",
            "points": _b64(model.points),
            "lattice": self._lattice(rest=False),
            "parameters": params,
            "energy": float(result.energy),
            "max_residual": max_res,
            "converged": bool(result.converged),
            "iterations": int(result.iterations),
            "colour": self._colour_field(),
            "can_undo": bool(self.undo_stack),
            "can_redo": bool(self.redo_stack),
        }

    def points(self) -> NDArray:
        """The solved surface ``(n, d)``."""
        return self.case.model.points.copy()

    def _control_points(self) -> NDArray | None:
        """Rest control points of the current case's deformer (cached per case)."""
        cached = getattr(self, "_ctrl_cache", None)
        if cached is not None and cached[0] is self.case:
            return cached[1]
        try:
            ctrl = np.asarray(self.case.model.deformer.control_points, dtype=np.float64)
        except Exception:  # noqa: BLE001 - a deformer without control points shows none
            ctrl = None
        self._ctrl_cache = (self.case, ctrl)
        return ctrl

    def _lattice(self, *, rest: bool) -> dict[str, Any] | None:
        deformer = self.case.model.deformer
        ctrl = self._control_points()
        if ctrl is None:
            return None
        if not rest:
            ctrl = ctrl + self.case.model.D
        shape = getattr(deformer, "shape", None)
        if shape is None or int(np.prod(shape)) != len(ctrl):
            shape = None
        return {"points": _b64(ctrl), "shape": None if shape is None else list(shape)}

    def _colour_field(self) -> dict[str, Any] | None:
        by = self.colour.get("by", "none")
        model = self.case.model
        if by == "displacement":
            field = np.linalg.norm(model.points - self.baseline, axis=1)
        elif by == "sensitivity":
            label = self.colour["label"]
            if label not in _labels(self.case):
                self.colour = {"by": "none"}
                return None
            _, S = self.case.sensitivities([label])
            field = np.linalg.norm(S[:, 0].reshape(model.points.shape), axis=1)
        else:
            return None
        return {
            "by": by,
            "label": self.colour.get("label"),
            "values": _b64(field),
            "max": float(field.max(initial=0.0)),
        }


def _check_bounds(case: Case, assign: dict[str, Any]) -> None:
    """Refuse a target outside its bounds (a case file holding it would not load)."""
    touched = set(assign)
    for q in case.quantities():
        if (q.label in touched or q.parameter in touched) and not q.in_bounds:
            raise ActionError(
                f"`{q.label}` = {q.value:g} lies outside its bounds [{q.lower:g}, {q.upper:g}]",
                q.label,
            )


def _labels(case: Case) -> set[str]:
    return {q.label for q in case.quantities()}


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _kind(doc: dict[str, Any], name: str) -> str:
    for entry in doc.get("parameter", []):
        if entry.get("name") == name:
            return str(entry.get("kind", ""))
    return ""


def _culprit(message: str, doc: dict[str, Any], default: str | None = None) -> str | None:
    """The parameter (or section) a message is about: the first name quoted in it."""
    for entry in reversed(doc.get("parameter", [])):
        name = entry.get("name")
        if isinstance(name, str) and (
            f"'{name}'" in message or f"[{name}]" in message or f"parameter {name}" in message
        ):
            return name
    for key in ("deformer", "energy", "solver", "geometry"):
        if f"`{key}" in message or f"{key}:" in message or f"[{key}" in message:
            return key
    return default

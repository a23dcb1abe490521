r"""A parameterization case: a :class:`ShapeModel` with what an optimizer needs around it.

A :class:`Case` holds the model (geometry, deformer, energy, shape parameters with their
targets), each parameter's *role* — design variable or constraint, which only the optimizer
distinguishes — the *bounds* of the design variables, the rigid section groups and the
:class:`~shapeparam.core.design.Design` that drives them, and the files it was read from.

Everything is addressed by *quantity* names, one per scalar:

* ``"<parameter>.<component>"`` — a component of a shape parameter's target, the labels of
  :meth:`ShapeModel.labels` (``"top.y"``, ``"t30.dy"``, ``"vol.0"``);
* ``"<group>.<input>"`` — an input of a section group (``"tip.ry"``, ``"tip.scale"``).

:meth:`Case.set` also accepts a parameter's bare name for all its components.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.model import ShapeModel
from ..core.result import SolveResult
from ..errors import InputError
from ._fields import suggest

__all__ = ["Case", "Quantity"]


@dataclass(frozen=True)
class Quantity:
    """One scalar of a case: a parameter component or a section-group input.

    Attributes
    ----------
    label : str
        ``"top.y"`` or ``"tip.ry"``.
    parameter : str
        The parameter (or group) it belongs to.
    role : {"constraint", "design-variable"}
    value : float
        Current target (or input value).
    lower, upper : float
        Bounds (``-inf``/``inf`` when unbounded).
    """

    label: str
    parameter: str
    role: str
    value: float
    lower: float
    upper: float

    @property
    def in_bounds(self) -> bool:
        """Whether ``lower <= value <= upper``."""
        return bool(self.lower <= self.value <= self.upper)


@dataclass
class Case:
    """A parameterization with roles, bounds, section groups and its source files.

    Parameters
    ----------
    model : ShapeModel
    roles : dict of str to str
        Parameter (or group) name → ``"constraint"`` or ``"design-variable"``; missing names are
        constraints.
    bounds : dict of str to (float, float)
        Quantity label → ``(lower, upper)``.
    groups : dict of str to SectionGroup
        Section groups by name (each drives the model parameter of the same name).
    design : Design or None
        Drives the groups' parameters; None without groups.
    path : pathlib.Path or None
        The parameterization file.
    geometry_path : pathlib.Path or None
        The geometry file it names.
    files : list of pathlib.Path
        Other files it read (a Plot3D lattice).
    specs : dict of str to (int, dict)
        Parameter name → ``(id(parameter), resolved table)``: what :func:`save_case` writes for
        parameters built from a file.
    selectors : dict of str to (int, dict)
        Parameter name → ``(id(parameter), table as written)``: the place selectors (``at``,
        ``station``, ``plane``, ...) a parameter was loaded with, which :func:`save_case` writes
        back so that the file still applies to a remeshed geometry.
    name, description : str
    """

    model: ShapeModel
    roles: dict[str, str] = field(default_factory=dict)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    groups: dict[str, Any] = field(default_factory=dict)
    design: Any = None
    path: Path | None = None
    geometry_path: Path | None = None
    files: list[Path] = field(default_factory=list)
    specs: dict[str, tuple[int, dict[str, Any]]] = field(default_factory=dict)
    selectors: dict[str, tuple[int, dict[str, Any]]] = field(default_factory=dict)
    name: str = ""
    description: str = ""
    baseline: Any = field(default=None, repr=False)

    # ------------------------------------------------------------------ files
    @property
    def sources(self) -> list[Path]:
        """Every file the case was read from (an output must not overwrite any of them)."""
        return [p for p in (self.path, self.geometry_path, *self.files) if p is not None]

    # ------------------------------------------------------------------ quantities
    def role(self, name: str) -> str:
        """Role of a parameter or group (``"constraint"`` unless said otherwise)."""
        return self.roles.get(name, "constraint")

    def quantities(self) -> list[Quantity]:
        """Every scalar: parameter components (groups excluded) then group inputs."""
        out = []
        targets = self.model.targets
        for p in self.model.parameters:
            if p.name in self.groups:
                continue
            for comp, value in zip(p.labels(), targets[p.name]):
                label = f"{p.name}.{comp}"
                lo, hi = self.bounds.get(label, (-np.inf, np.inf))
                out.append(Quantity(label, p.name, self.role(p.name), float(value), lo, hi))
        values = self.design.values if self.design is not None else {}
        for gname, group in self.groups.items():
            for label in group.inputs:
                lo, hi = self.bounds.get(label, (-np.inf, np.inf))
                out.append(Quantity(label, gname, self.role(gname), float(values[label]), lo, hi))
        return out

    def design_variables(self) -> list[Quantity]:
        """The quantities whose role is ``"design-variable"``."""
        return [q for q in self.quantities() if q.role == "design-variable"]

    def _components(self) -> dict[str, tuple[str, int]]:
        """Label of every parameter component (groups excluded) → (parameter, index)."""
        return {
            f"{p.name}.{c}": (p.name, i)
            for p in self.model.parameters
            if p.name not in self.groups
            for i, c in enumerate(p.labels())
        }

    def _names(self) -> list[str]:
        labels = [q.label for q in self.quantities()]
        plain = [p.name for p in self.model.parameters if p.name not in self.groups]
        return labels + plain + list(self.groups)

    def expand(self, names: Iterable[str]) -> list[str]:
        """Quantity labels of parameter names, labels and group names, in order, no repeats.

        Raises
        ------
        InputError
            An unknown name (the message suggests close ones).
        """
        by_param: dict[str, list[str]] = {}
        for q in self.quantities():
            by_param.setdefault(q.parameter, []).append(q.label)
        labels = {q.label for q in self.quantities()}
        out: list[str] = []
        for name in names:
            if name in labels:
                new = [name]
            elif name in by_param:
                new = by_param[name]
            else:
                raise InputError(
                    f"unknown parameter or quantity {name!r}" + suggest(name, self._names())
                )
            out += [n for n in new if n not in out]
        return out

    # ------------------------------------------------------------------ targets
    def set(self, assignments: Mapping[str, float | Sequence[float]]) -> None:
        """Set targets and group inputs; all validated first, nothing changes on error.

        Parameters
        ----------
        assignments : mapping
            Quantity label → number; a parameter's name → a number (one-component parameters,
            and residual parameters that broadcast) or one number per component.

        Raises
        ------
        InputError
            An unknown name, a group named without its input, a value of the wrong size or
            not finite.
        """
        model = self.model
        params = {p.name: p for p in model.parameters if p.name not in self.groups}
        targets = {n: t.copy() for n, t in model.targets.items() if n in params}
        changed: set[str] = set()
        inputs: dict[str, float] = {}
        group_inputs = {i for g in self.groups.values() for i in g.inputs}
        components = self._components()
        for key, value in assignments.items():
            if key in params:
                targets[key] = params[key].check_target(value)
                changed.add(key)
                continue
            if key in group_inputs:
                inputs[key] = _scalar(key, value)
                continue
            if key in self.groups:
                raise InputError(
                    f"{key!r} is a section group: set one of its inputs, "
                    f"{', '.join(self.groups[key].inputs)}"
                )
            if key in components:
                pname, index = components[key]
                targets[pname][index] = _scalar(key, value)
                changed.add(pname)
                continue
            raise InputError(f"unknown parameter or quantity {key!r}" + suggest(key, self._names()))
        new = {n: params[n].check_target(targets[n]) for n in changed}
        if inputs:
            self.design.set(inputs)
        model.set_targets(new)

    # ------------------------------------------------------------------ solve
    def solve(self, **options: Any) -> SolveResult:
        """Solve for the current targets and group inputs (see :meth:`ShapeModel.solve`)."""
        if self.design is not None:
            return self.design.solve(**options)
        return self.model.solve(**options)

    def sensitivities(self, names: Iterable[str] | None = None) -> tuple[list[str], NDArray]:
        """Exact surface sensitivities to quantities, at the current solution.

        Parameters
        ----------
        names : iterable of str, optional
            Parameter names, quantity labels or group names; default the design variables,
            or every quantity when there are none.

        Returns
        -------
        labels : list of str
            One per column.
        (n d, k) ndarray
            Row ``i * d + j`` is coordinate ``j`` of vertex ``i``.
        """
        if names is None:
            labels = [q.label for q in self.design_variables()] or [
                q.label for q in self.quantities()
            ]
        else:
            labels = self.expand(names)
        model = self.model
        n, d = model.points.shape
        out = np.zeros((n * d, len(labels)))
        group_inputs = {i for g in self.groups.values() for i in g.inputs}
        direct = [i for i, lab in enumerate(labels) if lab not in group_inputs]
        driven = [i for i, lab in enumerate(labels) if lab in group_inputs]
        if direct:
            components = self._components()
            names_needed = list(dict.fromkeys(components[labels[i]][0] for i in direct))
            S = model.sensitivities(names_needed)
            sizes = {p.name: p.size for p in model.parameters}
            start = dict(zip(names_needed, np.cumsum([0] + [sizes[n] for n in names_needed])))
            for i in direct:
                pname, index = components[labels[i]]
                out[:, i] = S[:, start[pname] + index]
        if driven:
            out[:, driven] = self.design.sensitivities([labels[i] for i in driven])
        return labels, out


def _scalar(key: str, value: Any) -> float:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size != 1:
        raise InputError(f"{key!r} takes one number, got {arr.size}")
    if not np.isfinite(arr[0]):
        raise InputError(f"{key!r}: value {value!r} is not finite")
    return float(arr[0])

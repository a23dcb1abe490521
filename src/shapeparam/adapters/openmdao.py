r"""OpenMDAO components over a :class:`~shapeparam.dv.DesignProblem` (extra ``openmdao``).

Inputs are the design variables (one input per design variable, its size), outputs each point
set's deformed coordinates ``(n, d)`` and each geometric constraint's values.  The component
registers the design variables (bounds, ``ref = 1/scale``) and the constraints (bounds) with
the driver unless told not to.

* :class:`ShapeComp` declares exact partials, sparse (``rows``/``cols``) where the structure
  allows (:mod:`shapeparam.dv.sparsity`), dense for the constraints.
* :class:`ShapeJacVecComp` is matrix-free (``compute_jacvec_product``): forward mode is one
  apply per point set, reverse one transpose apply — for large meshes.

OpenMDAO names may not contain ``.``; a design variable ``tip.ry`` is the input ``tip:ry``
(:func:`om_name`).  ``compute`` and the partials at the same inputs share one solve.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dv.problem import DesignProblem
from ..dv.sparsity import structure, values
from ..errors import InputError
from . import require

__all__ = ["ShapeComp", "ShapeJacVecComp", "om_name"]  # noqa: F822 - built on first use


def om_name(name: str) -> str:
    """An OpenMDAO-safe variable name (``.`` → ``:``, spaces → ``_``)."""
    return name.replace(".", ":").replace(" ", "_")


def _finite_or_none(a: np.ndarray) -> np.ndarray | float | None:
    """OpenMDAO bounds: None when unbounded, a scalar when uniform, else an array."""
    if not np.isfinite(a).any():
        return None
    arr = np.where(np.isfinite(a), a, np.sign(a) * 1e30)
    return float(arr[0]) if np.all(arr == arr[0]) else arr


def _uniform(a: np.ndarray) -> np.ndarray | float:
    return float(a[0]) if np.all(a == a[0]) else a


_CLASSES = ("ShapeComp", "ShapeJacVecComp")


def __getattr__(name: str) -> Any:
    """``ShapeComp`` and ``ShapeJacVecComp`` are built on first use, so that this module imports
    without OpenMDAO; without it they raise :class:`~shapeparam.adapters.MissingExtraError`
    naming the ``openmdao`` extra."""
    if name in _CLASSES:
        classes = _build()
        globals().update(classes)
        return classes[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _build() -> dict[str, type]:
    om = require("openmdao.api", "openmdao", "the OpenMDAO component")

    class _Base(om.ExplicitComponent):
        def initialize(self) -> None:
            self.options.declare(
                "problem",
                types=DesignProblem,
                recordable=False,
                desc="the shapeparam DesignProblem",
            )
            self.options.declare(
                "point_sets",
                default=None,
                allow_none=True,
                desc="point sets to output (default all)",
            )
            self.options.declare(
                "constraints",
                default=None,
                allow_none=True,
                desc="geometric constraints to output (default all)",
            )
            self.options.declare("add_design_vars", default=True, types=bool)
            self.options.declare("add_constraints", default=True, types=bool)

        # ------------------------------------------------------------------ set-up
        def setup(self) -> None:
            pb: DesignProblem = self.options["problem"]
            self._pb = pb
            sets = self.options["point_sets"]
            self._sets = list(pb.point_sets) if sets is None else list(sets)
            for s in self._sets:
                pb.point_set(s)
            cons = self.options["constraints"]
            self._cons = list(pb.constraints) if cons is None else list(cons)
            for c in self._cons:
                pb.constraint_names([c])
            if not pb.dv.size:
                raise InputError("the design problem has no design variables")
            for var in pb.dv:
                name = om_name(var.name)
                self.add_input(
                    name, val=var.x0.copy(), desc=f"shapeparam {var.kind} design variable"
                )
                if self.options["add_design_vars"]:
                    self.add_design_var(
                        name,
                        lower=_finite_or_none(var.lower),
                        upper=_finite_or_none(var.upper),
                        ref=1.0 / var.scale,
                    )
            for s in self._sets:
                self.add_output(
                    om_name(s), val=pb.point_set(s).points0.copy(), desc="deformed coordinates"
                )
            for c in self._cons:
                con = pb.constraints[c]
                self.add_output(om_name(c), val=np.zeros(con.size), desc="geometric constraint")
                lo, hi = pb.constraint_bounds(c)
                if self.options["add_constraints"] and (
                    np.isfinite(lo).any() or np.isfinite(hi).any()
                ):
                    self.add_constraint(
                        om_name(c),
                        lower=_finite_or_none(lo),
                        upper=_finite_or_none(hi),
                        ref=1.0 / pb.constraint_scale(c),
                    )

        def _x(self, inputs: Any) -> np.ndarray:
            return np.concatenate(
                [np.asarray(inputs[om_name(v.name)]).ravel() for v in self._pb.dv]
            )

        def compute(self, inputs: Any, outputs: Any) -> None:
            pb = self._pb
            x = self._x(inputs)
            for s in self._sets:
                outputs[om_name(s)] = pb.points(x, s, copy=False)  # OpenMDAO copies
            if self._cons:
                vals = pb.constraint_values(x, self._cons)
                for c in self._cons:
                    outputs[om_name(c)] = vals[c]

    class ShapeComp(_Base):
        """Explicit component with exact, sparse-where-possible partials.

        Options
        -------
        problem : DesignProblem
        point_sets, constraints : list of str or None
            What to output (default all).
        add_design_vars, add_constraints : bool
            Register them with the driver (default True).
        """

        def setup_partials(self) -> None:
            pb = self._pb
            self._structure = {s: structure(pb, s) for s in self._sets}
            for s, st in self._structure.items():
                for var in pb.dv:
                    if st.rows[var.name].size:
                        self.declare_partials(
                            om_name(s),
                            om_name(var.name),
                            rows=st.rows[var.name],
                            cols=st.cols[var.name],
                        )
            for c in self._cons:
                self.declare_partials(om_name(c), [om_name(v.name) for v in pb.dv])

        def compute_partials(self, inputs: Any, partials: Any) -> None:
            pb = self._pb
            x = self._x(inputs)
            sl = pb.dv.slices()
            for s, st in self._structure.items():
                data = values(pb, x, st)
                for var in pb.dv:
                    if st.rows[var.name].size:
                        partials[om_name(s), om_name(var.name)] = data[var.name]
            for c in self._cons:
                J = pb.constraint_jacobian(x, c)
                for var in pb.dv:
                    partials[om_name(c), om_name(var.name)] = J[:, sl[var.name]]

    class ShapeJacVecComp(_Base):
        """Matrix-free explicit component: ``compute_jacvec_product`` with one apply (forward) or
        one transpose apply (reverse) per point set.  Options as :class:`ShapeComp`."""

        def compute_jacvec_product(
            self, inputs: Any, d_inputs: Any, d_outputs: Any, mode: str
        ) -> None:
            pb = self._pb
            x = self._x(inputs)
            sl = pb.dv.slices()
            names = [(v.name, om_name(v.name)) for v in pb.dv]
            if mode == "fwd":
                dx = np.zeros(pb.dv.size)
                for name, key in names:
                    if key in d_inputs:
                        dx[sl[name]] = np.asarray(d_inputs[key]).ravel()
                for s in self._sets:
                    if om_name(s) in d_outputs:
                        d_outputs[om_name(s)] += pb.jvp(dx, x, s)
                for c in self._cons:
                    if om_name(c) in d_outputs:
                        d_outputs[om_name(c)] += pb.constraint_jvp(dx, x, c)
                return
            g = np.zeros(pb.dv.size)
            for s in self._sets:
                if om_name(s) in d_outputs:
                    g += pb.vjp(np.asarray(d_outputs[om_name(s)]), x, s)
            for c in self._cons:
                if om_name(c) in d_outputs:
                    g += pb.constraint_vjp(np.asarray(d_outputs[om_name(c)]), x, c)
            for name, key in names:
                if key in d_inputs:
                    d_inputs[key] += g[sl[name]]

    for cls in (ShapeComp, ShapeJacVecComp):
        cls.__module__ = __name__
        cls.__qualname__ = cls.__name__
    return {"ShapeComp": ShapeComp, "ShapeJacVecComp": ShapeJacVecComp}

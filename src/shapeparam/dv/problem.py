r"""A design problem: the flat design vector ``x`` → deformation → point sets and constraints.

:class:`DesignProblem` is what an optimizer talks to.  It owns

* a :class:`~shapeparam.dv.variables.DesignVector` — shape-parameter targets, derived design
  variables of a :class:`~shapeparam.core.design.Design`, local control-point displacements;
* named :class:`~shapeparam.core.pointset.PointSet` s embedded in the same deformation (the
  model's surface is ``"surface"``);
* named geometric constraints (:mod:`shapeparam.geomcon`) with bounds.

Every query takes ``x`` (default: the last :meth:`set_x`) and its answer depends on ``x`` only:
the targets not driven by ``x`` are the ones the model had when the problem was made, and a
nonlinear solve restarts from the baseline, so an optimizer or a pool of workers may call in any
order.  The last solved state is cached; asking for derivatives at the same ``x`` costs no solve.

Derivatives, with ``G = dD/dx`` ``(N, n_x)`` (``N = n_control d``):

.. math::  \frac{dD}{dx} = \Big[\; \frac{dD}{dX}\big|_{\text{params}} \;\Big|\;
           \frac{dD}{dX}\frac{dX}{dθ} \;\Big|\; L \;\Big],\qquad
           \frac{dQ}{dx} = (W_Q \otimes I_d)\,G,\qquad
           \frac{dg}{dx} = \frac{dg}{dP}\,(S W\otimes I_d)\,G .
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..core.deformer import expand_basis
from ..core.design import Design
from ..core.model import ShapeModel
from ..core.pointset import PointSet
from ..core.result import SolveResult
from ..errors import InputError
from ..geomcon.base import GeometricConstraint
from .local import LocalSelection, select_controls
from .variables import DesignVariable, DesignVector

__all__ = ["SURFACE", "DesignProblem", "Evaluation"]

#: Name of the model's own surface as a point set.
SURFACE = "surface"


@dataclass
class Evaluation:
    """The state at one design vector (cached by the problem).

    Attributes
    ----------
    x : (n_x,) ndarray
    D : (n_control, d) ndarray
        Total control displacements (solved + local).
    result : SolveResult or None
        The model's solve (None without model-driven design variables).
    """

    x: NDArray
    D: NDArray
    result: SolveResult | None
    G: NDArray | None = None
    points: dict[str, NDArray] = field(default_factory=dict)


@dataclass
class _Block:
    """One block of a constraint's support points."""

    source: str
    start: int  # first support row
    stop: int
    P0: NDArray | None = None  # (k, d) at rest; None for a whole point set
    SW: sps.csr_array | None = None  # (k, n_control)
    SWx: sps.csr_array | None = None  # (k d, N)


@dataclass
class _Constraint:
    con: GeometricConstraint
    lower: NDArray
    upper: NDArray
    scale: NDArray
    blocks: list[_Block]


class DesignProblem:
    """Design vector, point sets and geometric constraints around one shape model.

    Parameters
    ----------
    model : ShapeModel
        The parameterization.
    design : Design, optional
        Derived design variables over ``model`` (its free variables can become design
        variables).
    bounds : {"raise", "clip"}
        Policy for a design vector outside the bounds (see :mod:`shapeparam.dv.variables`).

    Examples
    --------
    >>> import numpy as np, shapeparam as sp
    >>> foil = sp.airfoil.naca4("0012", n=61)
    >>> model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
    >>> _ = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    >>> problem = DesignProblem(model)
    >>> _ = problem.add_parameter_dv("top", lower=0.0, upper=0.2)
    >>> T = problem.points([0.08])
    >>> bool(abs(T[foil.nearest((0.4, 0.06)), 1] - 0.08) < 1e-12)
    True
    """

    def __init__(
        self, model: ShapeModel, design: Design | None = None, *, bounds: str = "raise"
    ) -> None:
        if not isinstance(model, ShapeModel):
            raise InputError(f"`model` must be a ShapeModel, got {type(model)!r}")
        if design is not None and (not isinstance(design, Design) or design.model is not model):
            raise InputError("`design` must be a Design over the same model")
        self.model = model
        self.design = design
        self.dv = DesignVector(bounds=bounds)
        self._base_targets = model.targets
        self._point_sets: dict[str, PointSet] = {
            SURFACE: PointSet(SURFACE, model.embedding, model.deformer.dim)
        }
        self._constraints: dict[str, _Constraint] = {}
        self._local: dict[str, LocalSelection] = {}
        self._state: Evaluation | None = None
        self._structures: dict[str, Any] = {}  # sparsity of d(points)/dx, per point set
        self._x: NDArray | None = None
        self._solved = False

    @classmethod
    def from_case(cls, case: Any, *, bounds: str = "raise") -> DesignProblem:
        """A problem whose design variables are a case's ``design-variable`` quantities, with
        the case's bounds (parameter components become one design variable per parameter)."""
        problem = cls(case.model, case.design, bounds=bounds)
        by_param: dict[str, list[Any]] = {}
        for q in case.design_variables():
            by_param.setdefault(q.parameter, []).append(q)
        for pname, qs in by_param.items():
            if pname in getattr(case, "groups", {}):
                for q in qs:
                    problem.add_design_dv(q.label, lower=q.lower, upper=q.upper)
            else:
                p = case.model[pname]
                if len(qs) != p.size:
                    raise InputError(
                        f"parameter {pname!r}: only some components are design "
                        "variables; give them all or none"
                    )
                problem.add_parameter_dv(
                    pname, lower=[q.lower for q in qs], upper=[q.upper for q in qs]
                )
        return problem

    # ------------------------------------------------------------------ design variables
    def _check_open(self, what: str) -> None:
        if self._solved:
            raise InputError(
                f"{what} after a solve: add design variables and point sets "
                "before the first evaluation"
            )

    def add_parameter_dv(
        self,
        name: str,
        *,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        scale: ArrayLike = 1.0,
        dv_name: str | None = None,
    ) -> DesignVariable:
        """Make a shape parameter's target (all its components) a design variable.

        Raises
        ------
        InputError
            Unknown parameter, a parameter some design map drives, a name used twice, bad
            bounds; or the problem has already been evaluated.
        """
        self._check_open(f"design variable {dv_name or name!r} added")
        p = self.model[name]
        self._check_parameters()
        if self.design is not None and p.name in self.design.driven():
            raise InputError(
                f"parameter {p.name!r} is driven by the design maps; "
                "use its design variables instead"
            )
        if any(v.kind == "parameter" and v.source == p.name for v in self.dv):
            raise InputError(f"parameter {p.name!r} is already a design variable")
        labels = tuple(f"{p.name}.{c}" for c in p.labels())
        var = DesignVariable(
            dv_name or p.name, "parameter", self._base_targets[p.name], lower, upper, scale, labels
        )
        return self.dv.add(var)

    def add_design_dv(
        self,
        name: str,
        *,
        lower: float | None = None,
        upper: float | None = None,
        scale: float = 1.0,
    ) -> DesignVariable:
        """Make a free variable of the :class:`Design` a design variable."""
        self._check_open(f"design variable {name!r} added")
        if self.design is None:
            raise InputError(f"design variable {name!r}: this problem has no Design")
        if name not in self.design.variables:
            raise InputError(
                f"unknown design variable {name!r}; Design variables: "
                f"{', '.join(self.design.variables) or 'none'}"
            )
        var = DesignVariable(
            name, "design", [self.design.values[name]], lower, upper, scale, (name,)
        )
        return self.dv.add(var)

    def add_local_dv(
        self,
        name: str,
        *,
        axis: str | int | Sequence[str | int] = "y",
        indices: ArrayLike | None = None,
        ranges: Sequence[tuple[int, int] | None] | None = None,
        region: tuple[ArrayLike, ArrayLike] | None = None,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        scale: ArrayLike = 1.0,
    ) -> DesignVariable:
        """Control-point displacements as design variables (see :mod:`shapeparam.dv.local`);
        start value zero."""
        self._check_open(f"design variable {name!r} added")
        sel = select_controls(
            self.model.deformer, axis=axis, indices=indices, ranges=ranges, region=region
        )
        var = DesignVariable(
            name, "local", np.zeros(sel.size), lower, upper, scale, sel.labels(name)
        )
        self.dv.add(var)
        self._local[name] = sel
        return var

    # ------------------------------------------------------------------ point sets
    @property
    def point_sets(self) -> dict[str, PointSet]:
        """The point sets by name (``"surface"`` first)."""
        return dict(self._point_sets)

    def add_point_set(self, name: str, points: ArrayLike) -> PointSet:
        """Embed a point set ``(n, d)`` given in the baseline configuration.

        Raises
        ------
        InputError
            A name used twice, bad points, or the problem has already been evaluated.
        EmbeddingError
            A point outside a clamped lattice whose outside policy is ``"error"``.
        """
        if name in self._point_sets:
            raise InputError(f"a point set named {name!r} already exists")
        self._check_open(f"point set {name!r} added")
        ps = PointSet.embed(name, self.model.deformer, points)
        self._point_sets[name] = ps
        return ps

    def point_set(self, name: str) -> PointSet:
        """The point set ``name``."""
        try:
            return self._point_sets[name]
        except KeyError:
            raise InputError(
                f"unknown point set {name!r}; point sets: {', '.join(self._point_sets)}"
            ) from None

    # ------------------------------------------------------------------ constraints
    def add_constraint(
        self,
        name: str,
        constraint: GeometricConstraint,
        *,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        scale: ArrayLike = 1.0,
    ) -> GeometricConstraint:
        """Add a geometric constraint the optimizer sees, with bounds ``lower <= g <= upper``.

        Raises
        ------
        InputError
            A name used twice, an unknown point set, a support matrix of the wrong width.
        """
        if not isinstance(constraint, GeometricConstraint):
            raise InputError(
                f"constraint {name!r}: expected a GeometricConstraint, got {type(constraint)!r}"
            )
        if name in self._constraints:
            raise InputError(f"a constraint named {name!r} already exists")
        d = self.model.deformer.dim
        blocks, P0s, start = [], [], 0
        for src, S in constraint.sources:
            ps = self.point_set(src)
            if S is None:
                blocks.append(_Block(src, start, start + ps.n_points))
                P0s.append(ps.points0)
                start += ps.n_points
                continue
            S = sps.csr_array(S)
            if S.shape[1] != ps.n_points:
                raise InputError(
                    f"constraint {name!r}: support matrix has {S.shape[1]} columns "
                    f"for point set {src!r} of {ps.n_points} points"
                )
            used = np.unique(S.indices)
            Sc = S[:, used]
            SW = sps.csr_array(Sc @ ps.embedding.rows(used))
            b = _Block(
                src,
                start,
                start + S.shape[0],
                np.asarray(Sc @ ps.points0[used]),
                SW,
                expand_basis(SW, d),
            )
            blocks.append(b)
            P0s.append(b.P0)
            start += S.shape[0]
        P0 = np.concatenate(P0s) if P0s else np.zeros((0, d))
        constraint.name = name
        constraint.bind(P0)
        m = constraint.size
        try:  # the same checks as a design variable's bounds and scale
            var = DesignVariable(name, "design", np.zeros(m), lower, upper, scale)
        except InputError as exc:
            raise InputError(str(exc).replace("design variable", "constraint", 1)) from None
        self._constraints[name] = _Constraint(constraint, var.lower, var.upper, var.scale, blocks)
        return constraint

    @property
    def constraints(self) -> dict[str, GeometricConstraint]:
        """The geometric constraints by name."""
        return {n: c.con for n, c in self._constraints.items()}

    def constraint_bounds(self, name: str) -> tuple[NDArray, NDArray]:
        """``(lower, upper)`` of constraint ``name``."""
        c = self._entry(name)
        return c.lower.copy(), c.upper.copy()

    def constraint_scale(self, name: str) -> NDArray:
        """Optimizer scaling of constraint ``name``."""
        return self._entry(name).scale.copy()

    def _entry(self, name: str) -> _Constraint:
        try:
            return self._constraints[name]
        except KeyError:
            raise InputError(
                f"unknown constraint {name!r}; constraints: "
                f"{', '.join(self._constraints) or 'none'}"
            ) from None

    # ------------------------------------------------------------------ state
    @property
    def x(self) -> NDArray:
        """The current design vector (``x0`` until :meth:`set_x`)."""
        return self.dv.x0 if self._x is None else self._x.copy()

    def set_x(self, x: ArrayLike) -> NDArray:
        """Set the current design vector; returns the deformed surface ``(n, d)``."""
        state = self.evaluate(x)
        self._x = state.x.copy()
        return self._points(state, SURFACE).copy()

    def set_values(self, values: Mapping[str, ArrayLike]) -> NDArray:
        """Like :meth:`set_x` with ``{design-variable name: values}`` (others unchanged)."""
        return self.set_x(self.dv.from_dict(values, base=self.x))

    def _check_parameters(self) -> None:
        if list(self._base_targets) != self.model.names:
            raise InputError(
                "the model's parameters changed after the design problem was made (it holds "
                f"{', '.join(self._base_targets) or 'none'}; the model now has "
                f"{', '.join(self.model.names) or 'none'}): make the problem after the parameters"
            )

    def _targets(self, x: NDArray) -> dict[str, NDArray]:
        targets = {n: t.copy() for n, t in self._base_targets.items()}
        sl = self.dv.slices()
        theta = {}
        for var in self.dv:
            if var.kind == "parameter":
                targets[var.source] = x[sl[var.name]]
            elif var.kind == "design":
                theta[var.name] = float(x[sl[var.name]][0])
        if self.design is not None:
            targets.update(self.design.targets(theta))
        return targets

    def _linear(self) -> bool:
        """Linear parameters and a quadratic energy: the solve does not depend on the state."""
        model = self.model
        return all(p.linear for p in model.parameters) and model.energy.is_quadratic

    def _model_driven(self) -> bool:
        return any(v.kind != "local" for v in self.dv)

    def evaluate(self, x: ArrayLike | None = None) -> Evaluation:
        """Solve at ``x`` (default the current design vector); the answer depends on ``x`` only.

        Raises
        ------
        InputError
            A design vector of the wrong length, with NaN, or out of bounds (policy
            ``"raise"``); nothing is changed.
        SolveError
            From the model.
        """
        xx = self.x if x is None else self.dv.check(x)
        st = self._state
        if st is not None and st.x.shape == xx.shape and np.array_equal(st.x, xx):
            return st
        model = self.model
        self._check_parameters()
        targets = self._targets(xx)
        if not self._linear():
            model.reset()  # a nonlinear solve starts from the current shape: start from rest
        result = model.solve(targets)
        D = result.D.copy()
        sl = self.dv.slices()
        for name, sel in self._local.items():
            D.reshape(-1)[sel.flat] += xx[sl[name]]
        state = Evaluation(xx, D, result)
        if not self._local:
            state.points[SURFACE] = result.points
        self._state = state
        self._solved = True
        return state

    # ------------------------------------------------------------------ point-set outputs
    def _points(self, state: Evaluation, name: str) -> NDArray:
        if name not in state.points:
            state.points[name] = self.point_set(name).apply(state.D)
        return state.points[name]

    def points(
        self,
        x: ArrayLike | None = None,
        of: str = SURFACE,
        *,
        copy: bool = True,
    ) -> NDArray:
        """Deformed coordinates ``(n, d)`` of point set ``of`` at ``x`` (``copy=False``: the
        cached array itself, read-only by contract)."""
        ps = self.point_set(of)
        P = self._points(self.evaluate(x), ps.name)
        return P.copy() if copy else P

    def dD_dx(self, x: ArrayLike | None = None) -> NDArray:
        """``G = dD/dx`` ``(n_control d, n_x)``: exact derivative of the flattened control
        displacements."""
        state = self.evaluate(x)
        if state.G is not None:
            return state.G
        model = self.model
        N = model.deformer.n_dof
        G = np.zeros((N, self.dv.size))
        sl = self.dv.slices()
        gain = model.gain() if self._model_driven() else None
        msl = model.slices()
        design_vars = [v.name for v in self.dv if v.kind == "design"]
        if design_vars:
            theta = {n: float(state.x[sl[n]][0]) for n in design_vars}
            dXdt = self.design.jacobian(design_vars, values=theta)
            Gd = gain @ dXdt
            for k, n in enumerate(design_vars):
                G[:, sl[n].start] = Gd[:, k]
        for var in self.dv:
            if var.kind == "parameter":
                G[:, sl[var.name]] = gain[:, msl[var.source]]
            elif var.kind == "local":
                sel = self._local[var.name]
                G[sel.flat, np.arange(sl[var.name].start, sl[var.name].stop)] = 1.0
        state.G = G
        return G

    def jacobian(
        self, x: ArrayLike | None = None, of: str = SURFACE, *, sparse: bool = False
    ) -> NDArray | sps.csr_array:
        """``d(points)/dx`` ``(n d, n_x)`` of point set ``of``; row ``i d + j`` is coordinate
        ``j`` of point ``i``.

        ``sparse=True`` returns a csr array holding only the entries the structure allows
        (:mod:`shapeparam.dv.sparsity`: coordinates a variable does not move, points outside a
        local variable's control support).
        """
        ps = self.point_set(of)
        if not sparse:
            return ps.fields(self.dD_dx(x))
        from .sparsity import structure, values

        xx = self.x if x is None else self.dv.check(x)
        st = self._structures.get(of)
        if st is None:
            st = self._structures[of] = structure(self, of)
        data = values(self, xx, st)
        sl = self.dv.slices()
        rows = np.concatenate([st.rows[v.name] for v in self.dv])
        cols = np.concatenate([st.cols[v.name] + sl[v.name].start for v in self.dv])
        vals = np.concatenate([np.asarray(data[v.name]) for v in self.dv])
        return sps.csr_array((vals, (rows, cols)), shape=(ps.n_points * ps.dim, self.dv.size))

    def jvp(self, dx: ArrayLike, x: ArrayLike | None = None, of: str = SURFACE) -> NDArray:
        """Motion of point set ``of`` ``(n, d)`` along a design direction ``dx`` ``(n_x,)``:
        one apply."""
        v = self._direction(dx)
        return self.point_set(of).jvp(self.dD_dx(x) @ v)

    def vjp(self, dJ_dP: ArrayLike, x: ArrayLike | None = None, of: str = SURFACE) -> NDArray:
        """``dJ/dx = (dP/dx)ᵀ dJ/dP`` ``(n_x,)`` for a per-point gradient ``dJ_dP`` ``(n, d)``
        of point set ``of`` (e.g. an adjoint solver's surface sensitivities): one transpose
        apply."""
        ps = self.point_set(of)
        gD = ps.vjp(dJ_dP).reshape(-1)
        return self.dD_dx(x).T @ gD

    def _direction(self, dx: ArrayLike) -> NDArray:
        v = np.asarray(dx, dtype=np.float64).reshape(-1)
        if v.size != self.dv.size or not np.isfinite(v).all():
            raise InputError(
                f"a design direction must have {self.dv.size} finite entries, got {v.size}"
            )
        return v

    # ------------------------------------------------------------------ constraint outputs
    def _support(self, c: _Constraint, state: Evaluation) -> NDArray:
        parts = []
        for b in c.blocks:
            if b.SW is None:
                parts.append(self._points(state, b.source))
            else:
                parts.append(b.P0 + np.asarray(b.SW @ state.D))
        return np.concatenate(parts)

    def _pullback(self, c: _Constraint, Jg: sps.csr_array) -> sps.csr_array:
        """``dg/dD`` ``(size, N)`` from ``dg/dP`` ``(size, k d)``: sparse rows through the
        support matrices, one transpose apply per value for whole point sets."""
        d = self.model.deformer.dim
        Jg = sps.csc_array(Jg)
        out = sps.csr_array((Jg.shape[0], self.model.deformer.n_dof))
        for b in c.blocks:
            Jb = sps.csr_array(Jg[:, b.start * d : b.stop * d])
            if b.SWx is not None:
                out = out + sps.csr_array(Jb @ b.SWx)
                continue
            ps = self.point_set(b.source)
            rows = [
                ps.vjp(Jb[[r]].toarray().reshape(-1, d)).reshape(-1) for r in range(Jb.shape[0])
            ]
            out = out + sps.csr_array(np.array(rows))
        return sps.csr_array(out)

    def local_selection(self, name: str) -> LocalSelection:
        """The controls and axes of local design variable ``name``."""
        try:
            return self._local[name]
        except KeyError:
            raise InputError(
                f"{name!r} is not a local design variable; local variables: "
                f"{', '.join(self._local) or 'none'}"
            ) from None

    def constraint_names(self, names: Iterable[str] | None = None) -> list[str]:
        """The given constraint names, checked (default every constraint, in order)."""
        return self._names(names)

    def _names(self, names: Iterable[str] | None) -> list[str]:
        if names is None:
            return list(self._constraints)
        out = list(names)
        for n in out:
            self._entry(n)
        return out

    def constraint_values(
        self, x: ArrayLike | None = None, names: Iterable[str] | None = None
    ) -> dict[str, NDArray]:
        """Values of the geometric constraints at ``x``, by name."""
        state = self.evaluate(x)
        out = {}
        for n in self._names(names):
            c = self._constraints[n]
            out[n] = c.con.value(self._support(c, state))
        return out

    def constraint_jacobian(
        self,
        x: ArrayLike | None = None,
        name: str = "",
    ) -> NDArray:
        """Exact ``dg/dx`` ``(size, n_x)`` of constraint ``name`` at ``x``."""
        c = self._entry(name)
        state = self.evaluate(x)
        Jg = c.con.jacobian(self._support(c, state))
        return np.asarray(self._pullback(c, Jg) @ self.dD_dx(x))

    def constraint_dD(self, x: ArrayLike | None = None, name: str = "") -> sps.csr_array:
        """``dg/dD`` ``(size, n_control d)`` sparse, at ``x`` (for matrix-free products)."""
        c = self._entry(name)
        state = self.evaluate(x)
        return self._pullback(c, c.con.jacobian(self._support(c, state)))

    def constraint_jvp(self, dx: ArrayLike, x: ArrayLike | None = None, name: str = "") -> NDArray:
        """``(dg/dx) dx`` ``(size,)``."""
        return self.constraint_dD(x, name) @ (self.dD_dx(x) @ self._direction(dx))

    def constraint_vjp(self, w: ArrayLike, x: ArrayLike | None = None, name: str = "") -> NDArray:
        """``(dg/dx)ᵀ w`` ``(n_x,)`` for ``w`` ``(size,)``."""
        J = self.constraint_dD(x, name)
        wv = np.asarray(w, dtype=np.float64).reshape(-1)
        if wv.size != J.shape[0]:
            raise InputError(f"constraint {name!r}: the weights need {J.shape[0]} entries")
        return self.dD_dx(x).T @ (J.T @ wv)

    def describe(self) -> dict[str, Any]:
        """A JSON-able summary."""
        return {
            "design_variables": [{"name": v.name, "kind": v.kind, "size": v.size} for v in self.dv],
            "point_sets": {n: ps.n_points for n, ps in self._point_sets.items()},
            "constraints": {n: c.con.size for n, c in self._constraints.items()},
        }

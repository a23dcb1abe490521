r"""Derived design variables: named scalars ``θ`` that set shape-parameter targets ``X(θ)``.

The engine solves for targets ``X`` of its shape parameters; a designer or an optimizer often
wants to work one level up — a section's twist, a wing's span, a winglet's height — each of which
moves many targets at once.  A :class:`Design` composes small differentiable maps
(:class:`DesignMap`) from named scalar *design variables* to targets, with the exact jacobian
``dX/dθ`` propagated by the chain rule, so that

.. math::  \frac{dT}{dθ} = \frac{dT}{dX}\,\frac{dX}{dθ}, \qquad
           \frac{dJ}{dθ} = \Big(\frac{dX}{dθ}\Big)^{\mathsf T}
                           \Big(\frac{dT}{dX}\Big)^{\mathsf T}\frac{dJ}{dT}.

Maps form a directed acyclic graph of named quantities: a map's *inputs* are scalar names; its
*outputs* are either shape parameters of the model (a block of targets of the parameter's size)
or new scalar names that later maps read.  An input nobody produces is a *free* design variable
(:attr:`Design.variables`), with a default value the map proposes.  The model itself knows
nothing about any of this: a :class:`Design` only calls :meth:`ShapeModel.solve` with targets and
reads :meth:`ShapeModel.gain`.

Examples
--------
A "thickness" variable that moves two pilot points symmetrically:

>>> import numpy as np, shapeparam as sp
>>> foil = sp.airfoil.naca4("0012", n=61)
>>> model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
>>> up, lo = sp.airfoil.station(foil, 0.3)
>>> _ = model.add(sp.PilotPoint(up, components="y"), name="up")
>>> _ = model.add(sp.PilotPoint(lo, components="y"), name="lo")
>>> y0 = foil.points[[up, lo], 1]
>>> half = LinearMap(["t"], [("up", 1), ("lo", 1)], [[0.5], [-0.5]], offset=y0,
...                  defaults={"t": 0.0})
>>> design = Design(model)
>>> _ = design.add(half)
>>> res = design.solve({"t": 0.02})
>>> bool(np.allclose(res.points[[up, lo], 1], y0 + [0.01, -0.01]))
True
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .model import ShapeModel
from .result import SolveResult

__all__ = ["Design", "DesignMap", "LinearMap"]


class DesignMap(ABC):
    """A differentiable map from named scalar inputs to named outputs.

    Subclasses define :attr:`inputs`, :attr:`outputs`, :meth:`evaluate` and :meth:`jacobian`.
    Outputs are ``(name, size)`` pairs: a model shape parameter (its whole target vector) or a
    scalar quantity (size 1) that other maps read as an input.
    """

    @property
    @abstractmethod
    def inputs(self) -> tuple[str, ...]:
        """Names of the scalar inputs, in the order of ``x``."""

    @property
    @abstractmethod
    def outputs(self) -> tuple[tuple[str, int], ...]:
        """``(name, size)`` of each output block, in the order of :meth:`evaluate`."""

    def defaults(self) -> dict[str, float]:
        """Default values of inputs that end up free design variables (missing ones: 0)."""
        return {}

    @abstractmethod
    def evaluate(self, x: NDArray) -> NDArray:
        """Concatenated outputs ``(q,)`` at inputs ``x`` ``(p,)``."""

    @abstractmethod
    def jacobian(self, x: NDArray) -> NDArray:
        """Exact derivatives ``(q, p)`` of :meth:`evaluate` at ``x`` ``(p,)``."""

    @property
    def output_size(self) -> int:
        """Total length ``q`` of the outputs."""
        return int(sum(size for _, size in self.outputs))


class LinearMap(DesignMap):
    """``y = A x + offset``: the simplest design map (and a reference in tests).

    Parameters
    ----------
    inputs : sequence of str
        Input names (``p`` of them).
    outputs : sequence of (str, int)
        Output blocks, sizes summing to ``q``.
    matrix : (q, p) array_like
    offset : (q,) array_like, optional
    defaults : mapping of str to float, optional
    """

    def __init__(
        self,
        inputs: Sequence[str],
        outputs: Sequence[tuple[str, int]],
        matrix: ArrayLike,
        *,
        offset: ArrayLike | None = None,
        defaults: Mapping[str, float] | None = None,
    ) -> None:
        self._inputs = tuple(str(s) for s in inputs)
        self._outputs = tuple((str(n), int(k)) for n, k in outputs)
        q = sum(k for _, k in self._outputs)
        A = np.atleast_2d(np.asarray(matrix, dtype=np.float64))
        if A.shape != (q, len(self._inputs)):
            raise InputError(f"`matrix` must have shape {(q, len(self._inputs))}, got {A.shape}")
        self._A = A
        self._b = np.zeros(q) if offset is None else np.asarray(offset, dtype=np.float64).ravel()
        if self._b.shape != (q,):
            raise InputError(f"`offset` must have {q} entries, got {self._b.size}")
        self._defaults = dict(defaults or {})

    @property
    def inputs(self) -> tuple[str, ...]:
        return self._inputs

    @property
    def outputs(self) -> tuple[tuple[str, int], ...]:
        return self._outputs

    def defaults(self) -> dict[str, float]:
        return dict(self._defaults)

    def evaluate(self, x: NDArray) -> NDArray:
        return self._A @ x + self._b

    def jacobian(self, x: NDArray) -> NDArray:
        return self._A.copy()


class Design:
    """Named design variables driving a :class:`ShapeModel` through :class:`DesignMap` s.

    Parameters
    ----------
    model : ShapeModel
        The parameterization; its shape parameters are the outputs maps may write.

    Notes
    -----
    Targets of parameters no map writes stay whatever they are in the model.  Evaluating the
    maps costs microseconds; a :meth:`solve` is one :meth:`ShapeModel.solve` (a back-substitution
    on the model's cached factorization for linear parameters).
    """

    def __init__(self, model: ShapeModel) -> None:
        if not isinstance(model, ShapeModel):
            raise InputError(f"`model` must be a ShapeModel, got {type(model)!r}")
        self.model = model
        self._maps: list[DesignMap] = []
        self._order: list[int] = []
        self._producer: dict[str, int] = {}  # quantity name -> index of the map writing it
        self._values: dict[str, float] = {}  # free variables, insertion order

    # ------------------------------------------------------------------ building
    def add(self, design_map: DesignMap) -> DesignMap:
        """Add a map; returns it.

        Inputs that no map produces become free design variables (default from
        :meth:`DesignMap.defaults`); an output may take over a free variable of that name.

        Raises
        ------
        InputError
            An output written twice, a non-scalar output that is not a model parameter, a size
            that does not match the model parameter, or a dependency cycle.
        """
        if not isinstance(design_map, DesignMap):
            raise InputError(f"expected a DesignMap, got {type(design_map)!r}")
        params = {p.name: p for p in self.model.parameters}
        index = len(self._maps)
        seen: set[str] = set()
        for name, size in design_map.outputs:
            if name in seen or name in self._producer:
                raise InputError(f"design quantity {name!r} is written by two maps")
            seen.add(name)
            if name in params:
                if params[name].size != size:
                    raise InputError(
                        f"map output {name!r} has {size} values; the parameter has "
                        f"{params[name].size}"
                    )
            elif size != 1:
                raise InputError(
                    f"map output {name!r} (size {size}) is not a parameter of the model; "
                    "outputs that other maps read must be scalars"
                )
            if name in design_map.inputs:
                raise InputError(f"map reads and writes {name!r}")
        if len(set(design_map.inputs)) != len(design_map.inputs):
            raise InputError(f"map has a repeated input in {design_map.inputs}")
        producer = dict(self._producer)
        producer.update({name: index for name, _ in design_map.outputs})
        order = self._topological(self._maps + [design_map], producer)
        self._maps.append(design_map)
        self._producer = producer
        self._order = order
        for name, _ in design_map.outputs:
            self._values.pop(name, None)
        defaults = design_map.defaults()
        for name in design_map.inputs:
            if name not in self._producer and name not in self._values:
                self._values[name] = float(defaults.get(name, 0.0))
        return design_map

    @staticmethod
    def _topological(maps: list[DesignMap], producer: dict[str, int]) -> list[int]:
        deps = [{producer[n] for n in m.inputs if n in producer} for m in maps]
        order: list[int] = []
        state = [0] * len(maps)  # 0 new, 1 visiting, 2 done

        def visit(i: int) -> None:
            if state[i] == 2:
                return
            if state[i] == 1:
                raise InputError("the design maps form a cycle (a quantity depends on itself)")
            state[i] = 1
            for j in sorted(deps[i]):
                visit(j)
            state[i] = 2
            order.append(i)

        for i in range(len(maps)):
            visit(i)
        return order

    # ------------------------------------------------------------------ variables
    @property
    def maps(self) -> list[DesignMap]:
        """The maps, in the order added."""
        return list(self._maps)

    @property
    def variables(self) -> list[str]:
        """Names of the free design variables ``θ``, in order."""
        return list(self._values)

    @property
    def values(self) -> dict[str, float]:
        """Current values of the free design variables."""
        return dict(self._values)

    def driven(self) -> list[str]:
        """Names of the model parameters some map writes."""
        names = set(self.model.names)
        return [n for m in self._maps for n, _ in m.outputs if n in names]

    def _merged(self, values: Mapping[str, float] | None) -> dict[str, float]:
        out = dict(self._values)
        for key, val in dict(values or {}).items():
            if key not in out:
                hint = " (it is derived, not free)" if key in self._producer else ""
                raise InputError(
                    f"unknown design variable {key!r}{hint}; variables: "
                    f"{', '.join(self._values) or 'none'}"
                )
            v = float(val)
            if not np.isfinite(v):
                raise InputError(f"design variable {key!r}: value {val!r} is not finite")
            out[key] = v
        return out

    def set(self, values: Mapping[str, float]) -> None:
        """Set design variables (all validated first; nothing changes on error)."""
        self._values = self._merged(values)

    # ------------------------------------------------------------------ evaluation
    def quantities(self, values: Mapping[str, float] | None = None) -> dict[str, NDArray]:
        """Every named quantity (free, derived scalars, parameter targets) at ``values``.

        Parameters
        ----------
        values : mapping of str to float, optional
            Overrides of the current free variables (not stored).

        Returns
        -------
        dict of str to (size,) ndarray
        """
        q, _ = self._forward(self._merged(values), with_jacobian=False)
        return q

    def targets(self, values: Mapping[str, float] | None = None) -> dict[str, NDArray]:
        """Targets ``X(θ)`` of the driven model parameters, by name."""
        q = self.quantities(values)
        return {n: q[n] for n in self.driven()}

    def _forward(
        self, free: dict[str, float], *, with_jacobian: bool
    ) -> tuple[dict[str, NDArray], dict[str, NDArray]]:
        names = list(free)
        p = len(names)
        val: dict[str, NDArray] = {k: np.array([v]) for k, v in free.items()}
        jac: dict[str, NDArray] = {}
        if with_jacobian:
            eye = np.eye(p)
            jac = {k: eye[i : i + 1] for i, k in enumerate(names)}
        for i in self._order:
            m = self._maps[i]
            x = np.array([val[n][0] for n in m.inputs], dtype=np.float64)
            y = np.asarray(m.evaluate(x), dtype=np.float64).reshape(-1)
            if y.size != m.output_size:
                raise InputError(
                    f"{type(m).__name__} returned {y.size} values, expected {m.output_size}"
                )
            G = None
            if with_jacobian:
                Jm = np.asarray(m.jacobian(x), dtype=np.float64)
                if Jm.shape != (m.output_size, len(m.inputs)):
                    raise InputError(
                        f"{type(m).__name__} returned a jacobian of shape "
                        f"{Jm.shape}, expected {(m.output_size, len(m.inputs))}"
                    )
                Jin = np.concatenate([jac[n] for n in m.inputs]) if m.inputs else np.zeros((0, p))
                G = Jm @ Jin
            start = 0
            for name, size in m.outputs:
                val[name] = y[start : start + size]
                if G is not None:
                    jac[name] = G[start : start + size]
                start += size
        return val, jac

    def jacobian(
        self, variables: Iterable[str] | None = None, values: Mapping[str, float] | None = None
    ) -> NDArray:
        """``dX/dθ`` ``(m, p_sel)``: rows in :meth:`ShapeModel.labels` order (zero for the
        parameters no map drives), columns in the order of ``variables`` (default all)."""
        free = self._merged(values)
        cols = self._variable_columns(variables, free)
        _, jac = self._forward(free, with_jacobian=True)
        out = np.zeros((self.model.n_values, len(free)))
        for name, sl in self.model.slices().items():
            if name in jac:
                out[sl] = jac[name]
        return out[:, cols]

    def _variable_columns(
        self, variables: Iterable[str] | None, free: Mapping[str, float]
    ) -> NDArray:
        names = list(free)
        if variables is None:
            return np.arange(len(names))
        cols = []
        for v in variables:
            if v not in free:
                raise InputError(f"unknown design variable {v!r}; variables: {', '.join(names)}")
            cols.append(names.index(v))
        return np.array(cols, dtype=np.int64)

    # ------------------------------------------------------------------ solve and derivatives
    def solve(self, values: Mapping[str, float] | None = None, **options: Any) -> SolveResult:
        """Set design variables, push the targets ``X(θ)`` to the model and solve.

        Parameters
        ----------
        values : mapping of str to float, optional
            New values of free design variables; the others keep theirs.
        **options
            Passed to :meth:`ShapeModel.solve` (``tol``, ``max_iter``).

        Returns
        -------
        SolveResult

        Raises
        ------
        InputError
            An unknown variable, a non-finite value, or a driven parameter no longer in the
            model.
        SolveError
            From the model; design variables and model are then left as they were.
        """
        free = self._merged(values)
        q, _ = self._forward(free, with_jacobian=False)
        missing = [n for m in self._maps for n, s in m.outputs if s > 1 and n not in self.model]
        if missing:
            raise InputError(f"design maps write {missing}, which are not in the model")
        result = self.model.solve({n: q[n] for n in self.driven()}, **options)
        self._values = free
        return result

    def sensitivities(
        self, variables: Iterable[str] | None = None, *, vertices: ArrayLike | None = None
    ) -> NDArray:
        """Exact ``dT/dθ = (dT/dX)(dX/dθ)`` at the current design.

        Parameters
        ----------
        variables : iterable of str, optional
            Columns (default every free variable, in :attr:`variables` order).
        vertices : (k,) array_like of int, optional
            Rows (default every vertex).

        Returns
        -------
        (n d, p_sel) ndarray
            Row ``i * d + j`` is coordinate ``j`` of vertex ``i``.
        """
        dXdt = self.jacobian(variables)
        model = self.model
        G = model.gain() @ dXdt  # (N, p) = dD/dθ
        return model.surface_fields(G, vertices=vertices)

    def vjp(self, dJ_dT: ArrayLike, variables: Iterable[str] | None = None) -> NDArray:
        """``dJ/dθ = (dX/dθ)ᵀ (dT/dX)ᵀ dJ/dT`` for a surface gradient ``dJ_dT`` ``(n, d)``."""
        return self.jacobian(variables).T @ self.model.vjp(dJ_dT)

    def describe(self) -> dict[str, Any]:
        """A JSON-able summary: free variables with values, driven parameters, maps."""
        return {
            "variables": dict(self._values),
            "driven": self.driven(),
            "maps": [type(m).__name__ for m in self._maps],
        }

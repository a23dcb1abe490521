r"""What :func:`scipy.optimize.minimize` takes, from a :class:`~shapeparam.dv.DesignProblem`.

* :class:`PointObjective` — ``J(x) = f(P(x))`` for a user function ``f`` of a point set's
  deformed coordinates and its gradient ``df/dP`` ``(n, d)``; ``jac(x) = (dP/dx)ᵀ df/dP`` is one
  transpose apply (:meth:`DesignProblem.vjp`).
* :func:`bounds` — :class:`scipy.optimize.Bounds` from the design variables.
* :func:`constraints` — one :class:`scipy.optimize.NonlinearConstraint` per geometric constraint,
  with its bounds and exact jacobian.
* :func:`minimize_args` — all of the above as keyword arguments.

Examples
--------
>>> import numpy as np, shapeparam as sp
>>> from scipy.optimize import minimize
>>> from shapeparam.dv import DesignProblem
>>> foil = sp.airfoil.naca4("0012", n=61)
>>> model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
>>> v = foil.nearest((0.4, 0.06))
>>> _ = model.add(sp.PilotPoint(v, components="y"), name="top")
>>> problem = DesignProblem(model)
>>> _ = problem.add_parameter_dv("top", lower=0.0, upper=0.2)
>>> def grad(P):
...     g = np.zeros_like(P)
...     g[v, 1] = 2 * (P[v, 1] - 0.07)
...     return g
>>> f = PointObjective(problem, lambda P: (P[v, 1] - 0.07) ** 2, grad)
>>> res = minimize(method="SLSQP", **minimize_args(problem, f))
>>> round(float(res.x[0]), 6)
0.07
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import Bounds, NonlinearConstraint

from ..dv.problem import SURFACE, DesignProblem
from ..errors import InputError

__all__ = ["PointObjective", "bounds", "constraints", "minimize_args"]


class PointObjective:
    """A scalar objective of a point set's deformed coordinates, as a function of ``x``.

    Parameters
    ----------
    problem : DesignProblem
    value : callable
        ``value(P) -> float`` for ``P`` ``(n, d)``.
    gradient : callable
        ``gradient(P) -> (n, d)`` array: ``d value / dP``.
    of : str
        Point set (default the model surface).

    Notes
    -----
    ``fun`` and ``jac`` at the same ``x`` share one solve (the problem caches its state).
    """

    def __init__(
        self,
        problem: DesignProblem,
        value: Callable[[NDArray], float],
        gradient: Callable[[NDArray], ArrayLike],
        *,
        of: str = SURFACE,
    ) -> None:
        if not isinstance(problem, DesignProblem):
            raise InputError(f"`problem` must be a DesignProblem, got {type(problem)!r}")
        problem.point_set(of)
        self.problem, self.value, self.gradient, self.of = problem, value, gradient, of

    def fun(self, x: ArrayLike) -> float:
        """``J(x)``."""
        return float(self.value(self.problem.points(x, self.of)))

    def jac(self, x: ArrayLike) -> NDArray:
        """``dJ/dx`` ``(n_x,)``."""
        P = self.problem.points(x, self.of)
        g = np.asarray(self.gradient(P), dtype=np.float64)
        if g.shape != P.shape:
            raise InputError(f"the objective's gradient must have shape {P.shape}, got {g.shape}")
        return self.problem.vjp(g, x, self.of)

    __call__ = fun


def bounds(problem: DesignProblem) -> Bounds:
    """:class:`scipy.optimize.Bounds` of the design vector (``±inf`` where unbounded)."""
    return Bounds(problem.dv.lower, problem.dv.upper)


def constraints(
    problem: DesignProblem,
    names: Iterable[str] | None = None,
) -> list[NonlinearConstraint]:
    """One :class:`scipy.optimize.NonlinearConstraint` per geometric constraint (default all),
    with its bounds and exact jacobian ``(size, n_x)``."""
    out = []
    for name in problem.constraint_names(names):
        lo, hi = problem.constraint_bounds(name)

        def fun(x: NDArray, name: str = name) -> NDArray:
            return problem.constraint_values(x, [name])[name]

        def jac(x: NDArray, name: str = name) -> NDArray:
            return problem.constraint_jacobian(x, name)

        out.append(NonlinearConstraint(fun, lo, hi, jac=jac))
    return out


def minimize_args(
    problem: DesignProblem,
    objective: PointObjective,
    *,
    constraint_names: Iterable[str] | None = None,
) -> dict[str, Any]:
    """``fun``, ``x0``, ``jac``, ``bounds`` and ``constraints`` for
    ``scipy.optimize.minimize(method="SLSQP", **minimize_args(...))``."""
    return {
        "fun": objective.fun,
        "x0": problem.x,
        "jac": objective.jac,
        "bounds": bounds(problem),
        "constraints": constraints(problem, constraint_names),
    }

r"""Many design vectors at once, through the one executor interface (:mod:`shapeparam.executors`).

Because :meth:`DesignProblem.evaluate` depends on ``x`` only, a batch of designs (a design of
experiments, the finite-difference stencil of a flow gradient) can be spread over workers: each
task receives the problem (pickled without its caches: :meth:`ShapeModel.__getstate__`) and one
``x``, and returns the requested point sets and constraint values.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..executors import get_executor
from .problem import SURFACE, DesignProblem

__all__ = ["evaluate_many"]


def _task(
    problem: DesignProblem, x: NDArray, point_sets: Sequence[str], constraints: Sequence[str]
) -> dict[str, Any]:
    out: dict[str, Any] = {name: problem.points(x, name, copy=False) for name in point_sets}
    if constraints:
        out.update(problem.constraint_values(x, constraints))
    return out


def evaluate_many(
    problem: DesignProblem,
    xs: Iterable[ArrayLike],
    *,
    point_sets: Sequence[str] = (SURFACE,),
    constraints: Sequence[str] = (),
    executor: Any = None,
    max_workers: int | None = None,
) -> list[dict[str, Any]]:
    """Evaluate a batch of design vectors, in parallel.

    Parameters
    ----------
    problem : DesignProblem
    xs : iterable of (n_x,) array_like
        Each is checked first (length, finite, bounds): a bad one fails the call before any
        work is sent.
    point_sets, constraints : sequence of str
        What each result holds (point-set coordinates ``(n, d)``, constraint values).
    executor, max_workers
        See :func:`shapeparam.executors.get_executor` (default a process pool; ``"serial"``;
        an Executor; a Dask client).

    Returns
    -------
    list of dict
        One per ``x``, in order: ``{name: array}``.
    """
    checked = [problem.dv.check(x) for x in xs]
    for name in point_sets:
        problem.point_set(name)
    names = problem.constraint_names(constraints)
    with get_executor(executor, max_workers=max_workers) as ex:
        futures = [ex.submit(_task, problem, x, tuple(point_sets), tuple(names)) for x in checked]
        return [{k: np.asarray(v) for k, v in f.result().items()} for f in futures]

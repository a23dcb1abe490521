"""Many flow analyses at once, through one standard executor.

Fortran flow solvers keep their state in process-global memory, so concurrent analyses need
separate processes.  :class:`ParallelAnalyzer` sends each :class:`FlowCase` to an executor from
:func:`shapeparam.executors.get_executor` — by default a process pool started with
``forkserver``/``spawn`` (no worker inherits a half-used Fortran state from the caller), or any
:class:`concurrent.futures.Executor` or ``dask.distributed.Client`` the caller gives; results
come back in the order of the cases.  Finite-difference flow derivatives are the intended use:
one case per perturbed design.

Worker processes import the caller's main module again, so a script that uses this module
must keep its work under ``if __name__ == "__main__":``.

Examples
--------
>>> cases = [FlowCase(points, mach=0.75, alpha=a) for a in (0.0, 1.0, 2.0)]  # doctest: +SKIP
>>> with ParallelAnalyzer(TsfoilSolver(), max_workers=2) as pool:            # doctest: +SKIP
...     results = pool.map(cases)
>>> from dask.distributed import Client                                       # doctest: +SKIP
>>> with ParallelAnalyzer(TsfoilSolver(), executor=Client()) as pool:         # doctest: +SKIP
...     results = pool.map(cases)
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor, Future
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Self

from numpy.typing import NDArray

from shapeparam.errors import InputError, ShapeParamError
from shapeparam.executors import get_executor
from shapeparam.geometry import as_points

from .flow import AirfoilAnalysis, AirfoilSolver, FlowSolverError

__all__ = ["FlowCase", "ParallelAnalyzer", "analyze_many"]


@dataclass(frozen=True, eq=False)
class FlowCase:
    """One analysis request: an airfoil and a flight condition.

    Parameters
    ----------
    points : (n, 2) array_like or Geometry
        Airfoil polyline in Selig order (see :func:`shapeparam_aero.flow.airfoil_points`).
    mach : float
        Free-stream Mach number.
    alpha : float, optional
        Angle of attack in degrees.
    cl : float, optional
        Target lift coefficient; give exactly one of ``alpha`` and ``cl``.
    start : AirfoilAnalysis, optional
        A result to warm-start from (see :meth:`AirfoilSolver.analyze`); its solver state travels
        to the worker with the case.
    """

    points: NDArray
    mach: float
    alpha: float | None = None
    cl: float | None = None
    start: AirfoilAnalysis | None = None

    def __post_init__(self) -> None:
        pts = as_points(getattr(self.points, "points", self.points), name="points", dim=2)
        object.__setattr__(self, "points", pts)

    def run(self, solver: AirfoilSolver) -> AirfoilAnalysis:
        """Analyse this case with ``solver`` in the current process."""
        return solver.analyze(
            self.points, mach=self.mach, alpha=self.alpha, cl=self.cl, start=self.start
        )

    def describe(self) -> str:
        """A short description for messages."""
        cond = f"alpha = {self.alpha:g} deg" if self.alpha is not None else f"C_L = {self.cl}"
        return f"{len(self.points)}-point airfoil at M = {self.mach:g}, {cond}"


def _run_case(solver: AirfoilSolver, case: FlowCase) -> AirfoilAnalysis:
    return case.run(solver)


class ParallelAnalyzer:
    """Flow analyses in parallel, through one :class:`concurrent.futures.Executor`.

    Parameters
    ----------
    solver : AirfoilSolver
        The solver (picklable; it is sent to the workers).
    executor : None, "serial", concurrent.futures.Executor or dask.distributed.Client
        Where the analyses run (see :func:`shapeparam.executors.get_executor`): ``None`` for a
        process pool owned by this analyzer, ``"serial"`` for the calling process, or an
        executor / Dask client owned by the caller (never shut down here).
    max_workers : int, optional
        Worker processes of the default pool (default: the number of CPUs).

    Notes
    -----
    The executor is opened on the first :meth:`map` and lives until :meth:`close` (or the end
    of a ``with`` block), so repeated batches do not pay the start-up again.
    """

    def __init__(
        self,
        solver: AirfoilSolver,
        *,
        executor: Any = None,
        max_workers: int | None = None,
    ) -> None:
        if not isinstance(solver, AirfoilSolver):
            raise InputError(f"`solver` must be an AirfoilSolver, got {type(solver).__name__}")
        if max_workers is not None and (not isinstance(max_workers, int) or max_workers < 1):
            raise InputError(f"`max_workers` must be a positive integer, got {max_workers!r}")
        self.solver = solver
        self.executor = executor
        self.max_workers = max_workers or os.cpu_count() or 1
        self._stack: contextlib.ExitStack | None = None
        self._executor: Executor | None = None

    def _pool(self) -> Executor:
        if self._executor is None:
            check = getattr(self.solver, "check_available", None)
            if check is not None:
                check()  # fail here, with the solver's own message, not in a worker
            stack = contextlib.ExitStack()
            self._executor = stack.enter_context(
                get_executor(self.executor, max_workers=self.max_workers)
            )
            self._stack = stack
        return self._executor

    def map(
        self, cases: Iterable[FlowCase], *, return_exceptions: bool = False
    ) -> list[AirfoilAnalysis]:
        """Analyse ``cases`` in the workers.

        Parameters
        ----------
        cases : iterable of FlowCase
        return_exceptions : bool
            Put the error of a failed case (a :class:`FlowSolverError` or
            :class:`InputError` naming the case) in its place in the list instead of raising,
            so one failure does not discard the other results.  A dead worker still raises.

        Returns
        -------
        list of AirfoilAnalysis (or exceptions, with ``return_exceptions``)
            In the order of ``cases``.

        Raises
        ------
        InputError
            A case is malformed (the message names its index).
        FlowSolverError
            An analysis failed or a worker died (the message names the case).
        """
        cases = list(cases)
        for i, case in enumerate(cases):
            if not isinstance(case, FlowCase):
                raise InputError(f"`cases[{i}]` must be a FlowCase, got {type(case).__name__}")
        if not cases:
            return []
        pool = self._pool()
        futures: list[Future[AirfoilAnalysis]] = [
            pool.submit(_run_case, self.solver, case) for case in cases
        ]
        results: list[Any] = []
        try:
            for i, future in enumerate(futures):
                err: ShapeParamError
                try:
                    results.append(future.result())
                    continue
                except InputError as exc:
                    err = InputError(f"`cases[{i}]` ({cases[i].describe()}): {exc}")
                    err.__cause__ = exc
                except BrokenProcessPool as exc:
                    self.close()
                    raise FlowSolverError(
                        f"a worker process died while analysing case {i} "
                        f"({cases[i].describe()}): the flow solver crashed, or the main "
                        "script starts workers without an `if __name__ == '__main__':` guard"
                    ) from exc
                except Exception as exc:  # noqa: BLE001 - a worker may raise anything
                    err = FlowSolverError(f"flow case {i} ({cases[i].describe()}) failed: {exc}")
                    err.__cause__ = exc
                if not return_exceptions:
                    raise err
                results.append(err)
        finally:
            for future in futures:
                future.cancel()
        return results

    def close(self) -> None:
        """Shut the worker processes down (an executor given by the caller stays open)."""
        stack, self._stack, self._executor = self._stack, None, None
        if stack is not None:
            stack.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def analyze_many(
    solver: AirfoilSolver,
    cases: Sequence[FlowCase],
    *,
    executor: Any = None,
    max_workers: int | None = None,
) -> list[AirfoilAnalysis]:
    """Analyse ``cases`` in parallel, in a temporary pool unless ``executor`` is given.

    Parameters
    ----------
    solver : AirfoilSolver
    cases : sequence of FlowCase
    executor : None, "serial", Executor or dask.distributed.Client
        See :class:`ParallelAnalyzer`.
    max_workers : int, optional
        Workers of the default pool; default ``min(len(cases), cpu count)``.

    Returns
    -------
    list of AirfoilAnalysis
        In the order of ``cases``.
    """
    cases = list(cases)
    if not cases:
        return []
    workers = max_workers or min(len(cases), os.cpu_count() or 1)
    with ParallelAnalyzer(solver, executor=executor, max_workers=workers) as pool:
        return pool.map(cases)

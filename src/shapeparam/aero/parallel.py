"""Many flow analyses at once, in worker processes.

Fortran flow solvers keep their state in process-global memory, so concurrent analyses need
separate processes.  :class:`ParallelAnalyzer` keeps a pool of worker processes (started with the
``forkserver`` or ``spawn`` method, so no worker inherits a half-used Fortran state from the
caller) and sends each :class:`FlowCase` to one of them; results come back in the order of the
cases.  Finite-difference flow derivatives are the intended use: one case per perturbed design.

Worker processes import the caller's main module again, so a script that uses this module
must keep its work under ``if __name__ == "__main__":``.

Examples
--------
>>> cases = [FlowCase(points, mach=0.75, alpha=a) for a in (0.0, 1.0, 2.0)]  # doctest: +SKIP
>>> with ParallelAnalyzer(TsfoilSolver(), max_workers=2) as pool:            # doctest: +SKIP
...     results = pool.map(cases)
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Self

from numpy.typing import NDArray

from ..errors import InputError, ShapeParamError
from ..geometry import as_points
from .flow import FlowResult, FlowSolver, FlowSolverError

__all__ = ["FlowCase", "ParallelAnalyzer", "analyze_many", "default_start_method"]


@dataclass(frozen=True, eq=False)
class FlowCase:
    """One analysis request: an airfoil and a flight condition.

    Parameters
    ----------
    points : (n, 2) array_like or Geometry
        Airfoil polyline in Selig order (see :func:`shapeparam.aero.flow.airfoil_points`).
    mach : float
        Free-stream Mach number.
    alpha : float, optional
        Angle of attack in degrees.
    cl : float, optional
        Target lift coefficient; give exactly one of ``alpha`` and ``cl``.
    start : FlowResult, optional
        A result to warm-start from (see :meth:`FlowSolver.analyze`); its solver state travels
        to the worker with the case.
    """

    points: NDArray
    mach: float
    alpha: float | None = None
    cl: float | None = None
    start: FlowResult | None = None

    def __post_init__(self) -> None:
        pts = as_points(getattr(self.points, "points", self.points), name="points", dim=2)
        object.__setattr__(self, "points", pts)

    def run(self, solver: FlowSolver) -> FlowResult:
        """Analyse this case with ``solver`` in the current process."""
        return solver.analyze(
            self.points, mach=self.mach, alpha=self.alpha, cl=self.cl, start=self.start
        )

    def describe(self) -> str:
        """A short description for messages."""
        cond = f"alpha = {self.alpha:g} deg" if self.alpha is not None else f"C_L = {self.cl}"
        return f"{len(self.points)}-point airfoil at M = {self.mach:g}, {cond}"


def default_start_method() -> str:
    """``"forkserver"`` where the platform has it, else ``"spawn"``."""
    return "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"


def _warm_up(solver: FlowSolver) -> None:
    """Worker initializer: load the solver's backend once per worker (errors surface later)."""
    check = getattr(solver, "check_available", None)
    if check is not None:
        try:
            check()
        except ShapeParamError:
            pass


def _run_case(solver: FlowSolver, case: FlowCase) -> FlowResult:
    return case.run(solver)


class ParallelAnalyzer:
    """A pool of worker processes that run flow analyses.

    Parameters
    ----------
    solver : FlowSolver
        The solver (picklable; it is sent to the workers).
    max_workers : int, optional
        Number of worker processes (default: the number of CPUs).
    start_method : {"forkserver", "spawn"}, optional
        How workers are started (default :func:`default_start_method`).  ``"fork"`` is refused:
        a forked worker would inherit the caller's Fortran state and threads.

    Notes
    -----
    The pool starts on the first :meth:`map` and lives until :meth:`close` (or the end of a
    ``with`` block), so repeated batches do not pay the start-up again.
    """

    def __init__(
        self,
        solver: FlowSolver,
        *,
        max_workers: int | None = None,
        start_method: str | None = None,
    ) -> None:
        if not isinstance(solver, FlowSolver):
            raise InputError(f"`solver` must be a FlowSolver, got {type(solver).__name__}")
        method = start_method or default_start_method()
        if method not in ("forkserver", "spawn"):
            raise InputError(
                f"`start_method` must be 'forkserver' or 'spawn', got {start_method!r}"
            )
        if method not in multiprocessing.get_all_start_methods():
            raise InputError(f"`start_method` {method!r} is not available on this platform")
        if max_workers is not None and (not isinstance(max_workers, int) or max_workers < 1):
            raise InputError(f"`max_workers` must be a positive integer, got {max_workers!r}")
        self.solver = solver
        self.max_workers = max_workers or os.cpu_count() or 1
        self.start_method = method
        self._executor: ProcessPoolExecutor | None = None

    def _pool(self) -> ProcessPoolExecutor:
        if self._executor is None:
            check = getattr(self.solver, "check_available", None)
            if check is not None:
                check()  # fail here, with the solver's own message, not in a worker
            self._executor = ProcessPoolExecutor(
                max_workers=self.max_workers,
                mp_context=multiprocessing.get_context(self.start_method),
                initializer=_warm_up,
                initargs=(self.solver,),
            )
        return self._executor

    def map(
        self, cases: Iterable[FlowCase], *, return_exceptions: bool = False
    ) -> list[FlowResult]:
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
        list of FlowResult (or exceptions, with ``return_exceptions``)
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
        futures: list[Future[FlowResult]] = [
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
                    self._executor = None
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
        """Shut the worker processes down."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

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
    solver: FlowSolver,
    cases: Sequence[FlowCase],
    *,
    max_workers: int | None = None,
    start_method: str | None = None,
) -> list[FlowResult]:
    """Analyse ``cases`` in a temporary pool of worker processes.

    Parameters
    ----------
    solver : FlowSolver
    cases : sequence of FlowCase
    max_workers : int, optional
        Default: ``min(len(cases), cpu count)``.
    start_method : {"forkserver", "spawn"}, optional

    Returns
    -------
    list of FlowResult
        In the order of ``cases``.
    """
    cases = list(cases)
    if not cases:
        return []
    workers = max_workers or min(len(cases), os.cpu_count() or 1)
    with ParallelAnalyzer(solver, max_workers=workers, start_method=start_method) as pool:
        return pool.map(cases)

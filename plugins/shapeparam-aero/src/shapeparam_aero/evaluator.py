r"""Flow evaluations of a parameterized airfoil: the objective and its finite-difference gradient.

The design vector is ``x = (θ, α_1, ..., α_k)``: the geometric design variables of an
:class:`~shapeparam_aero.parameterization.AirfoilParameterization` followed by one angle of
attack (degrees) per design point.  :meth:`FlowEvaluator.evaluate` solves the shape model at
``θ`` and analyses the airfoil at each point's Mach number and angle;
:meth:`FlowEvaluator.gradient` adds the flow derivatives by one-sided finite differences, with
every perturbed analysis sent to a worker process
(:class:`~shapeparam_aero.parallel.ParallelAnalyzer`)
in one batch:

* a geometric variable ``θ_i`` moves the surface along its **exact** sensitivity mode,
  ``T + h (dT/dθ)_i`` (the parameters are linear, so this *is* the surface at ``θ + h e_i``, to
  rounding), and is analysed at every design point;
* an angle ``α_j`` changes design point ``j`` only.

Each perturbed analysis warm-starts from the unperturbed solution at its design point, and
each new design from the solution at the last design differentiated — the optimizer's current
iterate — never from a rejected line-search trial (see :mod:`shapeparam_aero.tsfoil`).  That
matters: near C_L 0.81 at M 0.75 TSFOIL has more than one converged solution for one airfoil
(a weak-shock one and a strong-shock one with C_L near 1.2), and a chain of warm starts through
a trial on the strong branch stays on it.  A step that would
leave the upper bound is taken backwards; a perturbed analysis that fails is retried with the
opposite step.  Every evaluated surface (the perturbed ones included) is checked against the
parameterization: :attr:`Evaluation.check` and :attr:`Gradient.max_residual`.

TSFOIL needs the leading edge at ``x = 0``: the leading-edge vertex is pinned there, but its
neighbours may move ahead of it; :func:`unit_chord` then rescales the chord to ``[0, 1]`` before
the analysis (a change of a few 1e-4 chords near the nose; recorded as ``info["rescaled"]``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shapeparam.errors import InputError, ShapeParamError

from .flow import AirfoilAnalysis, AirfoilSolver
from .objective import PAPER_POINTS, DesignPoint, objective_gradient, objective_value
from .parallel import FlowCase, ParallelAnalyzer
from .parameterization import AirfoilParameterization

__all__ = ["Evaluation", "FlowEvaluator", "Gradient", "unit_chord"]


def unit_chord(points: ArrayLike) -> tuple[NDArray, bool]:
    """Rescale an airfoil's x to the chord ``[0, 1]`` when a vertex lies ahead of ``x = 0``.

    Parameters
    ----------
    points : (n, 2) array_like
        Airfoil polyline whose trailing edge is at ``x = 1``.

    Returns
    -------
    points : (n, 2) ndarray
        ``x' = (x - x_min) / (1 - x_min)`` if ``x_min < 0``, else the points unchanged (a copy).
    rescaled : bool
    """
    P = np.array(points, dtype=np.float64)
    x_min = float(P[:, 0].min())
    if x_min >= 0.0:
        return P, False
    P[:, 0] = (P[:, 0] - x_min) / (1.0 - x_min)
    return P, True


@dataclass
class Evaluation:
    """The flow at one design.

    Attributes
    ----------
    x : (p + k,) ndarray
        Design vector (geometric variables, then one angle per design point).
    objective : float
        Eq. 14, or the evaluator's ``failure_objective`` when an analysis failed.
    cl, cd, alpha : (k,) ndarray
        Lift, drag and angle of attack (degrees) per design point (NaN where it failed).
    converged : list of bool
        Whether each analysis met the solver's convergence test.
    sweeps : list of int
        Solver iterations per analysis.
    check : dict
        :meth:`AirfoilParameterization.check` of the surface: ``max_residual``, ``thickness``,
        ``margin``.
    failed : str or None
        The error message when an analysis failed.
    seconds : float
        Wall time.
    results : list of AirfoilAnalysis or None
        The analyses (live runs only; not stored in checkpoints).
    """

    x: NDArray
    objective: float
    cl: NDArray
    cd: NDArray
    alpha: NDArray
    converged: list[bool]
    sweeps: list[int]
    check: dict[str, Any]
    failed: str | None = None
    seconds: float = 0.0
    results: list[AirfoilAnalysis] | None = field(default=None, repr=False)

    def as_record(self) -> dict[str, Any]:
        """A JSON-able dict (floats round-trip exactly)."""
        return {
            "x": self.x.tolist(),
            "objective": self.objective,
            "cl": self.cl.tolist(),
            "cd": self.cd.tolist(),
            "alpha": self.alpha.tolist(),
            "converged": list(self.converged),
            "sweeps": list(self.sweeps),
            "check": _plain(self.check),
            "failed": self.failed,
            "seconds": self.seconds,
        }

    @classmethod
    def from_record(cls, rec: dict[str, Any]) -> Evaluation:
        """Inverse of :meth:`as_record`."""
        return cls(
            x=np.array(rec["x"], dtype=np.float64),
            objective=float(rec["objective"]),
            cl=np.array(rec["cl"], dtype=np.float64),
            cd=np.array(rec["cd"], dtype=np.float64),
            alpha=np.array(rec["alpha"], dtype=np.float64),
            converged=[bool(c) for c in rec["converged"]],
            sweeps=[int(s) for s in rec["sweeps"]],
            check=dict(rec["check"]),
            failed=rec.get("failed"),
            seconds=float(rec.get("seconds", 0.0)),
        )


@dataclass
class Gradient:
    """Finite-difference derivatives at one design.

    Attributes
    ----------
    x : (q,) ndarray
        The design vector (``q = p + k``).
    gradient : (q,) ndarray
        ``dJ/dx`` of Eq. 14.
    dcl, dcd : (k, q) ndarray
        Lift and drag derivatives per design point.
    steps : (q,) ndarray
        The signed finite-difference steps.
    n_cases : int
        Perturbed analyses run.
    failed : list of str
        Variables whose derivative could not be computed (set to zero), with the reason.
    max_residual : float
        Largest constraint residual over all perturbed surfaces.
    min_margin : float
        Smallest thickness margin (thickness minus its bound) over all perturbed surfaces.
    seconds : float
    """

    x: NDArray
    gradient: NDArray
    dcl: NDArray
    dcd: NDArray
    steps: NDArray
    n_cases: int
    failed: list[str]
    max_residual: float
    min_margin: float
    seconds: float = 0.0

    def as_record(self) -> dict[str, Any]:
        """A JSON-able dict (floats round-trip exactly)."""
        return {
            "x": self.x.tolist(),
            "gradient": self.gradient.tolist(),
            "dcl": self.dcl.tolist(),
            "dcd": self.dcd.tolist(),
            "steps": self.steps.tolist(),
            "n_cases": self.n_cases,
            "failed": list(self.failed),
            "max_residual": self.max_residual,
            "min_margin": self.min_margin,
            "seconds": self.seconds,
        }

    @classmethod
    def from_record(cls, rec: dict[str, Any]) -> Gradient:
        """Inverse of :meth:`as_record`."""
        return cls(
            x=np.array(rec["x"], dtype=np.float64),
            gradient=np.array(rec["gradient"], dtype=np.float64),
            dcl=np.array(rec["dcl"], dtype=np.float64),
            dcd=np.array(rec["dcd"], dtype=np.float64),
            steps=np.array(rec["steps"], dtype=np.float64),
            n_cases=int(rec["n_cases"]),
            failed=list(rec["failed"]),
            max_residual=float(rec["max_residual"]),
            min_margin=float(rec["min_margin"]),
            seconds=float(rec.get("seconds", 0.0)),
        )


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


class FlowEvaluator:
    """Objective (Eq. 14) and finite-difference gradient of a parameterized airfoil.

    Parameters
    ----------
    space : AirfoilParameterization
        The geometry; its model is solved at every design.
    solver : AirfoilSolver
        The flow solver (e.g. :class:`~shapeparam_aero.TsfoilSolver`).
    points : sequence of DesignPoint
        The design points (default the paper's three).
    workers : int
        Worker processes for the analyses; 0 runs them in this process, one after another.
    geometry_step : float
        Finite-difference step of the geometric variables (chords).  TSFOIL's lift carries noise
        around 1e-5, so the step must move C_L well above that.
    alpha_step : float
        Finite-difference step of the angles of attack (degrees).
    failure_objective : float
        Objective returned for a design whose analysis failed (a line search then backs off).
    pool : ParallelAnalyzer, optional
        A pool to share (it is not closed by :meth:`close`).
    """

    def __init__(
        self,
        space: AirfoilParameterization,
        solver: AirfoilSolver,
        points: Sequence[DesignPoint] = PAPER_POINTS,
        *,
        workers: int = 2,
        geometry_step: float = 2e-3,
        alpha_step: float = 0.02,
        failure_objective: float = 1.0,
        pool: ParallelAnalyzer | None = None,
    ) -> None:
        if not isinstance(space, AirfoilParameterization):
            raise InputError(f"`space` must be an AirfoilParameterization, got {type(space)!r}")
        if not isinstance(solver, AirfoilSolver):
            raise InputError(f"`solver` must be a AirfoilSolver, got {type(solver)!r}")
        self.points = tuple(points)
        if not self.points:
            raise InputError("`points` must hold at least one DesignPoint")
        for name, value in (("geometry_step", geometry_step), ("alpha_step", alpha_step)):
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"`{name}` must be positive, got {value!r}")
        if not isinstance(workers, int) or workers < 0:
            raise InputError(f"`workers` must be a nonnegative integer, got {workers!r}")
        self.space = space
        self.solver = solver
        self.workers = workers
        self.geometry_step = float(geometry_step)
        self.alpha_step = float(alpha_step)
        self.failure_objective = float(failure_objective)
        self._pool = pool
        self._own_pool = pool is None
        self._modes = space.sensitivities()  # (n, 2, p), constant for linear parameters
        self._anchor: list[AirfoilAnalysis | None] = [None] * len(self.points)
        self._live: tuple[bytes, list[AirfoilAnalysis]] | None = None

    # ------------------------------------------------------------------ layout
    @property
    def n_geometric(self) -> int:
        """Number of geometric design variables ``p``."""
        return self.space.n_variables

    @property
    def variables(self) -> list[str]:
        """Names of the design vector's entries: geometric ones, then ``alpha1`` ... ``alphak``."""
        return self.space.variables + [f"alpha{j + 1}" for j in range(len(self.points))]

    def bounds(self, alpha_range: tuple[float, float] = (-2.0, 6.0)) -> NDArray:
        """``(q, 2)`` bounds: the geometric ones, then ``alpha_range`` for every angle."""
        alpha = np.tile(np.asarray(alpha_range, dtype=np.float64), (len(self.points), 1))
        return np.vstack([self.space.bounds_array, alpha])

    def split(self, x: ArrayLike) -> tuple[NDArray, NDArray]:
        """``(θ, α)`` from a design vector."""
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        q = self.n_geometric + len(self.points)
        if x.shape != (q,):
            raise InputError(f"the design vector must have {q} entries, got {x.size}")
        return x[: self.n_geometric], x[self.n_geometric :]

    # ------------------------------------------------------------------ running analyses
    def _pool_or_none(self) -> ParallelAnalyzer | None:
        if self.workers == 0 and self._pool is None:
            return None
        if self._pool is None:
            self._pool = ParallelAnalyzer(self.solver, max_workers=max(self.workers, 1))
        return self._pool

    def run_cases(self, cases: Sequence[FlowCase]) -> list[AirfoilAnalysis | ShapeParamError]:
        """Analyse ``cases`` (in the workers, or here with ``workers=0``); errors in place."""
        pool = self._pool_or_none()
        if pool is not None:
            return pool.map(cases, return_exceptions=True)
        out: list[AirfoilAnalysis | ShapeParamError] = []
        for case in cases:
            try:
                out.append(case.run(self.solver))
            except ShapeParamError as exc:
                out.append(exc)
        return out

    def close(self) -> None:
        """Shut down the worker pool (if this evaluator made it)."""
        if self._own_pool and self._pool is not None:
            self._pool.close()
            self._pool = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ evaluation
    def surface(self, x: ArrayLike) -> NDArray:
        """The surface ``(n, 2)`` of design ``x`` (solves the shape model)."""
        theta, _ = self.split(x)
        return self.space.shape(theta)

    def evaluate(self, x: ArrayLike) -> Evaluation:
        """Objective and flow at design ``x`` (one analysis per design point)."""
        t0 = time.perf_counter()
        x = np.array(x, dtype=np.float64).reshape(-1)
        theta, alpha = self.split(x)
        P = self.space.shape(theta)
        check = self.space.check(theta, P)
        flow_pts, _ = unit_chord(P)
        cases = [
            FlowCase(flow_pts, mach=pt.mach, alpha=float(a), start=self._anchor[j])
            for j, (pt, a) in enumerate(zip(self.points, alpha))
        ]
        results = self.run_cases(cases)
        k = len(self.points)
        cl, cd = np.full(k, np.nan), np.full(k, np.nan)
        converged, sweeps, errors = [False] * k, [0] * k, []
        for j, res in enumerate(results):
            if isinstance(res, Exception):
                errors.append(f"{self.points[j].label}: {res}")
                continue
            cl[j], cd[j] = res.cl, res.cd
            converged[j] = res.converged
            sweeps[j] = int(res.info.get("iterations", 0))
        failed = "; ".join(errors) or None
        J = self.failure_objective if failed else objective_value(self.points, cl, cd)
        if failed is None:
            self._live = (x.tobytes(), list(results))  # type: ignore[arg-type]
        return Evaluation(
            x=x,
            objective=J,
            cl=cl,
            cd=cd,
            alpha=alpha.copy(),
            converged=converged,
            sweeps=sweeps,
            check=check,
            failed=failed,
            seconds=time.perf_counter() - t0,
            results=None if failed else list(results),
        )  # type: ignore[arg-type]

    def _steps(self, x: NDArray, bounds: NDArray | None) -> NDArray:
        p = self.n_geometric
        h = np.full(x.size, self.geometry_step)
        h[p:] = self.alpha_step
        if bounds is not None:
            h = np.where(x + h > bounds[:, 1], -h, h)
        return h

    def gradient(self, x: ArrayLike, bounds: ArrayLike | None = None) -> Gradient:
        """Finite-difference derivatives of lift, drag and Eq. 14 at design ``x``.

        Parameters
        ----------
        x : (q,) array_like
        bounds : (q, 2) array_like, optional
            Steps that would cross an upper bound are taken backwards, and a failed forward
            analysis is retried backwards only where that stays above the lower bound, so no
            perturbed design leaves the box (no thickness below its structural limit).

        Raises
        ------
        FlowSolverError
            The unperturbed analysis fails.
        """
        t0 = time.perf_counter()
        x = np.array(x, dtype=np.float64).reshape(-1)
        theta, alpha = self.split(x)
        base = self._base_results(x)
        P = self.space.shape(theta)
        p, k = self.n_geometric, len(self.points)
        box = None if bounds is None else np.asarray(bounds, dtype=np.float64).reshape(-1, 2)
        h = self._steps(x, box)
        dcl, dcd = np.zeros((k, p + k)), np.zeros((k, p + k))
        max_res, min_margin = 0.0, math.inf
        pending = list(range(p + k))
        failed: list[str] = []
        n_cases = 0
        for attempt in range(2):
            cases, keys = [], []
            for i in pending:
                if i < p:
                    Pi = P + h[i] * self._modes[:, :, i]
                    th = theta.copy()
                    th[i] += h[i]
                    chk = self.space.check(th, Pi)
                    max_res = max(max_res, chk["max_residual"])
                    min_margin = min([min_margin, *chk["margin"].values()])
                    pts, _ = unit_chord(Pi)
                    for j, pt in enumerate(self.points):
                        cases.append(
                            FlowCase(pts, mach=pt.mach, alpha=float(alpha[j]), start=base[j])
                        )
                        keys.append((i, j))
                else:
                    j = i - p
                    pts, _ = unit_chord(P)
                    cases.append(
                        FlowCase(
                            pts,
                            mach=self.points[j].mach,
                            alpha=float(alpha[j] + h[i]),
                            start=base[j],
                        )
                    )
                    keys.append((i, j))
            results = self.run_cases(cases)
            n_cases += len(cases)
            errors: dict[int, str] = {}
            for (i, j), res in zip(keys, results):
                if isinstance(res, Exception):
                    errors.setdefault(i, f"{self.points[j].label}: {res}")
                    continue
                dcl[j, i] = (res.cl - base[j].cl) / h[i]
                dcd[j, i] = (res.cd - base[j].cd) / h[i]
            if not errors:
                break
            pending = []
            for i, msg in errors.items():
                dcl[:, i] = dcd[:, i] = 0.0
                backwards_ok = box is None or x[i] - h[i] >= box[i, 0]
                if attempt == 0 and backwards_ok:
                    h[i] = -h[i]
                    pending.append(i)
                else:
                    failed.append(f"{self.variables[i]}: {msg}")
            if not pending:
                break
        cl = np.array([r.cl for r in base])
        g = objective_gradient(self.points, cl, dcl, dcd)
        return Gradient(
            x=x,
            gradient=g,
            dcl=dcl,
            dcd=dcd,
            steps=h,
            n_cases=n_cases,
            failed=failed,
            max_residual=max_res,
            min_margin=float(min_margin) if math.isfinite(min_margin) else 0.0,
            seconds=time.perf_counter() - t0,
        )

    def _base_results(self, x: NDArray) -> list[AirfoilAnalysis]:
        """The unperturbed analyses at ``x`` (from the last evaluation, or run now); they become
        the anchor from which later designs start."""
        if self._live is not None and self._live[0] == x.tobytes():
            base = self._live[1]
        else:
            ev = self.evaluate(x)
            if ev.failed:
                from .flow import FlowSolverError

                raise FlowSolverError(
                    f"cannot differentiate at a design whose analysis fails: {ev.failed}"
                )
            assert ev.results is not None
            base = ev.results
        self._anchor = list(base)
        return base

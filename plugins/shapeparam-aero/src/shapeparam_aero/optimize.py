r"""One optimization phase: SciPy SLSQP on the design vector, with bounds and checkpoints.

The geometric constraints live in the parameterization, so the optimizer sees a plain box: the
only bounds are the thickness lower limits (and generous move limits); no penalty term.  SLSQP
works on scaled variables ``u = (x - x_0) / s`` with ``s`` = ``geometry_scale`` chords for the
geometric variables and ``alpha_scale`` degrees for the angles, and on the objective times a
factor that makes the largest scaled gradient component at the start equal to ``first_step``
(SLSQP's first quasi-Newton step is the negative gradient: this caps the first move at about
``first_step`` scale units).

Every evaluation and gradient goes through a :class:`~shapeparam_aero.checkpoint.PhaseLog` first
(a replayed run is answered from it) and is saved right after it is computed; every SLSQP
iteration — an accepted iterate, where SLSQP asks for the gradient — is reported to
``on_event`` and stored as an iteration record.  The phase returns the
best iterate.  When SLSQP stops early because its line search found no descent (noise in the
flow derivatives), it is restarted from there — fresh quasi-Newton matrix — while iterations
remain, at most ``restarts`` times.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import Bounds, minimize

from shapeparam.errors import InputError, ShapeParamError

from .checkpoint import PhaseLog
from .evaluator import Evaluation, FlowEvaluator, Gradient
from .flow import FlowSolverError

__all__ = ["PhaseResult", "optimize_phase"]

EventHandler = Callable[[str, dict[str, Any]], None]

#: SLSQP exit modes after which a restart can help (line search / QP trouble).
_RESTARTABLE = {4, 5, 6, 7, 8}


class _Budget(Exception):
    """Raised inside SLSQP's gradient call when the iteration budget is spent."""


@dataclass
class PhaseResult:
    """The outcome of :func:`optimize_phase`.

    Attributes
    ----------
    name : str
    x0, x : (q,) ndarray
        Start and best design vectors.
    start, final : Evaluation
        Their evaluations.
    iterations : list of dict
        One record per iteration (iteration 0 is the start): ``x``, ``objective``, ``cl``,
        ``cd``, ``alpha``, ``thickness``, ``margin``, ``max_residual``, ``evaluations``,
        ``gradients``, ``seconds`` (flow time so far).
    status : int
        SLSQP's exit mode of the last run (9: iteration limit), or -1 if a flow analysis failed
        where a gradient was needed.
    message : str
    n_evaluations, n_gradients : int
        Computed in this run (not answered from the checkpoint).
    n_replayed : int
        Answered from the checkpoint.
    min_margin : float
        Smallest thickness margin over every design evaluated in the phase, the
        finite-difference ones included.
    max_residual : float
        Largest constraint residual over the same designs.
    seconds : float
        Flow time of the phase (computed and replayed evaluations).
    """

    name: str
    x0: NDArray
    x: NDArray
    start: Evaluation
    final: Evaluation
    iterations: list[dict[str, Any]]
    status: int
    message: str
    n_evaluations: int = 0
    n_gradients: int = 0
    n_replayed: int = 0
    min_margin: float = math.inf
    max_residual: float = 0.0
    seconds: float = 0.0
    evaluations: list[Evaluation] = field(default_factory=list, repr=False)

    def summary(self) -> dict[str, Any]:
        """A JSON-able summary (without the per-evaluation list)."""
        return {
            "name": self.name,
            "x0": self.x0.tolist(),
            "x": self.x.tolist(),
            "start": self.start.as_record(),
            "final": self.final.as_record(),
            "status": self.status,
            "message": self.message,
            "n_iterations": max(len(self.iterations) - 1, 0),
            "n_evaluations": self.n_evaluations,
            "n_gradients": self.n_gradients,
            "n_replayed": self.n_replayed,
            "min_margin": self.min_margin,
            "max_residual": self.max_residual,
            "seconds": self.seconds,
        }


def optimize_phase(
    evaluator: FlowEvaluator,
    x0: ArrayLike,
    *,
    name: str = "phase",
    max_iter: int = 20,
    log: PhaseLog | None = None,
    save: Callable[[], None] | None = None,
    on_event: EventHandler | None = None,
    bounds: ArrayLike | None = None,
    geometry_scale: float = 0.01,
    alpha_scale: float = 0.25,
    first_step: float = 0.25,
    ftol: float = 1e-7,
    restarts: int = 2,
) -> PhaseResult:
    """Minimise Eq. 14 over the design vector with SLSQP, from ``x0``.

    Parameters
    ----------
    evaluator : FlowEvaluator
    x0 : (q,) array_like
        Start design (clipped to the bounds).
    name : str
        Phase name in events and records.
    max_iter : int
        SLSQP iterations (over all restarts); 0 only evaluates the start.
    log : PhaseLog, optional
        Evaluations to replay, and where new ones are stored (default: a fresh one).
    save : callable, optional
        Called after every stored evaluation, gradient and iteration (e.g.
        :meth:`Checkpoint.save`).
    on_event : callable, optional
        ``on_event(kind, data)`` with ``kind`` one of ``"evaluation"``, ``"gradient"``,
        ``"iteration"``, ``"restart"``.
    bounds : (q, 2) array_like, optional
        Default :meth:`FlowEvaluator.bounds`.
    geometry_scale, alpha_scale : float
        Variable scales (chords, degrees).
    first_step : float
        Largest component of the first step, in scaled units.
    ftol : float
        SLSQP's tolerance on the scaled objective (relative to its start value).
    restarts : int
        Restarts after an early SLSQP stop.

    Returns
    -------
    PhaseResult

    Raises
    ------
    FlowSolverError
        The flow analysis fails at the start design.
    """
    if not isinstance(max_iter, int) or max_iter < 0:
        raise InputError(f"`max_iter` must be a nonnegative integer, got {max_iter!r}")
    log = PhaseLog() if log is None else log
    save = save or (lambda: None)
    emit = on_event or (lambda kind, data: None)
    box = evaluator.bounds() if bounds is None else np.asarray(bounds, dtype=np.float64)
    lo, hi = box[:, 0], box[:, 1]
    p = evaluator.n_geometric
    scale = np.full(box.shape[0], float(geometry_scale))
    scale[p:] = float(alpha_scale)
    xref = np.clip(np.asarray(x0, dtype=np.float64).reshape(-1), lo, hi)
    stats = {"evaluations": 0, "gradients": 0, "replayed": 0, "seconds": 0.0}
    seen: dict[bytes, Evaluation] = {}
    geometry_checks = {"min_margin": math.inf, "max_residual": 0.0}

    def note(ev: Evaluation) -> None:
        geometry_checks["max_residual"] = max(
            geometry_checks["max_residual"], float(ev.check["max_residual"])
        )
        margins = list(ev.check["margin"].values())
        geometry_checks["min_margin"] = min([geometry_checks["min_margin"], *margins])

    def to_x(u: NDArray) -> NDArray:
        return np.clip(xref + scale * np.asarray(u, dtype=np.float64), lo, hi)

    def evaluation(x: NDArray) -> Evaluation:
        key = x.tobytes()
        if key in seen:
            return seen[key]
        ev = log.lookup_evaluation(x)
        replayed = ev is not None
        if ev is None:
            ev = evaluator.evaluate(x)
            log.add_evaluation(ev)
            save()
            stats["evaluations"] += 1
        else:
            stats["replayed"] += 1
        stats["seconds"] += ev.seconds
        seen[key] = ev
        note(ev)
        emit(
            "evaluation",
            {
                "phase": name,
                "objective": ev.objective,
                "cl": ev.cl.tolist(),
                "cd": ev.cd.tolist(),
                "alpha": ev.alpha.tolist(),
                "failed": ev.failed,
                "seconds": ev.seconds,
                "replayed": replayed,
            },
        )
        return ev

    grads: dict[bytes, Gradient] = {}

    def gradient(x: NDArray) -> Gradient:
        key = x.tobytes()
        if key in grads:
            return grads[key]
        g = log.lookup_gradient(x)
        replayed = g is not None
        if g is None:
            g = evaluator.gradient(x, box)
            log.add_gradient(g)
            save()
            stats["gradients"] += 1
        else:
            stats["replayed"] += 1
        stats["seconds"] += g.seconds
        grads[key] = g
        geometry_checks["max_residual"] = max(geometry_checks["max_residual"], g.max_residual)
        geometry_checks["min_margin"] = min(geometry_checks["min_margin"], g.min_margin)
        emit(
            "gradient",
            {
                "phase": name,
                "n_cases": g.n_cases,
                "seconds": g.seconds,
                "failed": g.failed,
                "replayed": replayed,
                "norm": float(np.linalg.norm(g.gradient * scale)),
            },
        )
        return g

    log.iterations = []
    records: list[dict[str, Any]] = []

    def record(x: NDArray, ev: Evaluation) -> None:
        rec = {
            "phase": name,
            "iteration": len(records),
            "x": x.tolist(),
            "objective": ev.objective,
            "cl": ev.cl.tolist(),
            "cd": ev.cd.tolist(),
            "alpha": ev.alpha.tolist(),
            "converged": list(ev.converged),
            "thickness": dict(ev.check["thickness"]),
            "margin": dict(ev.check["margin"]),
            "max_residual": float(ev.check["max_residual"]),
            "evaluations": stats["evaluations"] + stats["replayed"],
            "gradients": len(grads),
            "seconds": stats["seconds"],
            "failed": ev.failed,
        }
        records.append(rec)
        log.iterations.append(rec)
        save()
        emit("iteration", rec)

    start = evaluation(xref)
    if start.failed:
        raise FlowSolverError(
            f"{name}: the flow analysis fails at the start design: {start.failed}"
        )
    record(xref, start)
    status, message = 9, "no iterations requested"
    if max_iter > 0:
        g0 = gradient(xref)
        gmax = float(np.abs(g0.gradient * scale).max())
        fscale = float(first_step) / gmax if gmax > 0 else 1.0
        f0 = fscale * start.objective

        def fun(u: NDArray) -> float:
            return fscale * evaluation(to_x(u)).objective

        def jac(u: NDArray) -> NDArray:
            x = to_x(u)
            if x.tobytes() not in grads:  # SLSQP differentiates at accepted iterates only
                record(x, evaluation(x))
                if len(records) - 1 >= max_iter:
                    raise _Budget  # the last iterate needs no gradient
            return fscale * gradient(x).gradient * scale

        ubox = Bounds((lo - xref) / scale, (hi - xref) / scale)
        u = np.zeros_like(xref)
        runs = 0
        while True:
            remaining = max_iter - (len(records) - 1)
            if remaining <= 0:
                status, message = 9, "iteration limit reached"
                break
            try:
                res = minimize(
                    fun,
                    u,
                    jac=jac,
                    method="SLSQP",
                    bounds=ubox,
                    options={"maxiter": remaining, "ftol": ftol * abs(f0)},
                )
            except _Budget:
                status, message = 9, "iteration limit reached"
                break
            except (FlowSolverError, ShapeParamError) as exc:
                status, message = -1, f"stopped: {exc}"
                break
            status, message = int(res.status), str(res.message)
            runs += 1
            if status not in _RESTARTABLE or runs > restarts:
                break
            best = min(records, key=lambda r: r["objective"])
            u = (np.asarray(best["x"]) - xref) / scale
            emit(
                "restart",
                {
                    "phase": name,
                    "status": status,
                    "message": message,
                    "iteration": len(records) - 1,
                },
            )
    best = min(records, key=lambda r: r["objective"])
    x_best = np.asarray(best["x"], dtype=np.float64)
    final = evaluation(x_best)
    return PhaseResult(
        name=name,
        x0=xref,
        x=x_best,
        start=start,
        final=final,
        iterations=records,
        status=status,
        message=message,
        n_evaluations=stats["evaluations"],
        n_gradients=stats["gradients"],
        n_replayed=stats["replayed"],
        min_margin=float(geometry_checks["min_margin"]),
        max_residual=float(geometry_checks["max_residual"]),
        seconds=stats["seconds"],
        evaluations=list(seen.values()),
    )

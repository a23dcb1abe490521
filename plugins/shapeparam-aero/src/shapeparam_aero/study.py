"""The two-phase constrained airfoil optimization of paper §5.B, end to end.

:func:`run_study` builds the phase I parameterization (Fig. 13), sets each design point's
starting angle of attack by a fixed-lift analysis of the NACA 0012, optimizes (phase I),
enriches the parameterization on the phase I surface (Fig. 15: rebase, reset lattice, four pilot
points near the trailing edge), optimizes again (phase II), and re-analyses the three airfoils
on the validation mesh.  Everything computed goes to the checkpoint, so an interrupted run
resumes where it stopped (see :mod:`shapeparam_aero.checkpoint`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shapeparam.errors import InputError, ShapeParamError

from .checkpoint import Checkpoint, PhaseLog
from .evaluator import FlowEvaluator, unit_chord
from .flow import AirfoilAnalysis, AirfoilSolver
from .objective import PAPER_POINTS, DesignPoint
from .optimize import PhaseResult, optimize_phase
from .parallel import FlowCase, ParallelAnalyzer
from .parameterization import PHASE1_PILOTS, PHASE2_PILOTS, AirfoilParameterization, PilotSpec

__all__ = ["PhaseShape", "StudyConfig", "StudyResult", "run_study"]

EventHandler = Callable[[str, dict[str, Any]], None]

#: Configuration keys that may change when a run is resumed.
MUTABLE = ("phase1_iterations", "phase2_iterations", "workers", "validate", "validate_at_alpha")


@dataclass(frozen=True)
class StudyConfig:
    """Settings of :func:`run_study`.

    Parameters
    ----------
    n_points : int
        Vertices of the NACA 0012 polyline.
    lattice : (2,) int
        Lattice control points (paper 18 x 7).
    energy : str
        Lattice energy (paper ``"elastic"``).
    mesh : (3,) int
        TSFOIL mesh of the optimization ``(n_x, n_y, n_airfoil)``.
    validation_mesh : (3,) int
        Mesh of the final re-analysis (default: TSFOIL's recommended 200 x 80 x 100).
    points : sequence of DesignPoint
        Design points (paper: M 0.75, C*_L 0.63, 0.42, 0.81).
    phase1_iterations, phase2_iterations : int
        SLSQP iteration limits.
    workers : int
        Flow-analysis worker processes (0: in this process).
    geometry_step, alpha_step : float
        Finite-difference steps (chords, degrees).
    max_sweeps : int
        TSFOIL relaxation sweeps per analysis at most.
    tolerance : float
        TSFOIL convergence tolerance on C_L and C_M per block of sweeps.
    lift_tolerance : float
        C_L tolerance of the fixed-lift analyses (start angles, validation).
    phase1_pilots, phase2_pilots : sequence of PilotSpec
    validate : bool
        Re-analyse the initial and optimized airfoils at fixed lift on ``validation_mesh``.
    validate_at_alpha : bool
        Also re-analyse them there at the optimizer's angles of attack, from cold starts (as
        many analyses again; ``demo airfoil-opt --quick`` leaves it out).
    """

    n_points: int = 201
    lattice: tuple[int, int] = (18, 7)
    energy: str = "elastic"
    mesh: tuple[int, int, int] = (160, 64, 80)
    validation_mesh: tuple[int, int, int] = (200, 80, 100)
    points: tuple[DesignPoint, ...] = PAPER_POINTS
    phase1_iterations: int = 20
    phase2_iterations: int = 10
    workers: int = 2
    geometry_step: float = 2e-3
    alpha_step: float = 0.02
    max_sweeps: int = 20000
    tolerance: float = 1e-6
    lift_tolerance: float = 5e-4
    phase1_pilots: tuple[PilotSpec, ...] = PHASE1_PILOTS
    phase2_pilots: tuple[PilotSpec, ...] = PHASE2_PILOTS
    validate: bool = True
    validate_at_alpha: bool = True

    def __post_init__(self) -> None:
        for key in ("mesh", "validation_mesh"):
            value = tuple(int(v) for v in getattr(self, key))
            if len(value) != 3:
                raise InputError(f"`{key}` must be (n_x, n_y, n_airfoil), got {value!r}")
            object.__setattr__(self, key, value)
        object.__setattr__(self, "lattice", tuple(int(v) for v in self.lattice))
        object.__setattr__(self, "points", tuple(self.points))
        object.__setattr__(self, "phase1_pilots", tuple(self.phase1_pilots))
        object.__setattr__(self, "phase2_pilots", tuple(self.phase2_pilots))
        for key in ("phase1_iterations", "phase2_iterations", "workers"):
            if not isinstance(getattr(self, key), int) or getattr(self, key) < 0:
                raise InputError(
                    f"`{key}` must be a nonnegative integer, got {getattr(self, key)!r}"
                )
        if sum(p.primary for p in self.points) != 1:
            raise InputError("exactly one design point must be `primary`")

    def solver(self, mesh: Sequence[int] | None = None) -> AirfoilSolver:
        """The TSFOIL solver on ``mesh`` (default the optimization mesh)."""
        from .tsfoil import TsfoilSolver

        n_x, n_y, n_airfoil = self.mesh if mesh is None else mesh
        return TsfoilSolver(
            n_x=n_x,
            n_y=n_y,
            n_airfoil=n_airfoil,
            max_iterations=self.max_sweeps,
            tolerance=self.tolerance,
            lift_tolerance=self.lift_tolerance,
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON-able settings (the checkpoint's identity)."""
        out = dataclasses.asdict(self)
        out["points"] = [dataclasses.asdict(p) for p in self.points]
        out["phase1_pilots"] = [dataclasses.asdict(p) for p in self.phase1_pilots]
        out["phase2_pilots"] = [dataclasses.asdict(p) for p in self.phase2_pilots]
        for key in ("lattice", "mesh", "validation_mesh"):
            out[key] = list(out[key])
        return out


@dataclass
class PhaseShape:
    """An airfoil with what is needed to draw it (Fig. 14b/16b).

    Attributes
    ----------
    points : (n, 2) ndarray
    lattice : Deformer
        The lattice the shape was deformed with, at rest.
    D : (n_control, 2) ndarray
        Its control displacements.
    moved, pinned : list of int
        Vertices of the design-variable parameters and of the pinned ones.
    new : list of int
        Vertices of the parameters added by the enrichment (phase II).
    thickness : dict
        Measured thickness per bounded variable.
    """

    points: NDArray
    lattice: Any
    D: NDArray
    moved: list[int]
    pinned: list[int]
    new: list[int] = field(default_factory=list)
    thickness: dict[str, float] = field(default_factory=dict)


@dataclass
class StudyResult:
    """Everything :func:`run_study` produced.

    Attributes
    ----------
    config : StudyConfig
    initial : dict
        Start angles and fixed-lift analyses of the NACA 0012 on the optimization mesh.
    phase1, phase2 : PhaseResult or None
    shapes : dict of str to PhaseShape
        ``"initial"``, ``"phase1"``, ``"phase2"``.
    enrichment : dict
        ``surface_change`` (max distance between the phase I surface and the enriched model's
        surface at the carried-over design), ``lattice_reset`` (max control displacement right
        after the rebase), ``variables`` before and after.
    validation : dict
        Fixed-lift analyses on the validation mesh: ``{shape: {point label: record}}`` (a
        record with ``"failed"`` where the lift could not be met).
    validation_alpha : dict
        Analyses on the validation mesh at the optimizer's angles of attack, same layout.
    cp : dict
        Pressure distributions at the primary point per shape (validation mesh, fixed lift).
    bounds : dict
        Lower bounds of the thickness variables.
    wall_seconds : float
        Wall time of this call.
    resumed : bool
        Whether a checkpoint was resumed.
    """

    config: StudyConfig
    initial: dict[str, Any]
    phase1: PhaseResult | None
    phase2: PhaseResult | None
    shapes: dict[str, PhaseShape]
    enrichment: dict[str, Any]
    validation: dict[str, Any]
    cp: dict[str, Any]
    bounds: dict[str, float]
    wall_seconds: float
    resumed: bool
    validation_alpha: dict[str, Any] = field(default_factory=dict)


def _flow_record(res: AirfoilAnalysis | Exception) -> dict[str, Any]:
    if isinstance(res, Exception):
        return {"failed": str(res)}
    return {
        "cl": res.cl,
        "cd": res.cd,
        "cm": res.cm,
        "alpha": res.alpha,
        "converged": res.converged,
        "sweeps": int(res.info.get("iterations", 0)),
        "x": res.x.tolist(),
        "cp_upper": res.cp_upper.tolist(),
        "cp_lower": res.cp_lower.tolist(),
    }


def _run(cases: list[FlowCase], solver: AirfoilSolver, pool: ParallelAnalyzer | None) -> list[Any]:
    if pool is not None:
        return pool.map(cases, return_exceptions=True)
    out: list[Any] = []
    for case in cases:
        try:
            out.append(case.run(solver))
        except ShapeParamError as exc:
            out.append(exc)
    return out


def _fixed_lift(
    cases: list[FlowCase], solver: AirfoilSolver, pool: ParallelAnalyzer | None, *, retries: int = 2
) -> list[Any]:
    """Fixed-lift analyses; a failed one is retried here with a 4x, then 16x looser C_L tolerance.

    Near C_L 0.81 at M 0.75 TSFOIL's lift rises by about 1 per degree and its converged C_L
    carries noise, so the secant iteration can miss a tight tolerance.  The C_L actually
    reached is part of every result.
    """
    results = _run(cases, solver, pool)
    tol = getattr(solver, "lift_tolerance", None)
    if tol is None or not dataclasses.is_dataclass(solver):
        return results
    for attempt in range(1, retries + 1):
        bad = [i for i, r in enumerate(results) if isinstance(r, Exception)]
        if not bad:
            break
        looser = dataclasses.replace(solver, lift_tolerance=tol * 4**attempt)
        for i in bad:
            try:
                results[i] = cases[i].run(looser)
            except ShapeParamError as exc:
                results[i] = exc
    return results


def _shape(space: AirfoilParameterization, new: Sequence[str] = ()) -> PhaseShape:
    model = space.model
    P = model.points
    theta = space.vector()
    new_vertices = sorted({int(v) for name in new for v in model[name].vertices})
    return PhaseShape(
        points=P,
        lattice=model.deformer,
        D=model.D,
        moved=[v for v in space.moved_vertices() if v not in new_vertices],
        pinned=space.pinned_vertices(),
        new=new_vertices,
        thickness=dict(space.check(theta, P)["thickness"]),
    )


def run_study(
    config: StudyConfig | None = None,
    *,
    solver: AirfoilSolver | None = None,
    validation_solver: AirfoilSolver | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = True,
    on_event: EventHandler | None = None,
) -> StudyResult:
    """Run (or resume) the two-phase optimization.

    Parameters
    ----------
    config : StudyConfig, optional
    solver, validation_solver : AirfoilSolver, optional
        Flow solvers of the optimization and of the validation (default: TSFOIL on
        ``config.mesh`` and ``config.validation_mesh``).
    checkpoint : path, optional
        Checkpoint file (written after every evaluation).  None: in memory only.
    resume : bool
        Resume from an existing checkpoint (default); False starts afresh and replaces it.
    on_event : callable, optional
        ``on_event(kind, data)``: the events of :func:`optimize_phase` plus ``"stage"``
        (``{"stage": name, ...}``) at each step of the study.

    Returns
    -------
    StudyResult
    """
    cfg = config or StudyConfig()
    emit = on_event or (lambda kind, data: None)
    t0 = time.perf_counter()
    ck = Checkpoint(checkpoint, cfg.as_dict(), resume=resume, mutable=MUTABLE)
    solver = cfg.solver() if solver is None else solver
    check = getattr(solver, "check_available", None)
    if check is not None:
        check()  # the install hint before any work
    pool = ParallelAnalyzer(solver, max_workers=cfg.workers) if cfg.workers > 0 else None
    try:
        space = AirfoilParameterization(
            cfg.n_points, lattice_shape=cfg.lattice, energy=cfg.energy, pilots=cfg.phase1_pilots
        )
        bounds = {
            name: float(space.bounds_array[space.index(name), 0])
            for name in space.thickness_names()
        }
        shapes = {"initial": _shape(space)}
        emit("stage", {"stage": "start angles", "resumed": ck.resumed})
        initial = _start_angles(cfg, space, solver, pool, ck.section("initial"), ck.save)
        x0 = np.concatenate([space.vector(), initial["alpha"]])

        emit("stage", {"stage": "phase1", "variables": space.n_variables})
        ev1 = FlowEvaluator(
            space,
            solver,
            cfg.points,
            workers=cfg.workers,
            pool=pool,
            geometry_step=cfg.geometry_step,
            alpha_step=cfg.alpha_step,
        )
        phase1 = optimize_phase(
            ev1,
            x0,
            name="phase1",
            max_iter=cfg.phase1_iterations,
            log=ck.section("phase1"),
            save=ck.save,
            on_event=emit,
        )
        theta1, alpha1 = ev1.split(phase1.x)
        space.shape(theta1)
        shapes["phase1"] = _shape(space)

        emit("stage", {"stage": "enrichment"})
        n_before = space.n_variables
        theta2 = space.enrich(theta1, cfg.phase2_pilots)
        lattice_reset = float(np.abs(space.model.D).max())
        P2 = space.shape(theta2)
        enrichment = {
            "surface_change": float(np.abs(P2 - shapes["phase1"].points).max()),
            "lattice_reset": lattice_reset,
            "variables_before": n_before,
            "variables_after": space.n_variables,
            "new_variables": space.variables[n_before:],
        }

        emit("stage", {"stage": "phase2", "variables": space.n_variables})
        ev2 = FlowEvaluator(
            space,
            solver,
            cfg.points,
            workers=cfg.workers,
            pool=pool,
            geometry_step=cfg.geometry_step,
            alpha_step=cfg.alpha_step,
        )
        phase2 = optimize_phase(
            ev2,
            np.concatenate([theta2, alpha1]),
            name="phase2",
            max_iter=cfg.phase2_iterations,
            log=ck.section("phase2"),
            save=ck.save,
            on_event=emit,
        )
        theta_f, _ = ev2.split(phase2.x)
        space.shape(theta_f)
        shapes["phase2"] = _shape(space, [s.name for s in cfg.phase2_pilots])
    finally:
        if pool is not None:
            pool.close()

    validation: dict[str, Any] = {}
    at_alpha: dict[str, Any] = {}
    cp: dict[str, Any] = {}
    if cfg.validate:
        emit("stage", {"stage": "validation", "mesh": list(cfg.validation_mesh)})
        vsolver = validation_solver or cfg.solver(cfg.validation_mesh)
        alphas = {
            "initial": phase1.start.alpha,
            "phase1": phase1.final.alpha,
            "phase2": phase2.final.alpha,
        }
        validation, at_alpha, cp = _validate(
            cfg, vsolver, shapes, alphas, ck.section("validation"), ck.save
        )
    return StudyResult(
        config=cfg,
        initial=initial,
        phase1=phase1,
        phase2=phase2,
        shapes=shapes,
        enrichment=enrichment,
        validation=validation,
        cp=cp,
        bounds=bounds,
        wall_seconds=time.perf_counter() - t0,
        resumed=ck.resumed,
        validation_alpha=at_alpha,
    )


def _start_angles(
    cfg: StudyConfig,
    space: AirfoilParameterization,
    solver: AirfoilSolver,
    pool: ParallelAnalyzer | None,
    log: PhaseLog,
    save: Callable[[], None],
) -> dict[str, Any]:
    """Angles of attack at which the baseline meets each C*_L (fixed-lift analyses)."""
    if "alpha" not in log.extra:
        pts, _ = unit_chord(space.model.points)
        cases = [FlowCase(pts, mach=p.mach, cl=p.cl_target) for p in cfg.points]
        results = _fixed_lift(cases, solver, pool)
        for res in results:
            if isinstance(res, Exception):
                raise res
        log.extra["alpha"] = [float(r.alpha) for r in results]
        log.extra["analyses"] = [_flow_record(r) for r in results]
        save()
    return {
        "alpha": np.array(log.extra["alpha"], dtype=np.float64),
        "analyses": log.extra["analyses"],
    }


def _validate(
    cfg: StudyConfig,
    solver: AirfoilSolver,
    shapes: dict[str, PhaseShape],
    alphas: dict[str, NDArray],
    log: PhaseLog,
    save: Callable[[], None],
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """Every shape at every design point on the validation mesh: at fixed lift, and at the
    optimizer's angles of attack (cold starts, so no solution branch is inherited)."""
    names = list(shapes)
    pool = None
    try:
        keys = ("fixed_lift", "fixed_alpha") if cfg.validate_at_alpha else ("fixed_lift",)
        if any(key not in log.extra for key in keys):
            pool = ParallelAnalyzer(solver, max_workers=cfg.workers) if cfg.workers > 0 else None
        for key in keys:
            if key in log.extra:
                continue
            cases = []
            for n in names:
                pts = unit_chord(shapes[n].points)[0]
                for j, p in enumerate(cfg.points):
                    if key == "fixed_lift":
                        cases.append(FlowCase(pts, mach=p.mach, cl=p.cl_target))
                    else:
                        cases.append(FlowCase(pts, mach=p.mach, alpha=float(alphas[n][j])))
            results = (
                _fixed_lift(cases, solver, pool)
                if key == "fixed_lift"
                else _run(cases, solver, pool)
            )
            it = iter(results)
            log.extra[key] = {
                n: {p.label: _flow_record(next(it)) for p in cfg.points} for n in names
            }
            save()
    finally:
        if pool is not None:
            pool.close()
    data = log.extra["fixed_lift"]
    primary = next(p for p in cfg.points if p.primary).label
    cp = {n: data[n][primary] for n in data}
    return data, log.extra.get("fixed_alpha", {}), cp

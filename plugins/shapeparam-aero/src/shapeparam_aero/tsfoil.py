r"""The TSFOIL flow solver (NASA's TSFOIL2 through the `pytsfoil` package).

TSFOIL solves the transonic small-disturbance potential equation

.. math::

    \left[K - (\gamma + 1)\,\phi_x\right]\phi_{xx} + \phi_{yy} = 0

on a Cartesian mesh around the airfoil's mean line, by successive line over-relaxation with
Murman–Cole type-dependent differencing: shocks are captured, and the wave drag is the
momentum loss integrated along them.  The flow is inviscid and irrotational (no boundary layer,
no entropy or vorticity behind the shocks), and the wall condition is applied on the chord
plane, so the model is meant for thin airfoils and weak shocks.

How the solver is driven
------------------------
Every analysis runs in a fresh temporary working directory (pytsfoil changes the process's
working directory to it) and restores the caller's working directory afterwards, even on error.
The Fortran state is global to the process, so analyses in one process are serialised by a lock;
parallel analyses need worker processes (:mod:`shapeparam_aero.parallel`).

pytsfoil's ``PyTSFoil.run`` is reproduced step by step, except that the relaxation sweeps run in
blocks of ``check_every`` sweeps (bit for bit the same iterates as one long run): the analysis is
*converged* when, over one block, C_L and C_M change by at most ``tolerance`` and the potential by
at most ``potential_tolerance``.  TSFOIL's own test (stop at the first sweep whose largest
correction is below ``CVERGE``) is switched off (``CVERGE = 0``): with a shock that correction
oscillates, stalling near 5e-4 or dipping below 1e-5 on one sweep while C_L is still drifting.
Fixed-lift analyses re-solve at each new angle from the previous solution (a warm start).

Warm starts across airfoils: every result carries its converged potential (``state``), and an
analysis given ``start=`` (same mesh and Mach number) starts its sweeps from that field instead
of from rest.  The mesh does not depend on the airfoil, so the field is a valid initial guess
for a nearby shape; it is rescaled by the ratio of the similarity factors ``CPFACT`` (which
depend on the thickness) so that the *physical* perturbation potential is carried over.  The
answer is the same converged solution (to the convergence tolerance); only fewer sweeps are
needed — the intended use is the perturbed designs of a finite-difference gradient.

pytsfoil 0.3.5 omits the scale factor ``CDFACT`` from the wave drag of shocks on the *lower*
surface (its ``cdcole_python``), which makes that drag about 28 times too large for a 12 %
airfoil at M = 0.75.  When the faulty line is present, the lower-surface shock drag is computed
separately and rescaled; ``info["lower_shock_drag_fixed"]`` records it.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import inspect
import io
import math
import os
import shutil
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from shapeparam.errors import InputError, ShapeParamError

from .flow import (
    AirfoilAnalysis,
    AirfoilSolver,
    FlowSolverError,
    FlowSolverUnavailableError,
    solve_for_lift,
    thin_airfoil_slope,
)

__all__ = ["INSTALL_HINT", "TsfoilSolver", "tsfoil_available"]

INSTALL_HINT = (
    "the TSFOIL flow solver needs the aerodynamics plugin and its pytsfoil: "
    "`pip install shapeparam-aero` (from a checkout: `pip install -e plugins/shapeparam-aero`; "
    "it installs pytsfoil, which compiles its Fortran core on "
    "first import and needs the gfortran compiler, e.g. `apt-get install gfortran`, and the "
    "meson and ninja build tools, `pip install meson ninja`)"
)

# the line of pytsfoil's cdcole_python that drops CDFACT from the lower-surface shock drag
_LOWER_SHOCK_LINE = "cdsk = -self._gam1 / 6.0 * (-sum_val)"

_LOCK = threading.RLock()  # one Fortran state and one working directory per process


@dataclass(frozen=True)
class _Backend:
    cls: type  # PyTSFoil subclass
    tsf: Any  # the f2py module tsfoil_fortran
    version: str
    fix_lower_shock: bool


@functools.cache
def _backend() -> _Backend:
    """Import pytsfoil (silently), or raise :class:`FlowSolverUnavailableError`."""
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            pkg = importlib.import_module("pytsfoil")
    except ImportError as exc:
        raise FlowSolverUnavailableError(f"{INSTALL_HINT} [{exc}]") from exc
    log = out.getvalue().strip()
    if not getattr(pkg, "_fortran_available", True):
        raise FlowSolverUnavailableError(
            f"pytsfoil is installed but its Fortran extension could not be compiled; "
            f"{INSTALL_HINT}. pytsfoil said: {log}"
        )
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            impl = importlib.import_module("pytsfoil.pytsfoil")
    except (ImportError, SystemExit) as exc:  # pytsfoil.pytsfoil calls sys.exit(1) on failure
        raise FlowSolverUnavailableError(
            f"pytsfoil's Fortran extension does not load; {INSTALL_HINT}. "
            f"pytsfoil said: {out.getvalue().strip()}"
        ) from exc

    class _PyTSFoil(impl.PyTSFoil):  # type: ignore[name-defined, misc]
        """PyTSFoil whose shock search can skip one mesh line (to split the wave drag)."""

        skip_line: int | None = None

        def _findsk(self, istart: int, iend: int, j_line: int, son_vel: float) -> int:
            if j_line == self.skip_line:
                return -iend
            return super()._findsk(istart, iend, j_line, son_vel)

    try:
        fix = _LOWER_SHOCK_LINE in inspect.getsource(impl.PyTSFoil.cdcole_python)
    except (OSError, TypeError):  # pragma: no cover - sources not shipped
        fix = False
    return _Backend(_PyTSFoil, impl.tsf, str(getattr(pkg, "__version__", "?")), fix)


def tsfoil_available() -> tuple[bool, str]:
    """Whether pytsfoil can be used here, and if not, why.

    Returns
    -------
    available : bool
    reason : str
        Empty when available; otherwise the installation hint and the original error.
    """
    try:
        _backend()
    except FlowSolverUnavailableError as exc:
        return False, str(exc)
    return True, ""


@contextlib.contextmanager
def _scratch_dir(parent: str | None) -> Iterator[str]:
    """A temporary working directory; the caller's working directory is restored on exit."""
    cwd = os.getcwd()
    path = tempfile.mkdtemp(prefix="shapeparam-tsfoil-", dir=parent)
    try:
        yield path
    finally:
        os.chdir(cwd)
        shutil.rmtree(path, ignore_errors=True)


@dataclass(frozen=True, eq=False)
class _TsfoilState:
    """TSFOIL's solution state after an analysis, for a warm start (pickled to workers)."""

    mesh: tuple[int, int, int]  # (n_x, n_y, n_airfoil) as configured
    mach: float
    cpfact: float  # similarity factor of the potential (depends on the thickness)
    p: NDArray  # float32 potential field, (jmax + 2, imax + 2)
    circff: float
    circte: float
    dub: float
    pjump: NDArray  # float32 jump of the potential along the wake, (imax,)


@dataclass(frozen=True)
class TsfoilSolver(AirfoilSolver):
    """Inviscid transonic small-disturbance analysis by TSFOIL (pytsfoil).

    Parameters
    ----------
    n_x, n_y : int
        Mesh points along x (including ``n_airfoil`` on the chord) and along y.  The default
        200 x 80 with 100 on the chord is pytsfoil's recommended mesh
        (``run_airfoil_analysis``).  Coarser meshes move the drag (120 x 60: +2 % at NACA 0012,
        M = 0.75, C_L = 0.63) or fail (pytsfoil's class default 81 x 60 diverges there).
    n_airfoil : int
        Mesh points on the chord (pressures are reported there).
    eps : float
        TSFOIL's artificial-viscosity parameter ``EPS`` (pytsfoil's recommended 0.5).
    max_iterations : int
        Largest number of relaxation sweeps per angle of attack.
    check_every : int
        Sweeps between convergence checks (at least 100, TSFOIL's delay before its trailing-edge
        shock correction may engage).
    tolerance : float
        Largest change of C_L and C_M over ``check_every`` sweeps for convergence.
    potential_tolerance : float
        Largest change of the (scaled) potential over ``check_every`` sweeps for convergence.
    lift_tolerance : float
        Absolute tolerance on C_L in fixed-lift analyses.
    workdir_parent : str, optional
        Where the temporary working directories are made (default: the system's temp dir).

    Examples
    --------
    >>> solver = TsfoilSolver()                          # doctest: +SKIP
    >>> res = solver.analyze(points, mach=0.75, cl=0.63)  # doctest: +SKIP
    >>> res.alpha, res.cd                                 # doctest: +SKIP
    """

    n_x: int = 200
    n_y: int = 80
    n_airfoil: int = 100
    eps: float = 0.5
    max_iterations: int = 30000
    check_every: int = 250
    tolerance: float = 1e-6
    potential_tolerance: float = 1e-4
    lift_tolerance: float = 5e-5
    workdir_parent: str | None = None

    name: ClassVar[str] = "tsfoil"
    mach_range: ClassVar[tuple[float, float]] = (0.5, 1.0)
    alpha_range: ClassVar[tuple[float, float]] = (-9.0, 9.0)
    supports_warm_start: ClassVar[bool] = True

    def __post_init__(self) -> None:
        for key in ("n_x", "n_y", "n_airfoil", "max_iterations", "check_every"):
            if not isinstance(getattr(self, key), (int, np.integer)):
                raise InputError(f"`{key}` must be an integer, got {getattr(self, key)!r}")
        if not 11 <= self.n_airfoil <= self.n_x - 20:
            raise InputError(
                f"`n_airfoil` = {self.n_airfoil} must be between 11 and n_x - 20 = {self.n_x - 20}"
            )
        if not self.n_x <= 998:
            raise InputError(f"`n_x` = {self.n_x} exceeds TSFOIL's limit of 998 points")
        if not 20 <= self.n_y <= 998:
            raise InputError(f"`n_y` = {self.n_y} must be between 20 and 998")
        if self.check_every < 100:
            raise InputError(f"`check_every` = {self.check_every} must be at least 100")
        if self.max_iterations < self.check_every:
            raise InputError(
                f"`max_iterations` = {self.max_iterations} is below `check_every` = "
                f"{self.check_every}"
            )
        for key in ("eps", "tolerance", "potential_tolerance", "lift_tolerance"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"`{key}` must be positive, got {value!r}")

    @classmethod
    def fine(cls, **options: Any) -> TsfoilSolver:
        """A solver on a finer mesh, 300 x 100 with 150 points on the chord."""
        return cls(**{"n_x": 300, "n_y": 100, "n_airfoil": 150, **options})

    @classmethod
    def unavailable_reason(cls) -> str | None:
        """Why TSFOIL cannot run here (pytsfoil missing or its Fortran build failed), or None."""
        ok, why = tsfoil_available()
        return None if ok else why

    @staticmethod
    def check_available() -> None:
        """Raise :class:`FlowSolverUnavailableError` when pytsfoil cannot be used."""
        _backend()

    # ------------------------------------------------------------------ AirfoilSolver
    def analyze_at_alpha(
        self, points: NDArray, *, mach: float, alpha: float, start: AirfoilAnalysis | None = None
    ) -> AirfoilAnalysis:
        with self._session(points, mach, alpha, start) as run:
            return run.solve()

    def analyze_at_lift(
        self, points: NDArray, *, mach: float, cl: float, start: AirfoilAnalysis | None = None
    ) -> AirfoilAnalysis:
        # start at half the thin-airfoil angle: the transonic lift slope is steeper, and an
        # overshoot into a trailing-edge shock gives TSFOIL's least reliable solutions; a
        # warm start begins at the angle of the solution it starts from
        slope = 2.0 * thin_airfoil_slope(mach)
        alpha0 = cl / slope if start is None or start.state is None else start.alpha
        alpha0 = min(max(alpha0, self.alpha_range[0]), self.alpha_range[1])
        with self._session(points, mach, alpha0, start) as run:

            def evaluate(alpha: float) -> AirfoilAnalysis:
                run.set_alpha(alpha)
                return run.solve()

            return solve_for_lift(
                evaluate,
                cl,
                alpha0=alpha0,
                slope0=slope,
                tol=self.lift_tolerance,
                alpha_range=self.alpha_range,
            )

    # ------------------------------------------------------------------ internals
    def _start_state(self, start: AirfoilAnalysis | None, mach: float) -> _TsfoilState | None:
        """The warm-start state of ``start``, checked against this solver and ``mach``."""
        if start is None or start.state is None:
            return None
        state = start.state
        if not isinstance(state, _TsfoilState):
            raise InputError(f"`start` holds a {type(state).__name__} state, not a TSFOIL solution")
        mesh = (self.n_x, self.n_y, self.n_airfoil)
        if state.mesh != mesh or state.mach != mach:
            raise InputError(
                f"`start` was computed on the mesh {state.mesh} at M = {state.mach:g}; this "
                f"analysis uses the mesh {mesh} at M = {mach:g} (a warm start needs both equal)"
            )
        return state

    @contextlib.contextmanager
    def _session(
        self, points: NDArray, mach: float, alpha: float, start: AirfoilAnalysis | None = None
    ) -> Iterator[_Session]:
        state = self._start_state(start, mach)
        backend = _backend()
        with _LOCK, _scratch_dir(self.workdir_parent) as workdir:
            run = _Session(backend, self, mach, alpha)
            try:
                run.set_up(points, workdir)
                if state is not None:
                    run.restore(state)
                yield run
            except ShapeParamError:
                raise
            except Exception as exc:
                log = run.log.getvalue().strip()
                raise FlowSolverError(
                    f"TSFOIL failed at M = {mach:g}, alpha = {run.alpha:g} deg: "
                    f"{type(exc).__name__}: {exc}" + (f" (pytsfoil said: {log})" if log else "")
                ) from exc


class _Session:
    """One TSFOIL set-up (airfoil, Mach number, mesh) in this process's Fortran state."""

    def __init__(self, backend: _Backend, solver: TsfoilSolver, mach: float, alpha: float) -> None:
        self.backend = backend
        self.solver = solver
        self.mach = mach
        self.alpha = alpha
        self.log = io.StringIO()  # whatever pytsfoil prints
        self.t0 = time.perf_counter()
        self.warm = False

    def quiet(self) -> contextlib.redirect_stdout[io.StringIO]:
        """Capture pytsfoil's prints (the library never prints)."""
        return contextlib.redirect_stdout(self.log)

    def set_up(self, points: NDArray, workdir: str) -> None:
        """PyTSFoil.run() up to the relaxation sweeps: airfoil, mesh, scaling, coefficients."""
        tsf, solver = self.backend.tsf, self.solver
        with self.quiet():
            ts = self.backend.cls(airfoil_coordinates=points, work_dir=workdir, output_dir=workdir)
            ts.set_config(
                EMACH=self.mach,
                ALPHA=self.alpha,
                MAXIT=solver.check_every,
                CVERGE=0.0,
                DVERGE=10.0,
                EPS=solver.eps,
                RIGF=0.0,
                NWDGE=0,
                WCIRC=1.0,
                SIMDEF=3,
                WE=[1.8, 1.9, 1.95],
                n_point_x=solver.n_x,
                n_point_y=solver.n_y,
                n_point_airfoil=solver.n_airfoil,
                flag_CFS=True,
                flag_output=False,
                flag_output_summary=False,
                flag_output_shock=False,
                flag_output_field=False,
                flag_print_info=False,
            )
            ts.initialize_data()
            ts.set_airfoil()
            ts.set_mesh()
            ts.compute_mesh_indices()
            ts.compute_scale()
            ts.compute_far_field_bc()
            ts.compute_geometry_derivatives()
            tsf.solver_base.difcoe()
            tsf.solver_functions.setbc(0)
        self.ts = ts

    def restore(self, state: _TsfoilState) -> None:
        """Start the sweeps from a previous solution (see the module notes on warm starts)."""
        sd = self.backend.tsf.solver_data
        imax = int(self.backend.tsf.common_data.imax)
        ratio = np.float32(state.cpfact / self.ts._cpfact)
        rows, cols = state.p.shape
        sd.p[:rows, :cols] = state.p * ratio
        sd.pjump[:imax] = state.pjump * ratio
        sd.circff = np.float32(state.circff * ratio)
        sd.circte = np.float32(state.circte * ratio)
        sd.dub = np.float32(state.dub)
        self.warm = True

    def set_alpha(self, alpha: float) -> None:
        """Change the angle of attack, keeping the current solution as the initial guess."""
        if alpha == self.alpha:
            return
        tsf = self.backend.tsf
        tsf.common_data.alpha = np.float32(alpha / self.ts._vfact)
        self.ts.config["ALPHA"] = alpha
        tsf.solver_functions.setbc(0)
        self.alpha = alpha

    def solve(self) -> AirfoilAnalysis:
        """Relax to convergence (or ``max_iterations``) and collect the result."""
        tsf, solver = self.backend.tsf, self.solver
        imax, jmax = int(tsf.common_data.imax), int(tsf.common_data.jmax)
        field = (slice(0, jmax + 2), slice(0, imax + 2))
        clfact, cmfact = tsf.solver_data.clfact, tsf.solver_data.cmfact
        history: list[tuple[int, float, float, float]] = []
        iterations, converged = 0, False
        while iterations < solver.max_iterations and not converged:
            before = np.array(tsf.solver_data.p[field], dtype=np.float64)
            tsf.main_iteration.solve()
            iterations += solver.check_every
            if bool(tsf.solver_data.abort1):
                raise FlowSolverError(
                    f"TSFOIL diverged at M = {self.mach:g}, alpha = {self.alpha:g} deg after "
                    f"{iterations} sweeps (largest correction above DVERGE = 10)"
                )
            cl = float(tsf.solver_base.lift(clfact))
            cm = float(tsf.solver_base.pitch(cmfact))
            dp = float(np.max(np.abs(np.asarray(tsf.solver_data.p[field]) - before)))
            if not (math.isfinite(cl) and math.isfinite(cm) and math.isfinite(dp)):
                raise FlowSolverError(
                    f"TSFOIL produced a non-finite solution at M = {self.mach:g}, "
                    f"alpha = {self.alpha:g} deg after {iterations} sweeps"
                )
            if history:
                _, cl0, cm0, _ = history[-1]
                converged = (
                    abs(cl - cl0) <= solver.tolerance
                    and abs(cm - cm0) <= solver.tolerance
                    and dp <= solver.potential_tolerance
                )
            history.append((iterations, cl, cm, dp))
        return self._result(converged, iterations, history)

    def _result(
        self, converged: bool, iterations: int, history: list[tuple[int, float, float, float]]
    ) -> AirfoilAnalysis:
        ts, tsf = self.ts, self.backend.tsf
        with self.quiet():
            ts.compute_data_summary()
            ts.output_surface()
            cd_wave, cd_contour, fixed = self._drag()
        s = ts.data_summary
        ile, ite = int(ts.mesh["ile"]), int(ts.mesh["ite"])
        chord = slice(ile, ite + 1)
        values = (float(s["cl"]), cd_wave, float(s["cm"]))
        if not all(math.isfinite(v) for v in values):
            raise FlowSolverError(
                f"TSFOIL returned non-finite coefficients (C_L, C_D, C_M) = {values} at "
                f"M = {self.mach:g}, alpha = {self.alpha:g} deg"
            )
        info = {
            "solver": "tsfoil",
            "pytsfoil_version": self.backend.version,
            "iterations": iterations,
            "history": history,
            "cd_wave": cd_wave,
            "cd_contour": cd_contour,
            "cd_momentum": cd_wave + cd_contour,
            "lower_shock_drag_fixed": fixed,
            "cfs_triggered": bool(tsf.common_data.cfs_triggered),
            "cpstar": float(s["cpstar"]),
            "thickness": float(ts.airfoil["t_max"]),
            "mach_upper": np.asarray(s["mau"], dtype=np.float64)[chord].copy(),
            "mach_lower": np.asarray(s["mal"], dtype=np.float64)[chord].copy(),
            "mesh": (int(ts.config["n_point_x"]), int(ts.config["n_point_y"]), int(ite - ile + 1)),
            "seconds": time.perf_counter() - self.t0,
            "warm_start": self.warm,
        }
        imax, jmax = int(tsf.common_data.imax), int(tsf.common_data.jmax)
        sd = tsf.solver_data
        state = _TsfoilState(
            mesh=(self.solver.n_x, self.solver.n_y, self.solver.n_airfoil),
            mach=self.mach,
            cpfact=float(ts._cpfact),
            p=np.array(sd.p[: jmax + 2, : imax + 2], dtype=np.float32),
            circff=float(sd.circff),
            circte=float(sd.circte),
            dub=float(sd.dub),
            pjump=np.array(sd.pjump[:imax], dtype=np.float32),
        )
        return AirfoilAnalysis(
            cl=values[0],
            cd=cd_wave,
            cm=values[2],
            alpha=self.alpha,
            mach=self.mach,
            x=np.asarray(ts.mesh["xx"], dtype=np.float64)[chord],
            cp_upper=np.asarray(s["cpu"], dtype=np.float64)[chord],
            cp_lower=np.asarray(s["cpl"], dtype=np.float64)[chord],
            converged=converged,
            info=info,
            state=state,
        )

    def _drag(self) -> tuple[float, float, bool]:
        """Wave drag (shock integrals), the rest of the momentum contour, and whether fixed."""
        ts, tsf = self.ts, self.backend.tsf
        sonvel, delta = float(tsf.solver_data.sonvel), float(tsf.common_data.delta)
        ts.cdcole_python(sonvel, ts._yfact, delta)
        cd_wave = float(ts.data_summary["cd_wave"])
        cd_contour = float(ts.data_summary["cd_shape"])
        if not self.backend.fix_lower_shock:
            return cd_wave, cd_contour, False
        ts.skip_line = int(tsf.common_data.jlow)  # drop the lower-surface shocks
        try:
            ts.cdcole_python(sonvel, ts._yfact, delta)
            cd_upper = float(ts.data_summary["cd_wave"])
        finally:
            ts.skip_line = None
        cd_wave = cd_upper + ts._cdfact * (cd_wave - cd_upper)
        ts.data_summary["cd_wave"] = cd_wave
        ts.data_summary["cd"] = cd_wave + cd_contour
        return cd_wave, cd_contour, True

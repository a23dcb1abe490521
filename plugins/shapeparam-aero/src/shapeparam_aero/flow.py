r"""Airfoil flow analysis: airfoil geometry in, lift, drag and pressure out.

:class:`AirfoilSolver` is the airfoil layer on the one flow-solver interface of shapeparam,
:class:`shapeparam.flow.FlowSolver`: its :meth:`~AirfoilSolver.setup` / :meth:`~AirfoilSolver.run`
give a :class:`shapeparam.flow.FlowResult` in a run directory like every other flow solver, and
:meth:`~AirfoilSolver.analyze` is the in-memory airfoil call the optimization uses.

An airfoil solver analyses one two-dimensional airfoil at a free-stream Mach number, either at a
given angle of attack :math:`\alpha` or at a given lift coefficient :math:`C_L^*` (fixed-lift
analysis).  The result is an :class:`AirfoilAnalysis`.

Fixed-lift analysis solves :math:`C_L(\alpha) = C_L^*` for :math:`\alpha` by a safeguarded secant
iteration (:func:`solve_for_lift`), starting from the thin-airfoil estimate with the
Prandtl–Glauert factor,

.. math::

    \alpha_0 = \frac{C_L^* \sqrt{1 - M^2}}{2 \pi}.

A solver with a native fixed-lift mode, or a cheaper way of re-solving at a nearby angle (a warm
start), overrides :meth:`AirfoilSolver.analyze_at_lift`.

Airfoil convention
------------------
``points`` is an ``(n, 2)`` polyline in Selig order: from the trailing edge along the upper surface
to the leading edge and back along the lower surface to the trailing edge, chord along x from
0 (leading edge, the vertex of least x) to 1 (trailing edge).  A closed polyline stored without
repeating its first vertex is closed by appending it.
"""

from __future__ import annotations

import json
import math
from abc import abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shapeparam.errors import InputError
from shapeparam.flow import (
    FlowResult,
    FlowRun,
    FlowSolver,
    FlowSolverError,
    FlowSolverUnavailableError,
)
from shapeparam.geometry import as_points
from shapeparam.io.atomic import atomic_write

__all__ = [
    "AirfoilAnalysis",
    "AirfoilSolver",
    "FlowSolverError",
    "FlowSolverUnavailableError",
    "airfoil_points",
    "solve_for_lift",
    "thin_airfoil_slope",
]


@dataclass(frozen=True, eq=False)
class AirfoilAnalysis:
    """The outcome of one airfoil analysis (lift, drag, moment and surface pressure).

    :meth:`to_flow_result` turns it into the general :class:`shapeparam.flow.FlowResult`.

    Attributes
    ----------
    cl : float
        Lift coefficient.
    cd : float
        Drag coefficient computed by the solver (for an inviscid solver: the wave drag).
    cm : float
        Pitching-moment coefficient about the quarter chord.
    alpha : float
        Angle of attack in degrees (the given one, or the one found by a fixed-lift analysis).
    mach : float
        Free-stream Mach number.
    x : (k,) float
        Chord stations of the surface pressure, increasing from 0 to 1.
    cp_upper : (k,) float
        Pressure coefficient on the upper surface at ``x``.
    cp_lower : (k,) float
        Pressure coefficient on the lower surface at ``x``.
    converged : bool
        Whether the solver met its convergence criterion (and, in a fixed-lift analysis, the
        lift target).
    info : dict
        Solver-specific raw data (iteration history, drag breakdown, mesh, ...).
    state : object, optional
        Opaque solver state (for TSFOIL: the converged potential field) from which a later
        analysis of a nearby airfoil can start (``start=`` of :meth:`AirfoilSolver.analyze`).
        Not part of :meth:`as_dict`; ``None`` for solvers without warm starts.
    """

    cl: float
    cd: float
    cm: float
    alpha: float
    mach: float
    x: NDArray
    cp_upper: NDArray
    cp_lower: NDArray
    converged: bool
    info: Mapping[str, Any] = field(default_factory=dict)
    state: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for name in ("cl", "cd", "cm", "alpha", "mach"):
            object.__setattr__(self, name, float(getattr(self, name)))
        for name in ("x", "cp_upper", "cp_lower"):
            arr = np.array(getattr(self, name), dtype=np.float64, copy=True).ravel()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if not self.x.shape == self.cp_upper.shape == self.cp_lower.shape:
            raise InputError(
                f"`x`, `cp_upper` and `cp_lower` must have one length, got "
                f"{self.x.shape[0]}, {self.cp_upper.shape[0]} and {self.cp_lower.shape[0]}"
            )
        object.__setattr__(self, "converged", bool(self.converged))
        object.__setattr__(self, "info", dict(self.info))

    @property
    def lift_to_drag(self) -> float:
        """The ratio ``cl / cd`` (``inf`` when the drag is zero)."""
        return self.cl / self.cd if self.cd != 0.0 else math.copysign(math.inf, self.cl)

    def with_info(self, **extra: Any) -> AirfoilAnalysis:
        """A copy with ``extra`` merged into :attr:`info`."""
        return AirfoilAnalysis(
            cl=self.cl,
            cd=self.cd,
            cm=self.cm,
            alpha=self.alpha,
            mach=self.mach,
            x=self.x,
            cp_upper=self.cp_upper,
            cp_lower=self.cp_lower,
            converged=self.converged,
            info={**self.info, **extra},
            state=self.state,
        )

    def to_flow_result(self, run_dir: str | Path | None = None) -> FlowResult:
        """This analysis as a :class:`shapeparam.flow.FlowResult`.

        ``values`` holds ``cl``, ``cd``, ``cm`` and ``alpha`` (degrees); ``info`` holds ``mach``,
        the pressure distribution (``x``, ``cp_upper``, ``cp_lower``) and the solver's own
        :attr:`info`.  No sensitivities: the airfoil solvers have no adjoint.
        """
        return FlowResult(
            values={"cl": self.cl, "cd": self.cd, "cm": self.cm, "alpha": self.alpha},
            converged=self.converged,
            run_dir=None if run_dir is None else Path(run_dir),
            info={
                "mach": self.mach,
                "x": self.x,
                "cp_upper": self.cp_upper,
                "cp_lower": self.cp_lower,
                **self.info,
            },
        )

    def as_dict(self) -> dict[str, Any]:
        """A JSON-friendly dict (arrays as lists; :attr:`info` entries converted likewise)."""

        def plain(value: Any) -> Any:
            if isinstance(value, np.ndarray):
                return value.tolist()
            if isinstance(value, np.generic):
                return value.item()
            if isinstance(value, Mapping):
                return {str(k): plain(v) for k, v in value.items()}
            if isinstance(value, (list, tuple)):
                return [plain(v) for v in value]
            return value

        return {
            "cl": self.cl,
            "cd": self.cd,
            "cm": self.cm,
            "alpha": self.alpha,
            "mach": self.mach,
            "converged": self.converged,
            "x": self.x.tolist(),
            "cp_upper": self.cp_upper.tolist(),
            "cp_lower": self.cp_lower.tolist(),
            "info": plain(self.info),
        }


def airfoil_points(points: ArrayLike, *, atol: float = 1e-6) -> NDArray:
    """Validate an airfoil polyline and return it closed, in Selig order.

    Parameters
    ----------
    points : (n, 2) array_like or Geometry
        The airfoil (a :class:`~shapeparam.geometry.Geometry` is read through ``.points``).
    atol : float
        Tolerance on the chord end points (leading edge at x = 0, trailing edge at x = 1).

    Returns
    -------
    (m, 2) float64 ndarray
        The points, with the first vertex appended when the polyline does not return to the
        trailing edge (m = n or n + 1).

    Raises
    ------
    InputError
        Not an (n, 2) array of finite numbers, fewer than 7 vertices, chord not from x = 0 to
        x = 1, or a surface that does not run monotonically in x (the first offending vertex is
        named).
    """
    pts = as_points(getattr(points, "points", points), name="points", dim=2)
    if pts.shape[0] < 7:
        raise InputError(f"`points` needs at least 7 vertices for an airfoil, got {pts.shape[0]}")
    if abs(pts[-1, 0] - 1.0) > atol and not np.allclose(pts[-1], pts[0], rtol=0.0, atol=atol):
        pts = np.vstack([pts, pts[:1]])
    le = int(np.argmin(pts[:, 0]))
    if abs(pts[le, 0]) > atol:
        raise InputError(
            f"`points`: the leading edge (vertex {le}) is at x = {pts[le, 0]:.6g}; the airfoil "
            "must be normalised to the chord 0 <= x <= 1"
        )
    for end in (0, pts.shape[0] - 1):
        if abs(pts[end, 0] - 1.0) > atol:
            raise InputError(
                f"`points`: vertex {end} should be on the trailing edge x = 1 (Selig order: "
                f"trailing edge, upper surface, leading edge, lower surface), got x = "
                f"{pts[end, 0]:.6g}"
            )
    if le in (0, pts.shape[0] - 1):
        raise InputError("`points`: the leading edge must lie between the two trailing-edge ends")
    upper = np.diff(pts[: le + 1, 0])
    lower = np.diff(pts[le:, 0])
    if (upper >= 0.0).any():
        i = int(np.flatnonzero(upper >= 0.0)[0])
        raise InputError(
            f"`points`: the upper surface must run with decreasing x from the trailing edge to "
            f"the leading edge; vertex {i + 1} (x = {pts[i + 1, 0]:.6g}) does not"
        )
    if (lower <= 0.0).any():
        i = int(np.flatnonzero(lower <= 0.0)[0]) + le
        raise InputError(
            f"`points`: the lower surface must run with increasing x from the leading edge to "
            f"the trailing edge; vertex {i + 1} (x = {pts[i + 1, 0]:.6g}) does not"
        )
    xs = np.linspace(0.0, 1.0, 201)[1:-1]
    gap = np.interp(xs, pts[le::-1, 0], pts[le::-1, 1]) - np.interp(xs, pts[le:, 0], pts[le:, 1])
    if (gap < -atol).any():
        x_bad = float(xs[int(np.argmin(gap))])
        raise InputError(
            f"`points`: the first surface lies below the second near x = {x_bad:.3g} (the "
            "surfaces cross, or the order is clockwise; Selig order runs over the upper "
            "surface first)"
        )
    return pts


def solve_for_lift(
    evaluate: Callable[[float], AirfoilAnalysis],
    target: float,
    *,
    alpha0: float,
    slope0: float,
    tol: float = 1e-5,
    max_iter: int = 12,
    max_step: float = 4.0,
    alpha_range: tuple[float, float] = (-90.0, 90.0),
) -> AirfoilAnalysis:
    r"""Find the angle of attack at which ``evaluate(alpha).cl`` equals ``target``.

    A secant iteration on the residual :math:`r(\alpha) = C_L(\alpha) - C_L^*`, started with
    the estimated slope ``slope0``.  It is safeguarded: each step is limited to ``max_step``
    degrees, and once two evaluations bracket the target (residuals of opposite sign), a secant
    step that leaves the tightest bracket is replaced by a false-position step inside it.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(alpha) -> AirfoilAnalysis`` at ``alpha`` degrees.
    target : float
        The lift coefficient sought.
    alpha0 : float
        First angle of attack (degrees).
    slope0 : float
        Estimated lift slope dC_L/dalpha (per degree) for the first step; nonzero.
    tol : float
        Absolute tolerance on the lift coefficient.
    max_iter : int
        Maximum number of evaluations.
    max_step : float
        Largest change of the angle in one step (degrees).
    alpha_range : (2,) float
        Admissible angles (degrees); iterates are clipped to it.

    Returns
    -------
    AirfoilAnalysis
        The result of the last evaluation, with ``info["lift_iterations"]`` (the ``(alpha, cl)``
        pairs evaluated, in order) and ``info["cl_target"]``.

    Raises
    ------
    FlowSolverError
        The target was not met within ``max_iter`` evaluations or inside ``alpha_range``, or the
        lift does not vary with the angle of attack.
    """
    if slope0 == 0.0 or not math.isfinite(slope0):
        raise InputError(f"`slope0` must be finite and nonzero, got {slope0!r}")
    lo, hi = alpha_range
    history: list[tuple[float, float]] = []

    def run(alpha: float) -> AirfoilAnalysis:
        res = evaluate(alpha)
        if not math.isfinite(res.cl):
            raise FlowSolverError(f"fixed-lift analysis: C_L is {res.cl} at alpha = {alpha:.6g}")
        history.append((alpha, res.cl))
        return res

    alpha = min(max(float(alpha0), lo), hi)
    res = run(alpha)
    r = res.cl - target
    prev: tuple[float, float] | None = None
    while abs(r) > tol and len(history) < max_iter:
        if prev is None:
            new = alpha - r / slope0
        else:
            a_p, r_p = prev
            if r == r_p:
                raise FlowSolverError(
                    f"fixed-lift analysis: C_L = {res.cl:.6g} is the same at alpha = {a_p:.6g} "
                    f"and {alpha:.6g} degrees; cannot aim at C_L = {target:.6g}"
                )
            new = alpha - r * (alpha - a_p) / (r - r_p)
        new = alpha + max(-max_step, min(max_step, new - alpha))
        below = [h for h in history if h[1] < target]
        above = [h for h in history if h[1] > target]
        if below and above:
            a_b, cl_b = max(below, key=lambda h: h[1])
            a_a, cl_a = min(above, key=lambda h: h[1])
            if not min(a_b, a_a) < new < max(a_b, a_a):
                new = a_b + (target - cl_b) * (a_a - a_b) / (cl_a - cl_b)
        new = min(max(new, lo), hi)
        if new == alpha:
            break
        prev = (alpha, r)
        alpha = new
        res = run(alpha)
        r = res.cl - target
    if abs(r) > tol:
        raise FlowSolverError(
            f"fixed-lift analysis did not reach C_L = {target:.6g} to {tol:g} in {len(history)} "
            f"evaluations (last: alpha = {alpha:.6g} deg, C_L = {res.cl:.6g}; admissible alpha "
            f"{lo:g}..{hi:g} deg)"
        )
    return res.with_info(lift_iterations=history, cl_target=float(target))


class AirfoilSolver(FlowSolver):
    """A two-dimensional airfoil flow solver, on the general :class:`shapeparam.flow.FlowSolver`.

    Subclasses implement :meth:`analyze_at_alpha`; :meth:`analyze` validates the input and
    dispatches.  Fixed-lift analysis defaults to :func:`solve_for_lift` over
    :meth:`analyze_at_alpha`.  Instances must be picklable (they are sent to worker processes
    by :mod:`shapeparam_aero.parallel`).  A solver that can start from a previous solution sets
    ``supports_warm_start`` and accepts a ``start=`` keyword in both ``analyze_at_*`` methods.

    Through the general interface, :meth:`setup` writes the airfoil and the flight condition
    to a run directory and :meth:`run` analyses it, writing ``result.json`` next to it.

    Attributes
    ----------
    name : str
        A short name for reports (and the name it is registered under).
    mach_range : (2,) float
        Admissible free-stream Mach numbers, ``low <= mach < high``.
    alpha_range : (2,) float
        Admissible angles of attack in degrees, inclusive.
    supports_warm_start : bool
        Whether ``start=`` is passed on to :meth:`analyze_at_alpha` / :meth:`analyze_at_lift`.
    """

    name: ClassVar[str] = "flow"
    dimensions: ClassVar[tuple[int, ...]] = (2,)
    mach_range: ClassVar[tuple[float, float]] = (0.0, 1.0)
    alpha_range: ClassVar[tuple[float, float]] = (-90.0, 90.0)
    lift_tolerance: float = 1e-5
    supports_warm_start: ClassVar[bool] = False

    def analyze(
        self,
        points: ArrayLike,
        *,
        mach: float,
        alpha: float | None = None,
        cl: float | None = None,
        start: AirfoilAnalysis | None = None,
    ) -> AirfoilAnalysis:
        """Analyse an airfoil at a given angle of attack or a given lift coefficient.

        Parameters
        ----------
        points : (n, 2) array_like or Geometry
            Closed airfoil polyline in Selig order, chord 0 <= x <= 1 (see :func:`airfoil_points`).
        mach : float
            Free-stream Mach number.
        alpha : float, optional
            Angle of attack in degrees.
        cl : float, optional
            Target lift coefficient (fixed-lift analysis); give exactly one of ``alpha``, ``cl``.
        start : AirfoilAnalysis, optional
            A previous result (same solver settings and Mach number) to start from — a warm
            start for a nearby airfoil or angle, e.g. the perturbed designs of a
            finite-difference gradient.  Ignored by solvers whose ``supports_warm_start`` is
            false, and by a solver whose result carries no :attr:`AirfoilAnalysis.state`.

        Returns
        -------
        AirfoilAnalysis

        Raises
        ------
        InputError
            Malformed airfoil, Mach number or angle outside the solver's range, or not exactly
            one of ``alpha`` and ``cl``.
        FlowSolverError
            The analysis failed.
        """
        pts = airfoil_points(points)
        mach = float(mach)
        lo, hi = self.mach_range
        if not (math.isfinite(mach) and lo <= mach < hi):
            raise InputError(
                f"`mach` = {mach!r} is outside the range {lo:g} <= M < {hi:g} of "
                f"the {self.name} solver"
            )
        if (alpha is None) == (cl is None):
            raise InputError("give exactly one of `alpha` (degrees) and `cl` (target lift)")
        if alpha is not None:
            alpha = float(alpha)
            a_lo, a_hi = self.alpha_range
            if not (math.isfinite(alpha) and a_lo <= alpha <= a_hi):
                raise InputError(
                    f"`alpha` = {alpha!r} degrees is outside the range "
                    f"{a_lo:g}..{a_hi:g} of the {self.name} solver"
                )
            if start is not None and start.state is not None and self.supports_warm_start:
                return self.analyze_at_alpha(pts, mach=mach, alpha=alpha, start=start)
            return self.analyze_at_alpha(pts, mach=mach, alpha=alpha)
        cl = float(cl)  # type: ignore[arg-type]
        if not math.isfinite(cl):
            raise InputError(f"`cl` must be finite, got {cl!r}")
        if start is not None and start.state is not None and self.supports_warm_start:
            return self.analyze_at_lift(pts, mach=mach, cl=cl, start=start)
        return self.analyze_at_lift(pts, mach=mach, cl=cl)

    # ------------------------------------------------------------ general flow-solver interface
    def setup(
        self,
        run_dir: str | Path,
        shape: Any,
        *,
        mach: float,
        alpha: float | None = None,
        cl: float | None = None,
        **conditions: Any,
    ) -> FlowRun:
        """Write the airfoil and its flight condition to ``run_dir`` (created if missing).

        Parameters
        ----------
        run_dir : str or Path
            The run's own directory; ``airfoil.dat`` (x y per line, Selig order) and
            ``run.json`` are written there.
        shape : (n, 2) array_like or Geometry
            The airfoil (validated by :func:`airfoil_points`).
        mach : float
            Free-stream Mach number.
        alpha, cl : float, optional
            Angle of attack (degrees) or target lift; exactly one.

        Returns
        -------
        shapeparam.flow.FlowRun

        Raises
        ------
        InputError
            A malformed airfoil, an unknown condition, or not exactly one of ``alpha``, ``cl``.
        """
        if conditions:
            raise InputError(
                f"unknown flow condition(s) {', '.join(map(repr, sorted(conditions)))} for the "
                f"{self.name} solver; it takes `mach` and one of `alpha`, `cl`"
            )
        if (alpha is None) == (cl is None):
            raise InputError("give exactly one of `alpha` (degrees) and `cl` (target lift)")
        pts = airfoil_points(shape)
        path = Path(run_dir)
        path.mkdir(parents=True, exist_ok=True)
        with atomic_write(path / "airfoil.dat") as fh:
            np.savetxt(fh, pts, fmt="%.17g")
        spec = {
            "mach": float(mach),
            "alpha": None if alpha is None else float(alpha),
            "cl": None if cl is None else float(cl),
            "airfoil": "airfoil.dat",
        }
        run = FlowRun(run_dir=path, solver=self.name, spec=spec)
        run.write_spec()
        return run

    def run(self, run: FlowRun, *, nprocs: int = 1) -> FlowResult:
        """Analyse a run prepared by :meth:`setup`; writes ``result.json`` in its directory.

        ``nprocs`` is accepted for the interface; airfoil solvers run serially (parallel work
        goes through :class:`~shapeparam_aero.parallel.ParallelAnalyzer`).

        Raises
        ------
        FlowSolverError
            The run directory holds no readable airfoil, or the analysis failed.
        """
        path = Path(run.run_dir)
        try:
            pts = np.loadtxt(path / str(run.spec.get("airfoil", "airfoil.dat")), ndmin=2)
        except (OSError, ValueError) as exc:
            raise FlowSolverError(
                f"cannot read the airfoil of the run in {path}: {exc}", run_dir=path
            ) from exc
        res = self.analyze(
            pts, mach=run.spec["mach"], alpha=run.spec.get("alpha"), cl=run.spec.get("cl")
        )
        with atomic_write(path / "result.json") as fh:
            json.dump(res.as_dict(), fh, indent=1)
        return res.to_flow_result(path)

    @abstractmethod
    def analyze_at_alpha(self, points: NDArray, *, mach: float, alpha: float) -> AirfoilAnalysis:
        """Analyse validated ``points`` ``(n, 2)`` at ``alpha`` degrees and Mach ``mach``."""

    def analyze_at_lift(self, points: NDArray, *, mach: float, cl: float) -> AirfoilAnalysis:
        """Fixed-lift analysis of validated ``points`` ``(n, 2)``: find alpha with C_L = ``cl``."""
        return solve_for_lift(
            lambda a: self.analyze_at_alpha(points, mach=mach, alpha=a),
            cl,
            alpha0=cl / thin_airfoil_slope(mach),
            slope0=thin_airfoil_slope(mach),
            tol=self.lift_tolerance,
            alpha_range=self.alpha_range,
        )


def thin_airfoil_slope(mach: float) -> float:
    r"""Thin-airfoil lift slope per degree with the Prandtl–Glauert factor, :math:`2\pi/\beta`."""
    return math.radians(2.0 * math.pi / math.sqrt(max(1.0 - mach * mach, 1e-2)))

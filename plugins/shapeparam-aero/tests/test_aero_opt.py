"""The airfoil-optimization machinery without a flow solver (paper §5.B).

The parameterization (Fig. 13/15), the design-vector <-> targets mapping, the exact geometric
chain rule, the finite-difference evaluator, SLSQP phases and checkpoint resume are checked on an
analytic stand-in for the flow solver, in this process.  The TSFOIL runs are in
``test_aero_opt_flow.py``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shapeparam.errors import FileFormatError, InputError
from shapeparam_aero.checkpoint import Checkpoint, PhaseLog
from shapeparam_aero.evaluator import FlowEvaluator, unit_chord
from shapeparam_aero.flow import AirfoilAnalysis, AirfoilSolver, FlowSolverError
from shapeparam_aero.objective import (
    PAPER_POINTS,
    DesignPoint,
    objective_gradient,
    objective_value,
)
from shapeparam_aero.optimize import optimize_phase
from shapeparam_aero.parameterization import PHASE2_PILOTS, AirfoilParameterization, PilotSpec
from shapeparam_aero.study import StudyConfig, run_study

N_POINTS = 101


class AnalyticFlow(AirfoilSolver):
    """A smooth stand-in for a flow solver: lift from camber, thickness and angle; drag from
    the upper-surface height and curvature (made up, but differentiable)."""

    name = "analytic"
    mach_range = (0.0, 1.0)
    alpha_range = (-9.0, 9.0)

    def __init__(self, fail_above_alpha: float = math.inf, budget: int | None = None) -> None:
        self.fail_above_alpha = fail_above_alpha
        self.budget = budget
        self.calls = 0

    def analyze_at_alpha(self, points, *, mach, alpha):
        self.calls += 1
        if self.budget is not None and self.calls > self.budget:
            raise KeyboardInterrupt("simulated crash")
        if alpha > self.fail_above_alpha:
            raise FlowSolverError(f"diverged at alpha = {alpha}")
        le = int(np.argmin(points[:, 0]))
        xs = np.linspace(0.02, 0.98, 49)
        yu = np.interp(xs, points[le::-1, 0], points[le::-1, 1])
        yl = np.interp(xs, points[le:, 0], points[le:, 1])
        cl = 0.2 * alpha + 3.0 * (yu + yl).mean() + 0.5 * (yu - yl).mean()
        cd = (
            0.004
            + 2.0 * np.mean((yu - 0.05) ** 2 * xs)
            + 0.002 * alpha**2
            + 500.0 * np.mean(np.diff(yu, 2) ** 2)
        )
        return AirfoilAnalysis(
            cl=cl,
            cd=cd,
            cm=0.0,
            alpha=alpha,
            mach=mach,
            x=xs,
            cp_upper=-yu,
            cp_lower=-yl,
            converged=True,
            info={"iterations": 1},
        )


@pytest.fixture(scope="module")
def space() -> AirfoilParameterization:
    return AirfoilParameterization(n_points=N_POINTS)


def random_design(space: AirfoilParameterization, rng: np.random.Generator) -> np.ndarray:
    lo, hi = space.bounds_array.T
    return lo + rng.random(lo.size) * (hi - lo)


# ---------------------------------------------------------------------- parameterization
def test_phase_one_has_the_papers_fifteen_variables(space):
    assert space.n_variables == 15
    assert space.variables[:7] == ["t30", "x30", "y30", "t60", "x60", "y60", "t08"]
    assert sum(k == "pilot" for k in space.kinds()) == 8
    # the start design is the NACA 0012 itself, with the lattice at rest
    P = space.shape(space.vector())
    np.testing.assert_allclose(P, space.baseline.points, atol=1e-14)
    assert space.model.deformer.shape == (18, 7)
    assert space.model.energy.name == "elastic"


def test_thickness_lower_bounds_are_the_baseline_thickness(space):
    P0 = space.baseline.points
    for name, station in (("t30", "thickness30"), ("t60", "thickness60"), ("t08", "bluntness08")):
        up, lo = space.station_vertices(station)
        lower, upper = space.bounds_array[space.index(name)]
        assert lower == P0[up, 1] - P0[lo, 1]
        assert upper > lower
        assert abs(0.5 * (P0[up, 0] + P0[lo, 0]) - int(name[1:]) / 100) < 0.02


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_every_design_is_realised_exactly(space, seed):
    rng = np.random.default_rng(seed)
    theta = random_design(space, rng)
    P = space.shape(theta)
    check = space.check(theta, P)
    assert check["max_residual"] < 1e-12
    values = space.as_values(theta)
    # stations: the two vertices sit at midpoint +- (dx0, t) / 2, wherever the midpoint goes
    P0 = space.baseline.points
    for tag in ("30", "60"):
        up, lo = space.station_vertices(f"thickness{tag}")
        dx0 = P0[up, 0] - P0[lo, 0]
        mid = np.array([values[f"x{tag}"], values[f"y{tag}"]])
        half = 0.5 * np.array([dx0, values[f"t{tag}"]])
        np.testing.assert_allclose(P[up], mid + half, atol=1e-12)
        np.testing.assert_allclose(P[lo], mid - half, atol=1e-12)
    up, lo = space.station_vertices("bluntness08")
    assert abs(P[up, 1] - P[lo, 1] - values["t08"]) < 1e-12
    for spec in space.pilots:
        v = space.model[spec.name].vertex
        np.testing.assert_allclose(
            P[v], [values[f"{spec.name}.x"], values[f"{spec.name}.y"]], atol=1e-12
        )
    for name in space.pinned:  # leading and trailing edges never move
        v = space.model[name].vertex
        np.testing.assert_allclose(P[v], P0[v], atol=1e-12)
    # thicknesses inside the box are at or above their bound
    assert min(check["margin"].values()) >= -1e-12


def test_design_vector_and_targets_round_trip(space):
    rng = np.random.default_rng(1)
    theta = random_design(space, rng)
    assert np.array_equal(space.vector(space.as_values(theta)), theta)
    targets = space.targets(theta)
    assert set(targets) == set(space.model.names)
    X = np.concatenate([targets[n] for n in space.model.names])
    # dX/dθ is the constant jacobian of the maps: X(θ) - X(θ0) = (dX/dθ)(θ - θ0)
    theta0 = space.vector()
    X0 = np.concatenate([space.targets(theta0)[n] for n in space.model.names])
    np.testing.assert_allclose(X - X0, space.target_jacobian() @ (theta - theta0), atol=1e-14)
    with pytest.raises(InputError, match="`theta` must have 15"):
        space.targets(theta[:-1])
    with pytest.raises(InputError, match="unknown design variable"):
        space.index("t45")


def test_exact_surface_sensitivities_match_finite_differences(space):
    rng = np.random.default_rng(2)
    theta = random_design(space, rng)
    space.shape(theta)
    S = space.sensitivities()
    h = 1e-6
    for k in range(space.n_variables):
        e = np.zeros(space.n_variables)
        e[k] = h
        fd = (space.shape(theta + e) - space.shape(theta - e)) / (2 * h)
        np.testing.assert_allclose(S[:, :, k], fd, atol=1e-8)


def test_vjp_chain_rule_matches_finite_differences_of_a_surface_functional(space):
    """dJ/dθ = (dX/dθ)ᵀ (dT/dX)ᵀ dJ/dT for a nonlinear functional J(T), against FD on θ."""

    def functional(P):
        return float(np.sum(P[:, 1] ** 3) + np.sum(P[:, 0] * P[:, 1]) + np.sum(P[:, 1] ** 2))

    def gradient(P):
        return np.stack([P[:, 1], 3 * P[:, 1] ** 2 + P[:, 0] + 2 * P[:, 1]], axis=1)

    rng = np.random.default_rng(3)
    theta = random_design(space, rng)
    P = space.shape(theta)
    g = space.vjp(gradient(P))
    S = space.sensitivities()
    np.testing.assert_allclose(g, np.einsum("nd,ndp->p", gradient(P), S), atol=1e-12)
    h = 1e-5
    fd = np.array(
        [
            (functional(space.shape(theta + h * e)) - functional(space.shape(theta - h * e)))
            / (2 * h)
            for e in np.eye(space.n_variables)
        ]
    )
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-9)


def test_enrichment_keeps_the_surface_and_adds_eight_variables():
    space = AirfoilParameterization(n_points=N_POINTS)
    rng = np.random.default_rng(4)
    theta = random_design(space, rng)
    P1 = space.shape(theta)
    bounds1 = space.bounds_array.copy()
    lattice1 = space.model.deformer
    theta2 = space.enrich(theta)
    assert space.n_variables == 23 and space.phase == 2
    assert np.array_equal(theta2[:15], theta)  # phase I variables carry over, values and all
    np.testing.assert_array_equal(space.bounds_array[:15], bounds1)  # structural bounds kept
    # the engine's rebase: new baseline = phase I surface, lattice reset around it
    np.testing.assert_allclose(space.model.geometry.points, P1, atol=1e-15)
    assert space.model.deformer is not lattice1
    assert np.abs(space.model.D).max() == 0.0
    P2 = space.shape(theta2)
    assert np.abs(P2 - P1).max() <= 1e-12
    assert np.abs(space.model.D).max() <= 1e-12
    for spec in PHASE2_PILOTS:
        assert spec.name in space.model
        v = space.model[spec.name].vertex
        assert abs(P1[v, 0] - spec.x) < 0.03
    # and the thickness is still measured against the original NACA 0012 bound
    margin = space.check(theta2, P2)["margin"]
    assert margin.keys() == {"t30", "t60", "t08"}
    for name, value in margin.items():
        assert value == pytest.approx(
            theta[space.index(name)] - bounds1[space.index(name), 0], abs=1e-12
        )
    with pytest.raises(InputError, match="already"):
        space.enrich(theta2, [PHASE2_PILOTS[0]])


def test_bad_pilot_specs_are_refused():
    with pytest.raises(InputError, match="`surface`"):
        PilotSpec("top", 0.3)
    with pytest.raises(InputError, match="`x`"):
        PilotSpec("upper", 1.2)
    with pytest.raises(InputError, match="already constrained"):
        AirfoilParameterization(n_points=N_POINTS, pilots=[PilotSpec("upper", 0.3)])


# ---------------------------------------------------------------------- objective
@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.floats(0.2, 1.0), min_size=3, max_size=3),
    st.lists(st.floats(0.0, 0.05), min_size=3, max_size=3),
    st.integers(0, 2**32 - 1),
)
def test_objective_gradient_is_the_chain_rule_of_eq14(cl, cd, seed):
    rng = np.random.default_rng(seed)
    dcl, dcd = rng.normal(size=(3, 4)), rng.normal(size=(3, 4)) * 0.01
    g = objective_gradient(PAPER_POINTS, cl, dcl, dcd)
    h = 1e-6
    for k in range(4):
        up = objective_value(PAPER_POINTS, np.add(cl, h * dcl[:, k]), np.add(cd, h * dcd[:, k]))
        dn = objective_value(
            PAPER_POINTS, np.subtract(cl, h * dcl[:, k]), np.subtract(cd, h * dcd[:, k])
        )
        assert g[k] == pytest.approx((up - dn) / (2 * h), rel=1e-5, abs=1e-8)
    # at the targets the lift terms vanish: J is the total drag
    targets = [p.cl_target for p in PAPER_POINTS]
    assert objective_value(PAPER_POINTS, targets, cd) == pytest.approx(sum(cd))


def test_design_point_validation():
    with pytest.raises(InputError, match="`cl_target`"):
        DesignPoint(0.0)
    with pytest.raises(InputError, match="`mach`"):
        DesignPoint(0.5, mach=1.2)


def test_unit_chord_rescales_only_a_nose_ahead_of_the_leading_edge():
    P = AirfoilParameterization(n_points=N_POINTS).baseline.points
    same, moved = unit_chord(P)
    assert not moved and np.array_equal(same, P)
    Q = P.copy()
    Q[49, 0] = -2e-4
    R, moved = unit_chord(Q)
    assert moved and R[:, 0].min() == 0.0 and R[:, 0].max() == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_array_equal(R[:, 1], Q[:, 1])


# ---------------------------------------------------------------------- evaluator
def make_evaluator(space, solver=None, **kw) -> FlowEvaluator:
    return FlowEvaluator(space, solver or AnalyticFlow(), workers=0, **kw)


def start_vector(space) -> np.ndarray:
    return np.concatenate([space.vector(), [1.9, 1.5, 2.1]])


def test_finite_difference_modes_are_the_resolved_surfaces(space):
    ev = make_evaluator(space)
    rng = np.random.default_rng(5)
    theta = random_design(space, rng)
    P = space.shape(theta)
    modes = space.sensitivities()
    for k in range(space.n_variables):
        th = theta.copy()
        th[k] += ev.geometry_step
        exact = space.shape(th)
        np.testing.assert_allclose(P + ev.geometry_step * modes[:, :, k], exact, atol=1e-13)


def test_evaluator_gradient_matches_central_differences_of_the_objective(space):
    ev = make_evaluator(space, geometry_step=1e-7, alpha_step=1e-7)
    x = start_vector(space)
    x[: space.n_variables] = random_design(space, np.random.default_rng(6))
    base = ev.evaluate(x)
    assert base.failed is None and base.check["max_residual"] < 1e-12
    g = ev.gradient(x)
    assert g.n_cases == 15 * 3 + 3 and not g.failed
    assert g.max_residual < 1e-12 and g.min_margin >= -1e-12
    ref = make_evaluator(space)
    h = 1e-5
    fd = np.array(
        [
            (ref.evaluate(x + h * e).objective - ref.evaluate(x - h * e).objective) / (2 * h)
            for e in np.eye(x.size)
        ]
    )
    np.testing.assert_allclose(g.gradient, fd, rtol=1e-3, atol=1e-6)
    # an angle changes its own design point only
    p = space.n_variables
    assert np.count_nonzero(g.dcl[:, p:] - np.diag(np.diag(g.dcl[:, p:]))) == 0


def test_steps_stay_in_the_box_and_failures_are_retried_backwards(space):
    ev = make_evaluator(space, solver=AnalyticFlow(fail_above_alpha=2.11))
    x = start_vector(space)  # alpha3 = 2.1: its forward step 2.12 fails, 2.08 works
    box = ev.bounds()
    i = space.index("upper15.y")
    x[i] = box[i, 1]  # on the upper bound: the step goes backwards
    t = space.index("t30")  # on its lower bound: forwards
    ev.evaluate(x)
    g = ev.gradient(x, box)
    assert g.steps[i] < 0 and g.steps[t] > 0
    a3 = space.n_variables + 2
    assert g.failed == [] and g.steps[a3] < 0 and g.dcl[2, a3] == pytest.approx(0.2)


def test_a_failed_forward_step_at_the_lower_bound_is_not_taken_backwards(space):
    ev = make_evaluator(space, solver=AnalyticFlow(fail_above_alpha=1.91))
    x = start_vector(space)
    x[space.n_variables :] = [1.9, 1.5, 1.5]
    box = ev.bounds(alpha_range=(1.9, 6.0))  # alpha1 sits on its lower bound
    ev.evaluate(x)
    g = ev.gradient(x, box)
    assert [f.split(":")[0] for f in g.failed] == ["alpha1"]
    assert g.dcl[0, space.n_variables] == 0.0
    ev2 = make_evaluator(space, solver=AnalyticFlow(fail_above_alpha=1.91))
    ev2.evaluate(x)
    g2 = ev2.gradient(x)  # no box: retried backwards
    assert g2.failed == [] and g2.steps[space.n_variables] < 0


def test_failed_design_gets_the_failure_objective(space):
    ev = make_evaluator(space, solver=AnalyticFlow(fail_above_alpha=2.0))
    rec = ev.evaluate(start_vector(space))
    assert rec.failed and "CL 0.81" in rec.failed and rec.objective == ev.failure_objective
    with pytest.raises(FlowSolverError, match="cannot differentiate"):
        ev.gradient(start_vector(space))


# ---------------------------------------------------------------------- optimization
def test_a_phase_decreases_the_objective_inside_the_box(space):
    ev = make_evaluator(space)
    x0 = start_vector(space)
    res = optimize_phase(ev, x0, max_iter=6)
    assert res.final.objective < res.start.objective
    assert len(res.iterations) == 7 and res.status == 9
    objs = [r["objective"] for r in res.iterations]
    assert res.final.objective == min(objs)
    box = ev.bounds()
    for e in res.evaluations:  # every design SLSQP asked for, line-search trials included
        assert np.all(e.x >= box[:, 0]) and np.all(e.x <= box[:, 1])
        assert e.check["max_residual"] < 1e-12
        assert min(e.check["margin"].values()) >= -1e-12
    assert res.max_residual < 1e-12 and res.min_margin >= -1e-12
    # the last iterate is not differentiated: one gradient per iteration before it
    assert res.n_gradients == 6


def test_resume_after_a_crash_replays_to_the_same_result(space, tmp_path):
    path = tmp_path / "ck.json"
    x0 = start_vector(space)
    reference = optimize_phase(make_evaluator(space), x0, max_iter=5)
    total = reference.n_evaluations + sum(48 + 3 for _ in range(reference.n_gradients))

    crashing = AnalyticFlow(budget=total // 2)
    ck = Checkpoint(path, {"run": 1})
    with pytest.raises(KeyboardInterrupt):
        optimize_phase(
            make_evaluator(space, solver=crashing),
            x0,
            max_iter=5,
            log=ck.section("phase1"),
            save=ck.save,
        )
    saved = json.loads(path.read_text())  # a complete file, whatever the moment of the crash
    n_saved = len(saved["sections"]["phase1"]["evaluations"])
    assert 0 < n_saved < reference.n_evaluations

    flow = AnalyticFlow()
    ck2 = Checkpoint(path, {"run": 1})
    assert ck2.resumed
    resumed = optimize_phase(
        make_evaluator(space, solver=flow), x0, max_iter=5, log=ck2.section("phase1"), save=ck2.save
    )
    assert np.array_equal(resumed.x, reference.x)
    assert [r["objective"] for r in resumed.iterations] == [
        r["objective"] for r in reference.iterations
    ]
    assert resumed.n_replayed > 0
    assert resumed.n_evaluations == reference.n_evaluations - n_saved
    # a third run is pure replay: no analysis at all
    flow3 = AnalyticFlow()
    again = optimize_phase(
        make_evaluator(space, solver=flow3),
        x0,
        max_iter=5,
        log=Checkpoint(path, {"run": 1}).section("phase1"),
    )
    assert flow3.calls == 0 and np.array_equal(again.x, reference.x)


def test_checkpoint_refuses_another_configuration(tmp_path):
    path = tmp_path / "ck.json"
    ck = Checkpoint(path, {"mesh": [160, 64, 80], "iterations": 5}, mutable=["iterations"])
    ck.section("phase1")
    ck.save()
    Checkpoint(path, {"mesh": [160, 64, 80], "iterations": 9}, mutable=["iterations"])
    with pytest.raises(InputError, match="differs in mesh"):
        Checkpoint(path, {"mesh": [200, 80, 100], "iterations": 5}, mutable=["iterations"])
    assert not Checkpoint(path, {"mesh": [1]}, resume=False).resumed
    path.write_text("{not json")
    with pytest.raises(FileFormatError, match="ck.json"):
        Checkpoint(path, {})
    path.write_text(json.dumps({"format": "other"}))
    with pytest.raises(FileFormatError, match="not a shapeparam-airfoil-opt-checkpoint"):
        Checkpoint(path, {})
    log = PhaseLog()
    assert log.lookup_evaluation([1.0]) is None


def test_two_phase_study_end_to_end_with_the_analytic_solver(tmp_path):
    from shapeparam_aero.report import markdown, summary, table2, write_figures

    cfg = StudyConfig(n_points=N_POINTS, phase1_iterations=3, phase2_iterations=2, workers=0)
    solver = AnalyticFlow()
    result = run_study(
        cfg, solver=solver, validation_solver=AnalyticFlow(), checkpoint=tmp_path / "ck.json"
    )
    assert result.enrichment["variables_before"] == 15
    assert result.enrichment["variables_after"] == 23
    assert result.enrichment["surface_change"] <= 1e-12
    assert result.enrichment["lattice_reset"] == 0.0
    assert result.phase2.start.objective == pytest.approx(result.phase1.final.objective, abs=1e-12)
    assert result.phase2.final.objective <= result.phase1.final.objective
    assert result.phase1.final.objective < result.phase1.start.objective
    # the start angles meet each target lift on the baseline
    np.testing.assert_allclose(
        result.phase1.start.cl, [p.cl_target for p in cfg.points], atol=cfg.lift_tolerance
    )
    rows = table2(result)
    assert [r["airfoil"] for r in rows] == ["initial", "phase1", "phase2"]
    assert rows[2]["validation"]["cl"] == pytest.approx(0.63, abs=cfg.lift_tolerance)
    json.dumps(summary(result))
    text = markdown(result)
    assert "Table 2 analogue" in text and "phase2" in text
    figures = write_figures(result, tmp_path)
    assert {p.name for p in figures} >= {
        "airfoil-opt-airfoil-phase1.png",
        "airfoil-opt-constraints.png",
        "airfoil-opt-cp-phase2.png",
    }
    # resuming the finished study replays it without a single analysis
    calls = solver.calls
    again = run_study(
        cfg, solver=solver, validation_solver=AnalyticFlow(), checkpoint=tmp_path / "ck.json"
    )
    assert solver.calls == calls and again.resumed
    assert np.array_equal(again.phase2.x, result.phase2.x)


def test_validation_at_alpha_can_be_left_out_and_halves_the_validation():
    kw = dict(n_points=N_POINTS, phase1_iterations=1, phase2_iterations=0, workers=0)
    both, lift_only = AnalyticFlow(), AnalyticFlow()
    full = run_study(StudyConfig(**kw), solver=AnalyticFlow(), validation_solver=both)
    short = run_study(
        StudyConfig(**kw, validate_at_alpha=False),
        solver=AnalyticFlow(),
        validation_solver=lift_only,
    )
    assert short.validation_alpha == {} and full.validation_alpha
    assert short.validation == full.validation  # the fixed-lift records are the same
    n_at_alpha = sum(len(v) for v in full.validation_alpha.values())
    assert n_at_alpha == 3 * len(PAPER_POINTS)
    assert both.calls - lift_only.calls == n_at_alpha  # one analysis per shape and point


def test_cli_progress_and_table_render_a_study(tmp_path):
    from rich.console import Console

    from shapeparam_aero.demo import Mesh, _print_table, _Progress

    cfg = StudyConfig(n_points=N_POINTS, phase1_iterations=1, phase2_iterations=1, workers=0)
    console = Console(file=__import__("io").StringIO(), width=200)
    progress = _Progress(console, cfg)
    result = run_study(
        cfg, solver=AnalyticFlow(), validation_solver=AnalyticFlow(), on_event=progress
    )
    _print_table(console, result)
    text = console.file.getvalue()
    assert "phase1 it  1" in text and "phase2 it  0" in text and "enrichment" in text
    assert "Table 2 analogue" in text and "Phase II" in text
    assert Mesh().convert("200x80x100", None, None) == (200, 80, 100)


class RecordingFlow(AnalyticFlow):
    """Warm-startable stand-in: each result's state names the design it came from."""

    supports_warm_start = True

    def __init__(self) -> None:
        super().__init__()
        self.starts: list[object] = []

    def analyze_at_alpha(self, points, *, mach, alpha, start=None):
        self.starts.append(None if start is None else start.state)
        res = super().analyze_at_alpha(points, mach=mach, alpha=alpha)
        return AirfoilAnalysis(
            cl=res.cl,
            cd=res.cd,
            cm=0.0,
            alpha=alpha,
            mach=mach,
            x=res.x,
            cp_upper=res.cp_upper,
            cp_lower=res.cp_lower,
            converged=True,
            state=("design", float(points[10, 1]), alpha),
        )


def test_designs_warm_start_from_the_current_iterate_not_from_trials(space):
    flow = RecordingFlow()
    ev = make_evaluator(space, solver=flow)
    x1 = start_vector(space)
    ev.evaluate(x1)
    assert flow.starts == [None] * 3  # nothing to start from yet
    ev.gradient(x1)  # x1 becomes the iterate: the finite differences start from it
    y10 = float(space.shape(x1[: space.n_variables])[10, 1])
    assert set(flow.starts[3:]) == {("design", y10, a) for a in x1[-3:]}
    for x in (x1 + 0.001, x1 + 0.002):  # two line-search trials
        del flow.starts[:]
        ev.evaluate(x)
        assert [s[2] for s in flow.starts] == list(x1[-3:])  # each from x1's solutions

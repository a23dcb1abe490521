"""The two-phase airfoil optimization on the real flow solver (TSFOIL), kept short.

A coarse mesh and one design point make a whole two-phase run take seconds; what is checked is
the machinery the paper claims: the geometric constraints are met exactly at every evaluated
design, no thickness drops below its bound, the enrichment keeps the phase I surface, the
objective decreases, and a finished run resumes from its checkpoint without a flow analysis.
Skipped when the optional aerodynamics extra is missing.
"""

from __future__ import annotations

import numpy as np
import pytest
from _tsfoil import require_tsfoil

from shapeparam.airfoil import naca4
from shapeparam.errors import InputError
from shapeparam_aero import FlowCase, ParallelAnalyzer, TsfoilSolver
from shapeparam_aero.objective import DesignPoint
from shapeparam_aero.study import StudyConfig, run_study

SKIP_REASON = (
    "needs pytsfoil with a working Fortran build (`pip install -e plugins/shapeparam-aero`) "
    "(its Fortran core needs gfortran)"
)
pytestmark = pytest.mark.aero

MESH = {"n_x": 100, "n_y": 40, "n_airfoil": 50}


@pytest.fixture(scope="module")
def solver() -> TsfoilSolver:
    require_tsfoil(SKIP_REASON)
    return TsfoilSolver(**MESH, check_every=100, max_iterations=6000, lift_tolerance=2e-4)


def test_warm_start_reaches_the_cold_solution_with_fewer_sweeps(solver):
    foil = naca4("0012", n=101).points
    thicker = foil * [1.0, 1.03]
    base = solver.analyze(foil, mach=0.72, alpha=1.5)
    cold = solver.analyze(thicker, mach=0.72, alpha=1.5)
    warm = solver.analyze(thicker, mach=0.72, alpha=1.5, start=base)
    assert cold.converged and warm.converged and warm.info["warm_start"]
    assert warm.cl == pytest.approx(cold.cl, abs=2e-4)
    assert warm.cd == pytest.approx(cold.cd, rel=0.02, abs=1e-5)
    assert warm.info["iterations"] < cold.info["iterations"]
    assert warm.cl != base.cl  # it is the new airfoil's solution, not the old one
    # a state from another mesh or Mach number cannot seed this analysis
    other = TsfoilSolver(n_x=120, n_y=40, n_airfoil=50)
    with pytest.raises(InputError, match="warm start needs both equal"):
        other.analyze(thicker, mach=0.72, alpha=1.5, start=base)
    with pytest.raises(InputError, match="M = 0.72"):
        solver.analyze(thicker, mach=0.7, alpha=1.5, start=base)
    # results stay JSON-able: the state is not part of as_dict
    assert "state" not in warm.as_dict()


def test_parallel_map_can_return_failures_in_place(solver):
    foil = naca4("0012", n=101).points
    cases = [
        FlowCase(foil, mach=0.72, alpha=1.0),
        FlowCase(foil + [0.2, 0.0], mach=0.72, alpha=1.0),
        FlowCase(foil, mach=0.72, alpha=1.2),
    ]
    with ParallelAnalyzer(solver, max_workers=2) as pool:
        out = pool.map(cases, return_exceptions=True)
    assert isinstance(out[1], InputError) and "`cases[1]`" in str(out[1])
    assert out[0].cl < out[2].cl


def test_short_two_phase_run(solver, tmp_path):
    point = DesignPoint(0.35, mach=0.72, primary=True)
    cfg = StudyConfig(
        n_points=101,
        mesh=tuple(MESH.values()),
        validation_mesh=tuple(MESH.values()),
        points=(point,),
        phase1_iterations=2,
        phase2_iterations=1,
        workers=2,
        lift_tolerance=2e-4,
    )
    path = tmp_path / "ck.json"
    result = run_study(cfg, solver=solver, validation_solver=solver, checkpoint=path)
    p1, p2 = result.phase1, result.phase2
    for phase in (p1, p2):
        # the constraints hold exactly at every design the optimizer evaluated, the
        # line-search trials and the finite-difference perturbations included
        assert phase.max_residual < 1e-12
        assert phase.min_margin >= -1e-12
        for ev in phase.evaluations:
            assert ev.check["max_residual"] < 1e-12
            assert min(ev.check["margin"].values()) >= -1e-12
    assert p1.start.cl[0] == pytest.approx(0.35, abs=2e-3)
    assert p1.final.objective < p1.start.objective
    assert p2.final.objective <= p2.start.objective
    e = result.enrichment
    assert (e["variables_before"], e["variables_after"]) == (15, 23)
    assert e["surface_change"] <= 1e-12 and e["lattice_reset"] == 0.0
    # the enriched model's start is the phase I airfoil: same flow, up to solver noise
    assert p2.start.cd[0] == pytest.approx(p1.final.cd[0], rel=0.02, abs=2e-5)
    assert result.validation["phase2"][point.label]["cl"] == pytest.approx(0.35, abs=2e-4)
    # resuming the finished run answers everything from the checkpoint
    again = run_study(cfg, solver=solver, validation_solver=solver, checkpoint=path)
    assert again.resumed
    assert again.phase1.n_evaluations == again.phase2.n_evaluations == 0
    assert again.phase1.n_gradients == again.phase2.n_gradients == 0
    assert np.array_equal(again.phase2.x, p2.x)

"""The flow-analysis interface and its TSFOIL implementation.

The TSFOIL tests need pytsfoil with a working Fortran build (a dependency of this plugin, which
needs gfortran); they are skipped with that message when it is missing.  The interface tests
(validation, fixed-lift iteration, parallel plumbing) run everywhere.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from _tsfoil import require_tsfoil

from shapeparam.errors import InputError, ShapeParamError
from shapeparam_aero import (
    AirfoilAnalysis,
    AirfoilSolver,
    FlowCase,
    FlowSolverError,
    FlowSolverUnavailableError,
    ParallelAnalyzer,
    TsfoilSolver,
    airfoil_points,
    solve_for_lift,
    tsfoil_available,
)
from shapeparam_aero import tsfoil as tsfoil_module

SKIP_REASON = (
    "needs pytsfoil with a working Fortran build (`pip install -e plugins/shapeparam-aero`) "
    "(its Fortran core needs gfortran)"
)


def naca00(thickness: float = 0.12, n: int = 81) -> np.ndarray:
    """Symmetric NACA 4-digit airfoil (closed trailing edge), Selig order, (2n - 1, 2)."""
    x = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, n)))
    yt = (
        5.0
        * thickness
        * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)
    )
    return np.vstack([np.c_[x[::-1], yt[::-1]], np.c_[x[1:], -yt[1:]]])


def mirrored(points: np.ndarray) -> np.ndarray:
    """The airfoil reflected about the chord line, still in Selig order."""
    return (points * [1.0, -1.0])[::-1].copy()


# ---------------------------------------------------------------------------------- interface
class CubicLift(AirfoilSolver):
    """A fake solver with a known, nonlinear lift curve C_L = 0.1 a + 0.004 a^3 (a in degrees)."""

    name = "cubic"

    def __init__(self) -> None:
        self.calls: list[float] = []

    def analyze_at_alpha(self, points, *, mach, alpha):
        self.calls.append(alpha)
        cl = 0.1 * alpha + 0.004 * alpha**3
        x = np.linspace(0.0, 1.0, 5)
        return AirfoilAnalysis(
            cl=cl,
            cd=0.01,
            cm=0.0,
            alpha=alpha,
            mach=mach,
            x=x,
            cp_upper=-x,
            cp_lower=x,
            converged=True,
        )


def test_fixed_lift_secant_on_a_known_lift_curve():
    solver = CubicLift()
    res = solver.analyze(naca00(), mach=0.5, cl=0.9)
    a = res.alpha
    assert abs(0.1 * a + 0.004 * a**3 - 0.9) <= solver.lift_tolerance
    assert res.info["cl_target"] == 0.9
    assert [h[0] for h in res.info["lift_iterations"]] == solver.calls
    assert len(solver.calls) <= 8


def test_fixed_lift_reports_an_unreachable_target():
    def bounded(alpha: float) -> AirfoilAnalysis:
        x = np.linspace(0.0, 1.0, 3)
        return AirfoilAnalysis(
            cl=math.tanh(alpha),
            cd=0.0,
            cm=0.0,
            alpha=alpha,
            mach=0.5,
            x=x,
            cp_upper=x,
            cp_lower=x,
            converged=True,
        )

    with pytest.raises(FlowSolverError, match="did not reach C_L = 2"):
        solve_for_lift(bounded, 2.0, alpha0=0.0, slope0=1.0, alpha_range=(-9.0, 9.0))


def test_analyze_validates_its_arguments():
    solver = TsfoilSolver()  # validation happens before pytsfoil is needed
    foil = naca00()
    with pytest.raises(InputError, match="exactly one of `alpha`"):
        solver.analyze(foil, mach=0.75)
    with pytest.raises(InputError, match="exactly one of `alpha`"):
        solver.analyze(foil, mach=0.75, alpha=1.0, cl=0.5)
    with pytest.raises(InputError, match="`mach`"):
        solver.analyze(foil, mach=0.3, alpha=1.0)
    with pytest.raises(InputError, match="`alpha`"):
        solver.analyze(foil, mach=0.75, alpha=12.0)
    with pytest.raises(InputError, match="`n_airfoil`"):
        TsfoilSolver(n_x=100, n_airfoil=95)


def test_airfoil_points_checks_the_selig_order():
    foil = naca00()
    assert np.array_equal(airfoil_points(foil), foil)
    # a closed polyline stored without its repeated first vertex is closed again
    assert np.array_equal(airfoil_points(foil[:-1]), np.vstack([foil[:-1], foil[:1]]))
    cambered = foil + np.c_[np.zeros(len(foil)), 0.16 * foil[:, 0] * (1.0 - foil[:, 0])]
    airfoil_points(cambered)
    with pytest.raises(InputError, match="clockwise"):
        airfoil_points(cambered[::-1])
    with pytest.raises(InputError, match="chord"):
        airfoil_points(foil + [0.1, 0.0])
    bad = foil.copy()
    bad[10, 0] = bad[12, 0]
    with pytest.raises(InputError, match="vertex 11"):
        airfoil_points(bad)


def test_flow_result_serialises_to_json():
    x = np.linspace(0.0, 1.0, 4)
    res = AirfoilAnalysis(
        cl=0.5,
        cd=0.02,
        cm=-0.1,
        alpha=2.0,
        mach=0.75,
        x=x,
        cp_upper=-x,
        cp_lower=x,
        converged=True,
        info={"history": [(1, np.float32(0.5))]},
    )
    back = json.loads(json.dumps(res.as_dict()))
    assert back["cp_upper"] == (-x).tolist() and back["info"]["history"] == [[1, 0.5]]
    assert res.lift_to_drag == pytest.approx(25.0)


def test_missing_pytsfoil_gives_an_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "pytsfoil", None)  # makes `import pytsfoil` fail
    tsfoil_module._backend.cache_clear()
    try:
        with pytest.raises(FlowSolverUnavailableError) as info:
            TsfoilSolver().analyze(naca00(), mach=0.75, alpha=0.0)
        assert "pip install shapeparam-aero" in str(info.value)
        assert "gfortran" in str(info.value)
        assert isinstance(info.value, ShapeParamError)
        assert tsfoil_available()[0] is False
    finally:
        tsfoil_module._backend.cache_clear()


def test_importing_shapeparam_does_not_import_pytsfoil():
    code = (
        "import sys, shapeparam, shapeparam_aero; "
        "sys.exit('pytsfoil' in sys.modules or 'tsfoil_fortran' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


# ---------------------------------------------------------------------------------- TSFOIL
@pytest.fixture(scope="module")
def solver() -> TsfoilSolver:
    require_tsfoil(SKIP_REASON)
    return TsfoilSolver()


@pytest.fixture(scope="module")
def sweep(solver) -> dict[float, AirfoilAnalysis]:
    """NACA 0012 at M = 0.75 and alpha = -1.5, 0, 1.5 degrees (transonic, with shocks)."""
    foil = naca00()
    return {a: solver.analyze(foil, mach=0.75, alpha=a) for a in (-1.5, 0.0, 1.5)}


@pytest.mark.aero
def test_symmetric_airfoil_at_zero_incidence_has_no_lift(sweep):
    res = sweep[0.0]
    assert res.converged
    assert abs(res.cl) < 1e-3 and abs(res.cm) < 1e-3
    np.testing.assert_allclose(res.cp_upper, res.cp_lower, atol=1e-3)
    assert res.x[0] == 0.0 and res.x[-1] <= 1.0 and np.all(np.diff(res.x) > 0)


@pytest.mark.aero
def test_lift_grows_with_incidence_and_mirrors(sweep):
    cl = [sweep[a].cl for a in (-1.5, 0.0, 1.5)]
    assert cl[0] < cl[1] < cl[2]
    assert cl[2] > 0.3  # a shock-bearing lifting case, not a trivial one
    # the mirrored flow: C_L and C_M change sign, the (wave) drag is the same - this
    # checks the lower-surface shock drag, which pytsfoil 0.3.5 scales wrongly
    up, down = sweep[1.5], sweep[-1.5]
    assert down.cl == pytest.approx(-up.cl, abs=2e-4)
    assert down.cm == pytest.approx(-up.cm, abs=2e-4)
    assert up.cd > 0.005
    assert down.cd == pytest.approx(up.cd, rel=0.01)


@pytest.mark.aero
def test_fixed_lift_hits_the_target(solver):
    foil = naca00()
    res = solver.analyze(foil, mach=0.75, cl=0.63)
    assert abs(res.cl - 0.63) <= 1e-4
    assert res.converged
    # TSFOIL's wave drag here is about 0.025 (the paper's Euler solver: 0.0313)
    assert 0.02 < res.cd < 0.03
    # the warm-started fixed-lift solution agrees with a cold analysis at its angle
    cold = solver.analyze(foil, mach=0.75, alpha=res.alpha)
    assert cold.cl == pytest.approx(res.cl, abs=5e-4)
    assert cold.cd == pytest.approx(res.cd, rel=0.01)


@pytest.mark.aero
def test_agrees_with_pytsfoils_own_driver(solver, tmp_path):
    """Our block-wise relaxation is PyTSFoil.run() cut into blocks: same sweeps, same answer."""
    import contextlib
    import io

    backend = tsfoil_module._backend()
    foil = naca00(0.10)
    ours = TsfoilSolver(max_iterations=1000, check_every=250, tolerance=1e-12)
    res = ours.analyze(foil, mach=0.7, alpha=1.0)
    cwd = os.getcwd()
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            ref = backend.cls(airfoil_coordinates=foil, work_dir=str(tmp_path))
            ref.set_config(
                EMACH=0.7,
                ALPHA=1.0,
                MAXIT=1000,
                CVERGE=0.0,
                EPS=ours.eps,
                n_point_x=ours.n_x,
                n_point_y=ours.n_y,
                n_point_airfoil=ours.n_airfoil,
                flag_output=False,
                flag_output_summary=False,
                flag_output_shock=False,
                flag_output_field=False,
                flag_print_info=False,
            )
            ref.run()
    finally:
        os.chdir(cwd)
    s = ref.data_summary
    assert (res.cl, res.cm) == (float(s["cl"]), float(s["cm"]))  # bit for bit
    chord = slice(ref.mesh["ile"], ref.mesh["ite"] + 1)
    np.testing.assert_array_equal(res.cp_upper, s["cpu"][chord])
    np.testing.assert_array_equal(res.cp_lower, s["cpl"][chord])


@pytest.mark.aero
def test_working_directory_is_restored(solver, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = solver.analyze(naca00(), mach=0.6, alpha=0.5)
    assert os.getcwd() == str(tmp_path)
    assert list(tmp_path.iterdir()) == []  # nothing written into the caller's directory
    assert res.cl > 0


@pytest.mark.aero
def test_working_directory_is_restored_after_a_failure(solver, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    backend = tsfoil_module._backend()

    def broken(self):
        raise RuntimeError("spline failure")

    monkeypatch.setattr(backend.cls, "compute_geometry_derivatives", broken)
    with pytest.raises(FlowSolverError, match="TSFOIL failed.*spline failure"):
        solver.analyze(naca00(), mach=0.6, alpha=0.5)
    assert os.getcwd() == str(tmp_path)


@pytest.mark.aero
def test_parallel_evaluation_equals_serial(solver):
    cases = [
        FlowCase(naca00(0.12), mach=0.6, alpha=0.5),
        FlowCase(naca00(0.10), mach=0.7, alpha=1.0),
    ]
    with ParallelAnalyzer(solver, max_workers=2) as pool:
        parallel = pool.map(cases)
        # a bad case comes back as the worker's error, naming the case
        with pytest.raises(InputError, match=r"`cases\[1\]`.*leading edge"):
            pool.map([cases[0], FlowCase(naca00() + [0.2, 0.0], mach=0.6, alpha=0.0)])
    serial = [case.run(solver) for case in cases]
    for p, s in zip(parallel, serial):
        assert (p.cl, p.cd, p.cm, p.alpha, p.converged) == (s.cl, s.cd, s.cm, s.alpha, s.converged)
        np.testing.assert_array_equal(p.cp_upper, s.cp_upper)
        np.testing.assert_array_equal(p.cp_lower, s.cp_lower)
    assert parallel[0].cl != parallel[1].cl

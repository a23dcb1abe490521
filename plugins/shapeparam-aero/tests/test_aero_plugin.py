"""The aerodynamics plugin: installed, registered, and on the one flow-solver interface."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import shapeparam.flow
from shapeparam.errors import InputError
from shapeparam.registry import build_registry
from shapeparam_aero import AirfoilAnalysis, AirfoilSolver, FlowCase, ParallelAnalyzer, analyze_many


class LinearLift(AirfoilSolver):
    """A fake airfoil solver: C_L = 0.1 alpha + 0.01 * (max thickness) (alpha in degrees)."""

    name = "linear-lift"

    def analyze_at_alpha(self, points, *, mach, alpha):
        x = np.linspace(0.0, 1.0, 4)
        thick = float(np.ptp(points[:, 1]))
        return AirfoilAnalysis(
            cl=0.1 * alpha + 0.01 * thick,
            cd=0.002 * mach,
            cm=-0.01 * alpha,
            alpha=alpha,
            mach=mach,
            x=x,
            cp_upper=-x,
            cp_lower=x,
            converged=True,
            info={"thread": threading.get_ident()},
        )


def naca(t: float = 0.12, n: int = 41) -> np.ndarray:
    x = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, n)))
    yt = 5 * t * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)
    return np.vstack([np.c_[x[::-1], yt[::-1]], np.c_[x[1:], -yt[1:]]])


def test_plugin_is_installed_and_registers_its_solver_and_demo():
    reg = build_registry()
    entry = reg.get("flow_solver", "tsfoil")
    assert entry.distribution == "shapeparam-aero"
    assert issubclass(entry.load(), shapeparam.flow.FlowSolver)
    assert issubclass(entry.load(), AirfoilSolver)
    demo = {e.command_name: e for e in reg.commands("demo")}["airfoil-opt"]
    assert demo.distribution == "shapeparam-aero"
    assert demo.load().name == "airfoil-opt"


def test_one_name_per_concept_the_errors_are_the_core_ones():
    import shapeparam_aero

    assert shapeparam_aero.FlowSolverError is shapeparam.flow.FlowSolverError
    assert shapeparam_aero.FlowSolverUnavailableError is shapeparam.flow.FlowSolverUnavailableError
    assert not hasattr(shapeparam_aero, "FlowSolver") and not hasattr(shapeparam_aero, "FlowResult")


def test_setup_and_run_through_the_general_interface(tmp_path):
    solver = LinearLift()
    pts = naca()
    run = solver.setup(tmp_path / "run", pts, mach=0.6, alpha=2.0)
    assert run.solver == "linear-lift" and run.spec["alpha"] == 2.0 and run.spec["cl"] is None
    np.testing.assert_array_equal(np.loadtxt(run.run_dir / "airfoil.dat"), pts)  # bit-identical
    assert json.loads((run.run_dir / "run.json").read_text())["spec"]["mach"] == 0.6
    res = solver.run(run)
    assert isinstance(res, shapeparam.flow.FlowResult)
    direct = solver.analyze(pts, mach=0.6, alpha=2.0)
    assert res.values == {"cl": direct.cl, "cd": direct.cd, "cm": direct.cm, "alpha": 2.0}
    np.testing.assert_array_equal(res.info["cp_upper"], direct.cp_upper)
    assert res.run_dir == run.run_dir and res.sensitivities == {}
    saved = json.loads((run.run_dir / "result.json").read_text())
    assert saved["cl"] == direct.cl
    # fixed lift through the same interface: alpha found such that C_L = 0.5
    res = solver.evaluate(tmp_path / "lift", pts, mach=0.6, cl=0.5)
    assert abs(res.values["cl"] - 0.5) <= solver.lift_tolerance


def test_setup_refuses_bad_conditions(tmp_path):
    solver = LinearLift()
    with pytest.raises(InputError, match="exactly one of `alpha`"):
        solver.setup(tmp_path, naca(), mach=0.6)
    with pytest.raises(InputError, match="'reynolds'"):
        solver.setup(tmp_path, naca(), mach=0.6, alpha=1.0, reynolds=1e6)
    with pytest.raises(InputError, match="leading edge"):
        solver.setup(tmp_path / "x", naca() + [0.3, 0.0], mach=0.6, alpha=1.0)
    assert not (tmp_path / "x").exists()


def test_parallel_analyzer_uses_the_executor_it_is_given():
    cases = [
        FlowCase(naca(t), mach=0.6, alpha=a) for t, a in [(0.1, 0.0), (0.12, 1.0), (0.15, 2.0)]
    ]
    serial = [c.run(LinearLift()) for c in cases]
    with ThreadPoolExecutor(max_workers=2) as ex:
        with ParallelAnalyzer(LinearLift(), executor=ex) as pool:
            threaded = pool.map(cases)
        # the caller's executor is not shut down by the analyzer
        assert ex.submit(lambda: 7).result() == 7
    assert [r.cl for r in threaded] == [r.cl for r in serial]
    assert all(r.info["thread"] != threading.get_ident() for r in threaded)
    inline = analyze_many(LinearLift(), cases, executor="serial")
    assert [r.cl for r in inline] == [r.cl for r in serial]
    assert all(r.info["thread"] == threading.get_ident() for r in inline)


def test_parallel_analyzer_default_pool_runs_in_other_processes():
    import os

    cases = [FlowCase(naca(), mach=0.6, alpha=1.0)]
    res = analyze_many(_PidSolver(), cases, max_workers=1)
    assert res[0].info["pid"] != os.getpid()


class _PidSolver(LinearLift):
    def analyze_at_alpha(self, points, *, mach, alpha):
        import os

        return super().analyze_at_alpha(points, mach=mach, alpha=alpha).with_info(pid=os.getpid())


def test_parallel_analyzer_refuses_a_bad_executor():
    with pytest.raises(InputError, match="`executor`"):
        with ParallelAnalyzer(LinearLift(), executor="threads") as pool:
            pool.map([FlowCase(naca(), mach=0.6, alpha=0.0)])


CHECK = Path(__file__).resolve().parents[3] / "scripts" / "check_tsfoil.py"


def _check_tsfoil(prelude: str) -> subprocess.CompletedProcess:
    if not CHECK.exists():
        pytest.skip(f"{CHECK} not found (plugin tested outside the repository)")
    code = f"{prelude}; import runpy; runpy.run_path({str(CHECK)!r}, run_name='__main__')"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)


def test_build_check_fails_when_pytsfoil_does_not_work():
    # `import pytsfoil` failing stands in for a broken Fortran build
    out = _check_tsfoil("import sys; sys.modules['pytsfoil'] = None")
    assert out.returncode == 1
    assert "TSFOIL does not run: FlowSolverUnavailableError" in out.stderr


@pytest.mark.aero
def test_build_check_passes_with_a_real_analysis():
    from shapeparam_aero import tsfoil_available

    ok, why = tsfoil_available()
    if not ok:
        pytest.skip(why)
    out = _check_tsfoil("pass")
    assert out.returncode == 0, out.stderr
    cl = float(out.stdout.split("C_L = ")[1].split()[0])
    assert 0.05 < cl < 0.25  # thin-airfoil theory: about 0.13 at 1 degree, M = 0.5

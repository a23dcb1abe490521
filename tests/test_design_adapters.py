"""SciPy and OpenMDAO adapters: check_partials to 1e-6 (central differences), the declared
sparsity, matrix-free products equal to the partials, and the examples end to end."""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import shapeparam as sp
from shapeparam import geomcon as gc
from shapeparam.adapters.scipy import bounds, constraints
from shapeparam.dv import DesignProblem
from shapeparam.dv.sparsity import structure, values

try:
    import openmdao.api as om
except ImportError as exc:  # the extra is part of CI's install (scripts/test.sh)
    if os.environ.get("CI") == "true":
        raise RuntimeError("CI=true and OpenMDAO is not installed (extra `openmdao`)") from exc
    pytest.skip("needs the openmdao extra", allow_module_level=True)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _problem() -> DesignProblem:
    foil = sp.airfoil.naca4("0012", n=41)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
    model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    model.add(sp.PilotPoint(foil.nearest((0.0, 0.0))), name="le")
    problem = DesignProblem(model)
    problem.add_parameter_dv("top", lower=0.0, upper=0.2, scale=10.0)
    problem.add_parameter_dv("le")
    problem.add_local_dv("loc", ranges=[(2, 4), (0, 2)], axis="y")
    problem.add_point_set("probe", [[0.5, 0.01], [0.3, 0.0]])
    problem.add_constraint("t", gc.Thickness(foil, (0.1, 0), (0.8, 0), n_chord=3), lower=0.9)
    problem.add_constraint("area", gc.EnclosedVolume(foil), lower=1.0, upper=1.2)
    return problem


@pytest.mark.parametrize("kind", ["ShapeComp", "ShapeJacVecComp"])
def test_check_partials_agree_with_central_differences(kind):
    from shapeparam.adapters import openmdao as adapter

    prob = om.Problem(reports=False)
    prob.model.add_subsystem("geo", getattr(adapter, kind)(problem=_problem()), promotes=["*"])
    prob.setup()
    prob.set_val("top", 0.07)
    prob.set_val("loc", [0.01, -0.01, 0.02, 0.0])
    prob.run_model()
    data = prob.check_partials(method="fd", form="central", step=1e-6, out_stream=None)
    assert len(data["geo"]) == 4 * 3
    for key, v in data["geo"].items():
        for mode in ("J_fwd", "J_rev"):
            if mode in v:
                fd = v["J_fd"]
                err = np.linalg.norm(v[mode] - fd) / np.linalg.norm(fd)
                assert err < 1e-6, (key, mode, err)


def test_registered_design_variables_and_constraints():
    from shapeparam.adapters.openmdao import ShapeComp

    prob = om.Problem(reports=False)
    prob.model.add_subsystem("geo", ShapeComp(problem=_problem()), promotes=["*"])
    prob.setup()
    prob.final_setup()
    dvs = prob.model.get_design_vars()
    assert set(dvs) == {"top", "le", "loc"}
    assert dvs["top"]["lower"] == pytest.approx(0.0)
    assert dvs["top"]["ref"] == pytest.approx(0.1)
    cons = prob.model.get_constraints()
    assert set(cons) == {"t", "area"}
    assert cons["area"]["upper"] == pytest.approx(1.2)


def test_declared_sparsity_is_exact_and_sparse():
    """A pilot point moving y moves only y rows; a local variable only its control's support;
    the declared entries reproduce the dense jacobian exactly."""
    problem = _problem()
    st = structure(problem, "surface")
    n = problem.model.geometry.n_points
    assert st.rows["top"].size == n  # y rows only
    assert np.all(st.rows["top"] % 2 == 1)
    basis = problem.model.embedding.basis.tocsc()
    sel = problem.local_selection("loc")
    support = sum(basis.indptr[c + 1] - basis.indptr[c] for c in sel.controls)
    assert st.rows["loc"].size == support
    x = problem.dv.x0 + 0.01
    data = values(problem, x, st)
    J = problem.jacobian(x)
    sl = problem.dv.slices()
    for var in problem.dv:
        rebuilt = np.zeros((J.shape[0], var.size))
        rebuilt[st.rows[var.name], st.cols[var.name]] = data[var.name]
        np.testing.assert_allclose(rebuilt, J[:, sl[var.name]], atol=1e-13)


def test_scipy_helpers_carry_bounds_and_exact_jacobians():
    problem = _problem()
    b = bounds(problem)
    np.testing.assert_array_equal(b.lb, problem.dv.lower)
    cons = constraints(problem)
    assert [c.lb.tolist() for c in cons] == [[0.9] * 3, [1.0]]
    x = problem.dv.x0 + 0.005
    np.testing.assert_array_equal(cons[0].jac(x), problem.constraint_jacobian(x, "t"))


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_scipy_example_reaches_the_target_within_constraints(tmp_path):
    runs = _load("scipy_inverse_design").main(tmp_path)
    for summary in runs.values():
        assert summary["success"]
        assert summary["objective_end"] < 0.05 * summary["objective_start"]
        assert summary["thickness_min"] >= 0.97 - 1e-8
        assert summary["area"] >= 1.0 - 1e-8
    pilot, local = runs["pilot-points"], runs["local"]
    assert pilot["le_motion"] < 1e-12  # held by the parameterization, whatever the optimizer does
    assert pilot["objective_end"] < 0.01 * pilot["objective_start"]
    assert pilot["n_dv"] < local["n_dv"]
    assert (tmp_path / "inverse-design.png").stat().st_size > 10_000


def test_openmdao_example_lowers_drag_within_constraints(tmp_path):
    summary = _load("openmdao_wing_drag").main(tmp_path)
    assert summary["success"]
    assert summary["drag_end"] < 0.9 * summary["drag_start"]
    assert summary["thickness_min"] >= 0.85 - 1e-6
    assert summary["volume"] >= 0.95 - 1e-6
    assert (tmp_path / "wing-drag.png").stat().st_size > 10_000


def test_partials_with_and_without_the_dense_basis_agree():
    problem = _problem()
    x = problem.dv.x0 + 0.01
    a = values(problem, x, structure(problem, "surface"))
    b = values(problem, x, structure(problem, "surface", dense_bytes=0))
    for name in a:
        np.testing.assert_allclose(a[name], b[name], atol=1e-14)


def test_check_partials_on_a_nonlinear_case_with_section_groups():
    """The wing case (volume held, section groups): every coordinate is declared and the
    partials still agree with central differences."""
    from shapeparam.adapters.openmdao import ShapeComp
    from shapeparam.case import load_case

    case = load_case(EXAMPLES / "cases" / "wing.toml")
    case.model.tol = 1e-14  # the Newton tolerance bounds the differences' accuracy (tol / step)
    problem = DesignProblem.from_case(case)
    wing = case.model.geometry
    lo, hi = wing.points.min(0), wing.points.max(0)
    ys = [lo[1] + 0.2 * (hi[1] - lo[1]), lo[1] + 0.8 * (hi[1] - lo[1])]
    problem.add_constraint(
        "t",
        gc.Thickness(
            wing,
            [[lo[0] + 0.1, y, 0] for y in ys],
            [[lo[0] + 0.7, y, 0] for y in ys],
            n_chord=2,
            n_span=2,
        ),
    )
    prob = om.Problem(reports=False)
    comp = ShapeComp(problem=problem, add_design_vars=False)
    prob.model.add_subsystem("geo", comp, promotes=["*"])
    prob.setup()
    prob.set_val("tip:tz", 0.1)
    prob.set_val("tip:ry", 0.03)
    prob.run_model()
    n = wing.n_points
    assert comp._structure["surface"].rows["tip.tz"].size == 3 * n
    data = prob.check_partials(
        method="fd", form="central", step=1e-5, out_stream=None, includes=["geo"]
    )
    for key, v in data["geo"].items():
        fd = v["J_fd"]
        if np.linalg.norm(fd) > 1e-10:
            err = np.linalg.norm(v["J_fwd"] - fd) / np.linalg.norm(fd)
            assert err < 1e-6, (key, err)
        else:
            assert np.linalg.norm(v["J_fwd"]) < 1e-6, key


def test_without_openmdao_the_component_names_the_extra():
    import subprocess

    code = (
        "import sys\n"
        "sys.modules['openmdao'] = None\n"
        "sys.modules['openmdao.api'] = None\n"
        "import shapeparam.adapters.openmdao as a\n"
        "try:\n"
        "    a.ShapeComp\n"
        "except ImportError as exc:\n"
        "    print(type(exc).__name__, exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "MissingExtraError" in out.stdout
    assert "pip install shapeparam[openmdao]" in out.stdout

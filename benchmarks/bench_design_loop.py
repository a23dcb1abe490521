"""The design loop at scale: an OpenMDAO component on a 185K-point surface with 50 design
variables, and an extra 1M-point set.

Compared as ratios within one run (docs/benchmarks.md, "Design loop"):

* ``solve``            -- ``model.solve(targets)`` alone (the plain deformation);
* ``om-compute``       -- ``Problem.run_model()`` of a :class:`ShapeComp` at a new ``x`` (50
                          ``set_val``, solve, surface output through OpenMDAO's vectors);
* ``om-compute-method`` -- ``ShapeComp.compute`` alone at a new ``x``;
* ``om-partials``      -- ``Problem.model.run_linearize()``: every sparse partial of the surface
                          w.r.t. the 50 design variables at the current ``x``;
* ``jvp`` / ``vjp``    -- :meth:`DesignProblem.jvp` / :meth:`~DesignProblem.vjp`, the work of
                          one ``compute_jacvec_product`` (forward / reverse);
* ``om-jacvec-fwd``    -- ``Problem.compute_jacvec_product`` through :class:`ShapeJacVecComp`;
* ``apply``            -- one lattice apply of the surface (a deformation's product);
* ``update-surface`` / ``update-with-1M`` / ``apply-1M`` -- a new ``x`` with the surface only,
                          with the surface and the 1M-point set, and the 1M-point apply alone.

    OPENBLAS_NUM_THREADS=1 python -m pytest benchmarks/bench_design_loop.py --benchmark-only
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from problems import ellipsoid_surface

import shapeparam as sp
from shapeparam.dv import DesignProblem

N_POINTS = 185_000
N_DV = 50
N_EXTRA = 1_000_000


@cache
def _problem(extra: bool = False) -> DesignProblem:
    geo = ellipsoid_surface(N_POINTS)
    model = sp.ShapeModel(
        geo, sp.Lattice.around(geo, shape=(4, 4, 4), padding=0.1), energy="laplacian"
    )
    rng = np.random.default_rng(1)
    for i, v in enumerate(rng.choice(N_POINTS, size=N_DV, replace=False)):
        model.add(sp.PilotPoint(int(v), components="z"), name=f"p{i}")
    problem = DesignProblem(model)
    for i in range(N_DV):
        problem.add_parameter_dv(f"p{i}")
    if extra:
        problem.add_point_set("volume", 0.9 * ellipsoid_surface(N_EXTRA, seed=5).points)
    return problem


def _xs(problem: DesignProblem) -> list[np.ndarray]:
    rng = np.random.default_rng(2)
    return [problem.dv.x0 + 0.005 * rng.standard_normal(problem.dv.size) for _ in range(2)]


def _cycle(items):
    state = {"i": 0}

    def nxt():
        state["i"] += 1
        return items[state["i"] % len(items)]

    return nxt


def test_solve(benchmark):
    problem = _problem()
    model = problem.model
    targets = [{f"p{i}": x[i : i + 1] for i in range(N_DV)} for x in _xs(problem)]
    nxt = _cycle(targets)
    model.solve(nxt())
    benchmark.extra_info.update(n_points=N_POINTS, n_dv=N_DV)
    benchmark(lambda: model.solve(nxt()))


@pytest.fixture(scope="module")
def om_problem():
    om = pytest.importorskip("openmdao.api")
    from shapeparam.adapters.openmdao import ShapeComp

    problem = _problem()
    prob = om.Problem(reports=False)
    prob.model.add_subsystem(
        "geo", ShapeComp(problem=problem, add_design_vars=False), promotes=["*"]
    )
    prob.setup()
    prob.final_setup()
    return prob, problem


def test_om_compute(benchmark, om_problem):
    prob, problem = om_problem
    nxt = _cycle(_xs(problem))

    def run():
        x = nxt()
        for i in range(N_DV):
            prob.set_val(f"p{i}", x[i])
        prob.run_model()

    run()
    benchmark(run)


def test_om_compute_method(benchmark, om_problem):
    """``ShapeComp.compute`` alone, with plain dictionaries for OpenMDAO's vectors."""
    prob, problem = om_problem
    comp = prob.model.geo
    inputs = [{f"p{i}": x[i : i + 1] for i in range(N_DV)} for x in _xs(problem)]
    nxt = _cycle(inputs)
    outputs: dict = {}
    comp.compute(nxt(), outputs)
    benchmark(lambda: comp.compute(nxt(), outputs))


def test_om_partials(benchmark, om_problem):
    prob, _ = om_problem
    prob.run_model()
    prob.model.run_linearize()
    nnz = sum(r.size for r in prob.model.geo._structure["surface"].rows.values())
    benchmark.extra_info.update(declared_nonzeros=nnz)
    benchmark(prob.model.run_linearize)


def test_jvp(benchmark):
    problem = _problem()
    x = _xs(problem)[0]
    dx = np.random.default_rng(3).standard_normal(problem.dv.size)
    problem.jvp(dx, x)
    benchmark(lambda: problem.jvp(dx, x))


def test_vjp(benchmark):
    problem = _problem()
    x = _xs(problem)[0]
    G = np.random.default_rng(4).standard_normal((N_POINTS, 3))
    problem.vjp(G, x)
    benchmark(lambda: problem.vjp(G, x))


def test_apply(benchmark):
    problem = _problem()
    D = problem.evaluate(_xs(problem)[0]).D
    ps = problem.point_set("surface")
    benchmark(lambda: ps.apply(D))


def test_update_surface(benchmark):
    problem = _problem(extra=True)
    nxt = _cycle(_xs(problem))
    benchmark(lambda: problem.points(nxt()))


def test_update_with_1M(benchmark):
    problem = _problem(extra=True)
    nxt = _cycle(_xs(problem))

    def run():
        x = nxt()
        problem.points(x)
        problem.points(x, "volume")

    benchmark(run)


def test_apply_1M(benchmark):
    problem = _problem(extra=True)
    D = problem.evaluate(_xs(problem)[0]).D
    ps = problem.point_set("volume")
    benchmark(lambda: ps.apply(D))


@pytest.fixture(scope="module")
def om_matrix_free():
    om = pytest.importorskip("openmdao.api")
    from shapeparam.adapters.openmdao import ShapeJacVecComp

    problem = _problem()
    prob = om.Problem(reports=False)
    prob.model.add_subsystem(
        "geo", ShapeJacVecComp(problem=problem, add_design_vars=False), promotes=["*"]
    )
    prob.setup(mode="fwd")
    prob.final_setup()
    prob.run_model()
    return prob, problem


def test_om_jacvec_fwd(benchmark, om_matrix_free):
    """``Problem.compute_jacvec_product`` forward through the matrix-free component."""
    prob, _ = om_matrix_free
    rng = np.random.default_rng(6)
    wrt = [f"p{i}" for i in range(N_DV)]
    seed = {name: rng.standard_normal(1) for name in wrt}
    prob.compute_jacvec_product(of=["surface"], wrt=wrt, mode="fwd", seed=seed)
    benchmark(lambda: prob.compute_jacvec_product(of=["surface"], wrt=wrt, mode="fwd", seed=seed))

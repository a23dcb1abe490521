"""Every installed deformation backend on the same problems (see :mod:`shapeparam.benchmark`).

Groups ``backends-<problem>-setup`` (model + :meth:`ShapeModel.prepare`) and
``backends-<problem>-deform`` (one solve with new targets, after a warm-up solve), one case per
backend configuration; ``extra_info`` records the system size, the residual, the roughness and
the spread of the result, so a run holds the whole comparison.  Compare as ratios within one
run::

    python -m pytest benchmarks/bench_backends.py --benchmark-only -q
    python -m pytest benchmarks/bench_backends.py --benchmark-only -k "airfoil or wing"

The ``large`` problem (184,900 vertices) is marked ``slow``; the surface backend's set-up there
takes minutes (a sparse factorization of ~555K unknowns).
"""

from __future__ import annotations

from functools import lru_cache

import pytest

from shapeparam.benchmark import PROBLEMS, build_model, configs_for, roughness, spread
from shapeparam.registry import get_registry

CONFIGS = configs_for(get_registry())


@lru_cache(maxsize=1)
def problem(name: str):
    return PROBLEMS[name](repeat=6)


def cases():
    out = []
    for name in PROBLEMS:
        for cfg in CONFIGS:
            if cfg.problems is not None and name not in cfg.problems:
                continue
            marks = [pytest.mark.slow] if name == "large" else []
            out.append(pytest.param(name, cfg, id=f"{name}-{cfg.label}", marks=marks))
    return out


def _info(benchmark, prob, cfg, model, result=None):
    benchmark.extra_info.update(
        {
            "problem": prob.name,
            "backend": cfg.label,
            "deformer": cfg.deformer,
            "energy": cfg.energy,
            "n_points": prob.geometry.n_points,
            "n_dof": model.deformer.n_dof,
            "n_values": model.n_values,
        }
    )
    if result is not None:
        u = result.points - prob.geometry.points
        benchmark.extra_info.update(
            {
                "residual": result.max_residual,
                "iterations": result.iterations,
                "roughness": roughness(prob.geometry, u),
                "spread": spread(prob.geometry, u, prob.driven),
            }
        )


@pytest.mark.parametrize(("name", "cfg"), cases())
def test_setup(benchmark, name, cfg):
    prob = problem(name)
    benchmark.group = f"backends-{name}-setup"

    def build():
        model, _ = build_model(prob, cfg)
        model.prepare()
        return model

    model = benchmark.pedantic(build, rounds=1 if name == "large" else 3, iterations=1)
    _info(benchmark, prob, cfg, model)


@pytest.mark.parametrize(("name", "cfg"), cases())
def test_deform(benchmark, name, cfg):
    prob = problem(name)
    benchmark.group = f"backends-{name}-deform"
    model, target_sets = build_model(prob, cfg)
    model.solve(target_sets[0])  # warm-up: set-up and first solve
    it = iter(range(10**9))

    def setup():
        return (target_sets[1 + next(it) % (len(target_sets) - 1)],), {}

    result = benchmark.pedantic(model.solve, setup=setup, rounds=len(target_sets) - 1, iterations=1)
    _info(benchmark, prob, cfg, model, result)

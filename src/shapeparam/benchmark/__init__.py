"""The benchmark harness: the same problems on every installed deformation backend.

Used by ``shapeparam bench`` (a table and a PNG) and by ``benchmarks/bench_backends.py``
(pytest-benchmark).  The problems (:mod:`~shapeparam.benchmark.problems`) are made in code and
seeded; the backend configurations come from the registry — each backend's plugin registers its
own with ``registry.add_benchmark(...)`` in the ``shapeparam_register_benchmarks`` hook — so the
harness names no backend (:mod:`~shapeparam.benchmark.harness`); the shape measures are in
:mod:`~shapeparam.benchmark.measures`.  No plotting here: figures are drawn by the command.

Examples
--------
>>> from shapeparam.benchmark import configs_for, run_case, scaled_problem
>>> from shapeparam.registry import build_registry
>>> reg = build_registry(entry_points=False)
>>> [c.label for c in configs_for(reg, ["lattice"])]
['lattice-elastic']
>>> r = run_case(scaled_problem("airfoil", 0.1, repeat=2), configs_for(reg, ["lattice"])[0],
...              registry=reg)
>>> r.error is None and r.residual < 1e-10
True
"""

from __future__ import annotations

from .harness import BenchmarkConfig, CaseResult, build_model, configs_for, machine, run_case
from .measures import roughness, spread
from .problems import (
    PROBLEMS,
    Problem,
    airfoil_problem,
    large_problem,
    scaled_problem,
    wing_problem,
)

__all__ = [
    "PROBLEMS",
    "BenchmarkConfig",
    "CaseResult",
    "Problem",
    "airfoil_problem",
    "build_model",
    "configs_for",
    "large_problem",
    "machine",
    "roughness",
    "run_case",
    "scaled_problem",
    "spread",
    "wing_problem",
]

"""The benchmark harness: backend configurations from the registry, one measured case, the machine.

For every backend configuration (registered by its plugin through
``shapeparam_register_benchmarks``; a deformer with none runs with its ``for_geometry`` defaults
and the least-squares energy) each problem reports

* **set-up** — building the model and :meth:`~shapeparam.core.model.ShapeModel.prepare`
  (embedding, energy, factorization), seconds;
* **deform** — the median time of one :meth:`~shapeparam.core.model.ShapeModel.solve` with new
  targets (``repeat`` target sets), seconds;
* **peak memory** — the peak of :mod:`tracemalloc` during set-up and the first solve, MB (Python
  and numpy allocations; memory that compiled libraries allocate themselves — SuperLU's factors,
  libigl's work arrays — is not seen);
* **residual** — the largest target residual over the solves;
* **roughness** and **spread** (:mod:`shapeparam.benchmark.measures`).

Nothing here names a backend: the configurations come from the registry.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
import tracemalloc
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .config import BenchmarkConfig
from .measures import roughness, spread
from .problems import Problem

__all__ = ["BenchmarkConfig", "CaseResult", "build_model", "configs_for", "machine", "run_case"]


def configs_for(
    registry: Any = None, selected: Sequence[str] | None = None
) -> list[BenchmarkConfig]:
    """The benchmark configurations of the available deformers.

    Parameters
    ----------
    registry : Registry, optional
        Default: the process-wide registry.
    selected : sequence of str, optional
        Keep configurations whose label or deformer name is listed.

    Returns
    -------
    list of BenchmarkConfig
        Per available deformer, in name order: the configurations its plugins registered, or
        ``BenchmarkConfig(name, name, "least-squares")`` when none did.
    """
    if registry is None:
        from ..registry import get_registry

        registry = get_registry()
    registered: dict[str, list[BenchmarkConfig]] = {}
    for entry in registry.entries("benchmark"):
        cfg = entry.load()
        registered.setdefault(cfg.deformer, []).append(cfg)
    out = []
    for name in registry.available("deformer"):
        for cfg in registered.get(name, [BenchmarkConfig(name, name, "least-squares")]):
            if selected and cfg.label not in selected and cfg.deformer not in selected:
                continue
            out.append(cfg)
    return out


@dataclass
class CaseResult:
    """Measurements of one (problem, configuration)."""

    problem: str
    config: str
    n_points: int
    n_dof: int | None = None
    n_values: int | None = None
    setup_s: float | None = None
    deform_s: float | None = None
    peak_mb: float | None = None
    residual: float | None = None
    roughness: float | None = None
    spread: float | None = None
    iterations: int | None = None
    error: str | None = None


def build_model(
    problem: Problem, config: BenchmarkConfig, registry: Any = None
) -> tuple[Any, list[dict]]:
    """A fresh model of ``problem`` on ``config`` with its parameters; returns (model, targets)."""
    from ..core.model import ShapeModel

    model = ShapeModel(
        problem.geometry,
        deformer=config.deformer,
        energy=config.energy,
        deformer_options=dict(config.options.get(problem.name, {})) or None,
        registry=registry,
        **dict(config.model_options),
    )
    return model, problem.add(model)


def run_case(problem: Problem, config: BenchmarkConfig, *, registry: Any = None) -> CaseResult:
    """Set up, deform ``len(targets)`` times and measure (see the module docstring).

    Errors (an energy that does not apply, a failed solve, too little memory) are recorded in
    :attr:`CaseResult.error` instead of raised.
    """
    out = CaseResult(problem.name, config.label, problem.geometry.n_points)
    tracing = tracemalloc.is_tracing()
    try:
        if not tracing:
            tracemalloc.start()
        tracemalloc.reset_peak()
        t0 = time.perf_counter()
        model, target_sets = build_model(problem, config, registry)
        model.prepare()
        out.setup_s = time.perf_counter() - t0
        result = model.solve(target_sets[0])
        out.peak_mb = tracemalloc.get_traced_memory()[1] / 2**20
        if not tracing:
            tracemalloc.stop()
        times, residuals, iters = [], [result.max_residual], [result.iterations]
        for targets in target_sets[1:] or target_sets[:1]:
            t1 = time.perf_counter()
            result = model.solve(targets)
            times.append(time.perf_counter() - t1)
            residuals.append(result.max_residual)
            iters.append(result.iterations)
        out.deform_s = statistics.median(times)
        out.residual = float(max(residuals))
        out.iterations = int(max(iters))
        out.n_dof = int(model.deformer.n_dof)
        out.n_values = int(model.n_values)
        u = result.points - problem.geometry.points
        out.roughness = roughness(problem.geometry, u)
        out.spread = spread(problem.geometry, u, problem.driven)
    except (Exception, MemoryError) as exc:  # noqa: BLE001 - a benchmark row, not a crash
        out.error = f"{type(exc).__name__}: {exc}"
    finally:
        if not tracing and tracemalloc.is_tracing():
            tracemalloc.stop()
    return out


def machine() -> dict[str, Any]:
    """CPU, cores, memory, Python and library versions, BLAS threads: for the results' header."""
    import scipy

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = None
    try:
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError, AttributeError):
        pass
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_gb": None if mem is None else round(mem, 1),
        "load_1min": load,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS") or os.environ.get("OMP_NUM_THREADS"),
    }

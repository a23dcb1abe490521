"""Paper §5.A: one wingtip deformation at the paper's sizes (the paper: 1-2 s).

~8,500 surface vertices, a 4 x 20 x 3 = 240-point lattice, the Laplacian energy, 8 (winglet) or
10 (C-wing) rigid section groups of 10 pinned vertices.  Cases, timed in one run:

* ``deformation`` -- :meth:`WingtipGenerator.generate`: the named parameters → the 7 parameters
  of every group → pilot-point targets → the cached linear solve → the lattice applied to every
  vertex (what an optimizer pays per design);
* ``solve`` -- the cached factorization applied to new targets only;
* ``apply`` -- the lattice applied to every vertex only;
* ``setup`` -- the precomputation (embedding, energy, factorization), once per round.

Run on purpose::

    python -m pytest benchmarks/bench_wingtip.py --benchmark-only -q
"""

from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np
import pytest

from shapeparam.wing.wingtip import WingtipGenerator, wingtip_baseline

PAPER_S = (1.0, 2.0)  # the paper's deformation time, seconds (Python solver, 2009 laptop)
KINDS = [pytest.param(k, id=f"kind={k}-n_points=8500-lattice=4x20x3") for k in ("cwing", "winglet")]


@lru_cache(maxsize=2)
def _generator(kind: str) -> WingtipGenerator:
    return WingtipGenerator(wingtip_baseline(kind), kind).setup()


def _parameter_sets(gen: WingtipGenerator, n: int = 64, seed: int = 0) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    base = gen.parameters()
    out = []
    for _ in range(n):
        p = dict(base)
        p["height"] *= 1.0 + 0.15 * rng.uniform(-1, 1)
        p["radius"] *= 1.0 + 0.15 * rng.uniform(-1, 1)
        p["tip_twist"] += rng.uniform(-3, 3)
        p["tip_taper"] *= 1.0 + 0.2 * rng.uniform(-1, 1)
        out.append(gen.parameters(**p))
    return out


def _info(benchmark, gen: WingtipGenerator) -> None:
    d = gen.describe()
    benchmark.extra_info.update(
        kind=gen.kind,
        n_points=d["n_vertices"],
        lattice=d["lattice_shape"],
        n_control=d["n_control"],
        n_sections=len(d["sections"]),
        n_constraints=d["n_constraints"],
        system_size=d["system_size"],
        paper_s=list(PAPER_S),
    )


@pytest.mark.parametrize("kind", KINDS)
def test_deformation(benchmark, kind):
    gen = _generator(kind)
    sets = itertools.cycle(_parameter_sets(gen))
    gen.generate(**next(sets))  # warm-up
    benchmark.group = "wingtip-deformation"
    _info(benchmark, gen)
    res = benchmark(lambda: gen.generate(**next(sets)))
    assert res.max_residual < 1e-9


@pytest.mark.parametrize("kind", KINDS)
def test_solve(benchmark, kind):
    gen = _generator(kind)
    model = gen.model
    targets = [gen.design.targets(p) for p in _parameter_sets(gen, 16)]
    cycle = itertools.cycle(targets)
    benchmark.group = "wingtip-solve+apply-parts"
    _info(benchmark, gen)
    benchmark(lambda: model.solve(next(cycle)))


@pytest.mark.parametrize("kind", KINDS)
def test_apply(benchmark, kind):
    gen = _generator(kind)
    gen.generate()
    D = gen.model.D
    benchmark.group = "wingtip-solve+apply-parts"
    _info(benchmark, gen)
    benchmark(gen.model.embedding.apply, D)


@pytest.mark.parametrize("kind", KINDS)
def test_setup(benchmark, kind):
    wing = wingtip_baseline(kind)

    def setup():
        return WingtipGenerator(wing, kind).setup()

    benchmark.group = "wingtip-setup"
    gen = benchmark.pedantic(setup, rounds=3, iterations=1, warmup_rounds=0)
    _info(benchmark, gen)

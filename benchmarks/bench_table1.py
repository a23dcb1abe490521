"""Paper Table 1: deformation timings against surface size and lattice size.

Set-up (embedding the surface, the basis rows of the constrained vertices, the energy and the
factorization) is timed separately from one deformation (solve for new targets + apply to every
vertex).  Top of Table 1: 64 lattice points, 20 pilot points, 6K-185K vertices.  Bottom: 6K
vertices, 2 pilot points, 8-216 lattice points.
"""

from __future__ import annotations

import numpy as np
import pytest
from problems import table1_model

#: the paper's numbers (mid-2009 laptop, 3.06 GHz Core2Duo, Python solver), seconds
PAPER_VERTICES = {6_000: 0.07, 48_000: 0.27, 127_000: 0.62, 185_000: 0.87}
PAPER_LATTICE = {2: 0.001, 3: 0.04, 4: 0.06, 5: 0.17, 6: 0.53}

SURFACE_CASES = [
    pytest.param(n, (4, 4, 4), 20, id=f"n_points={n}-lattice=4x4x4-pilots=20")
    for n in PAPER_VERTICES
]
LATTICE_CASES = [
    pytest.param(6_000, (k, k, k), 2, id=f"n_points=6000-lattice={k}x{k}x{k}-pilots=2")
    for k in PAPER_LATTICE
]


def _setup(n, shape, pilots):
    model, targets = table1_model(n, shape, pilots)
    model.prepare()  # factorization for this parameter set
    return model, targets


@pytest.mark.parametrize(("n", "shape", "pilots"), SURFACE_CASES + LATTICE_CASES)
def test_setup(benchmark, n, shape, pilots):
    benchmark.group = "table1-setup"
    benchmark.extra_info.update(n_points=n, lattice=list(shape), n_pilots=pilots)
    benchmark.pedantic(_setup, args=(n, shape, pilots), rounds=3, iterations=1, warmup_rounds=1)


@pytest.mark.parametrize(("n", "shape", "pilots"), SURFACE_CASES + LATTICE_CASES)
def test_deformation(benchmark, n, shape, pilots):
    """One deformation: solve for random new targets and apply to every vertex."""
    model, targets = _setup(n, shape, pilots)
    rng = np.random.default_rng(7)
    keys = list(targets)
    sets = [{k: targets[k] + rng.uniform(-0.01, 0.01, size=3) for k in keys} for _ in range(8)]
    it = iter(range(10**9))

    def deform():
        res = model.solve(sets[next(it) % len(sets)])
        return res

    benchmark.group = "table1-deformation"
    paper = (
        PAPER_VERTICES.get(n)
        if shape == (4, 4, 4) and pilots == 20
        else PAPER_LATTICE.get(shape[0])
    )
    benchmark.extra_info.update(n_points=n, lattice=list(shape), n_pilots=pilots, paper_s=paper)
    res = benchmark(deform)
    assert res.max_residual < 1e-10


@pytest.mark.parametrize(("n", "shape", "pilots"), SURFACE_CASES + LATTICE_CASES)
def test_solve_only(benchmark, n, shape, pilots):
    """The linear solve alone (the cached factorization applied to new targets)."""
    model, targets = _setup(n, shape, pilots)
    sys = model._build_system()
    r = np.random.default_rng(3).normal(size=sys.J.shape[0]) * 1e-3
    benchmark.group = "table1-solve"
    benchmark.extra_info.update(n_points=n, lattice=list(shape), n_pilots=pilots)
    benchmark(sys.fac.solve, r)


@pytest.mark.parametrize(("n", "shape", "pilots"), SURFACE_CASES + LATTICE_CASES)
def test_first_deformation_with_setup(benchmark, n, shape, pilots):
    """The first deformation *including* set-up (model, embedding, energy, factorization,
    solve, apply): what a one-shot user waits for, the fair number against the paper's."""

    def first():
        model, targets = table1_model(n, shape, pilots)
        return model.solve({k: v + 0.005 for k, v in targets.items()})

    benchmark.group = "table1-first-deformation"
    paper = (
        PAPER_VERTICES.get(n)
        if shape == (4, 4, 4) and pilots == 20
        else PAPER_LATTICE.get(shape[0])
    )
    benchmark.extra_info.update(n_points=n, lattice=list(shape), n_pilots=pilots, paper_s=paper)
    res = benchmark.pedantic(first, rounds=3, iterations=1, warmup_rounds=1)
    assert res.max_residual < 1e-10

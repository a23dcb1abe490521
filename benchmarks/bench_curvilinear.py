"""Embedding points in a curvilinear (swept) lattice by Newton inversion, against a box lattice.

Group ``curvilinear-embed``: 185K points into a swept, tapered, twisted 10x4x2 block
(cubic x cubic x linear B-spline) — the Newton inversion with its KD-tree start — and, as the
reference in the same run, the same points into the 10x4x2 box lattice (an affine map, no
inversion).  ``extra_info`` records the worst residual relative to the block size.  Compare as a
ratio within one run::

    OPENBLAS_NUM_THREADS=1 python -m pytest benchmarks/bench_curvilinear.py --benchmark-only -q
"""

from __future__ import annotations

import numpy as np
import pytest

from shapeparam.lattice.curvilinear import CurvilinearLattice
from shapeparam.lattice.lattice import Lattice

N_POINTS = 185_000


def swept_block(shape=(10, 4, 2)):
    i, j, k = np.meshgrid(*[np.linspace(0, 1, n) for n in shape], indexing="ij")
    span, chord = 8.0 * i, 1.0 - 0.5 * i
    x, z = chord * (1.2 * j - 0.1), (k - 0.5) * 0.3 * chord
    a = 0.15 * i
    xr, zr = x * np.cos(a) + z * np.sin(a), -x * np.sin(a) + z * np.cos(a)
    return np.stack([xr + span * np.tan(0.5), span, zr + 0.05 * span], axis=-1)


@pytest.mark.benchmark(group="curvilinear-embed")
def test_swept_block_newton_embedding(benchmark):
    lat = CurvilinearLattice(swept_block())
    u = np.random.default_rng(0).uniform(0.0, 1.0, (N_POINTS, 3))
    points = lat.evaluate(u)
    lat.embed(points[:100])  # warm-up: builds the KD-tree of the sampled map once
    emb = benchmark.pedantic(lat.embed, args=(points,), rounds=3, iterations=1)
    zero = np.zeros((lat.n_control, 3))
    found = lat.evaluate(lat.to_local(points[:20_000]))
    benchmark.extra_info.update(
        n_points=N_POINTS,
        shape="10x4x2",
        residual_over_size=float(np.abs(found - points[:20_000]).max() / lat.size),
        identity_error=float(np.abs(emb.apply(zero) - points).max()),
    )


@pytest.mark.benchmark(group="curvilinear-embed")
def test_box_lattice_embedding_reference(benchmark):
    box = Lattice((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (10, 4, 2))
    points = np.random.default_rng(0).uniform(0.0, 1.0, (N_POINTS, 3))
    box.embed(points[:100])
    benchmark.pedantic(box.embed, args=(points,), rounds=3, iterations=1)
    benchmark.extra_info.update(n_points=N_POINTS, shape="10x4x2")

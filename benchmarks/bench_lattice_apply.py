"""Applying a lattice deformation to every vertex: blocked tensor-product product vs baselines.

Paper Table 1 sizes: 6K / 48K / 127K / 185K vertices in a 4x4x4 lattice, and 6K vertices in
2^3 ... 6^3 lattices.  Each case times, in one run so they can be compared as ratios:

* ``fast``   -- :meth:`LatticeEmbedding.apply` (blocked product, or its sparse fallback);
* ``sparse`` -- ``T0 + W @ D`` with the csr basis;
* ``dense``  -- ``W @ D`` with a dense ``W`` (the bare matrix product the target is set against);
* ``transpose-*`` -- the vector-Jacobian product ``Wᵀ G`` (adjoint), fast vs sparse;
* ``setup``  -- :meth:`Lattice.embed` (local coordinates, per-axis factors, block sort).

Run on purpose::

    python -m pytest benchmarks/bench_lattice_apply.py --benchmark-only -q
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from shapeparam.lattice.lattice import Lattice

SURFACE_SIZES = [6_000, 48_000, 127_000, 185_000]
LATTICE_SIZES = [2, 3, 4, 5, 6]

CASES = [pytest.param(n, (4, 4, 4), id=f"n_points={n}-lattice=4x4x4") for n in SURFACE_SIZES] + [
    pytest.param(6_000, (k, k, k), id=f"n_points=6000-lattice={k}x{k}x{k}")
    for k in LATTICE_SIZES
    if k != 4
]


def surface_points(n: int, seed: int = 0) -> np.ndarray:
    """``n`` seeded points on a wing-like ellipsoid with semi-axes (1, 0.4, 0.15)."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v * np.array([1.0, 0.4, 0.15])


@lru_cache(maxsize=4)
def problem(n: int, shape: tuple[int, ...], convention: str = "clamped"):
    """Points, lattice, embedding, csr basis and a random D, built once per case."""
    pts = surface_points(n)
    lattice = Lattice.around(pts, shape, padding=0.1, convention=convention)
    emb = lattice.embed(pts)
    W = emb.basis.copy()
    emb._basis = None  # the fast path must not lean on the csr basis
    rng = np.random.default_rng(1)
    D = rng.normal(scale=0.01, size=(lattice.n_control, 3))
    G = rng.normal(size=(n, 3))
    return pts, lattice, emb, W, D, G


def info(benchmark, n, shape, emb, **extra):
    benchmark.extra_info.update(
        n_points=n,
        lattice="x".join(map(str, shape)),
        n_control=int(np.prod(shape)),
        strategy=emb.strategy,
        n_blocks=emb.n_blocks,
        **extra,
    )


@pytest.mark.parametrize(("n", "shape"), CASES)
def test_setup(benchmark, n, shape):
    """Embedding the surface: local coordinates, basis factors, block sort."""
    pts = surface_points(n)
    lattice = Lattice.around(pts, shape, padding=0.1)

    def fresh():
        return (pts.copy(),), {}

    benchmark.group = f"setup-{n}-{'x'.join(map(str, shape))}"
    emb = benchmark.pedantic(lattice.embed, setup=fresh, rounds=7, warmup_rounds=1)
    info(benchmark, n, shape, emb)


@pytest.mark.parametrize("method", ["fast", "sparse", "dense"])
@pytest.mark.parametrize(("n", "shape"), CASES)
def test_apply(benchmark, n, shape, method):
    """One deformation applied to every vertex: T = T0 + W D."""
    pts, lattice, emb, W, D, _ = problem(n, tuple(shape))
    if method == "fast":
        fn = emb.apply
    elif method == "sparse":

        def fn(D):
            return pts + W @ D
    else:
        Wd = W.toarray()

        def fn(D):
            return Wd @ D

    expected = pts + W @ D
    out = fn(D)  # warm-up and check
    np.testing.assert_allclose(out if method != "dense" else pts + out, expected, atol=1e-12)
    benchmark.group = f"apply-{n}-{'x'.join(map(str, shape))}"
    info(benchmark, n, shape, emb, method=method, nnz=int(W.nnz))
    benchmark(fn, D)


@pytest.mark.parametrize("method", ["fast", "sparse"])
@pytest.mark.parametrize(("n", "shape"), CASES[: len(SURFACE_SIZES)])
def test_transpose(benchmark, n, shape, method):
    """The adjoint product Wᵀ G (dJ/dT -> dJ/dD)."""
    _, _, emb, W, _, G = problem(n, tuple(shape))
    fn = emb.apply_transpose if method == "fast" else (lambda G: W.T @ G)
    np.testing.assert_allclose(fn(G), W.T @ G, atol=1e-9)
    benchmark.group = f"transpose-{n}-{'x'.join(map(str, shape))}"
    info(benchmark, n, shape, emb, method=method)
    benchmark(fn, G)


@pytest.mark.parametrize("convention", ["clamped", "blender"])
def test_apply_convention(benchmark, convention):
    """185K vertices, 4x4x4: the two boundary conventions cost the same."""
    pts, lattice, emb, W, D, _ = problem(185_000, (4, 4, 4), convention)
    emb.apply(D)
    benchmark.group = "apply-185000-4x4x4-convention"
    info(benchmark, 185_000, (4, 4, 4), emb, convention=convention)
    benchmark(emb.apply, D)

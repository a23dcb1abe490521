"""Volume-constrained deformation of a ~50K-vertex closed body in a 5x5x5 lattice.

A watertight ellipsoid (semi-axes 1, 0.4, 0.15) of ~50K vertices keeps its enclosed volume
exactly while its nose is pulled forward and up, its tail pinned and a point on top raised
(elastic energy).  The volume reads every vertex, so each Newton–KKT iteration evaluates the
volume, its gradient and its Hessian over all faces and projects the Hessian on the lattice.

* ``test_setup``: embedding, basis rows, energy matrix (excluded from the deformations).
* ``test_deformation_from_rest``: one nonlinear solve from the baseline (a fresh model per round,
  built in untimed set-up), then applying it to every vertex; iterations in ``extra_info``.
* ``test_design_step``: a new target set from the previous solution (warm start), as in an
  optimization loop.
* ``test_sensitivities``: the exact implicit-function ``dT/dX`` after a solve.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import shapeparam as sp
from shapeparam.constraints.volume import EnclosedVolume

COUNT = (113, 224)  # uv-sphere resolution: 50,178 vertices, 100,352 faces
LATTICE = (5, 5, 5)


def body() -> sp.Geometry:
    m = trimesh.creation.uv_sphere(count=list(COUNT))
    return sp.Geometry(
        m.vertices * np.array([1.0, 0.4, 0.15]), faces=m.faces, name=f"ellipsoid-{len(m.vertices)}"
    )


GEOMETRY = body()


def build() -> tuple[sp.ShapeModel, dict]:
    g = GEOMETRY
    model = sp.ShapeModel(g, sp.Lattice.around(g, shape=LATTICE), energy="elastic")
    model.add(EnclosedVolume.of(g), name="volume")
    nose = model.add(sp.PilotPoint(g.nearest((1, 0, 0))), name="nose")
    model.add(sp.PilotPoint(g.nearest((-1, 0, 0))), name="tail")
    top = model.add(sp.PilotPoint(g.nearest((0, 0, 0.15)), components="z"), name="top")
    model._build_system()  # basis rows of the vertices read
    _ = model.K
    return model, {nose: [1.4, 0.0, 0.1], top: 0.3}


def info(benchmark, res, model) -> None:
    v0 = GEOMETRY.to_trimesh().volume
    benchmark.extra_info.update(
        n_points=GEOMETRY.n_points,
        n_faces=len(GEOMETRY.faces),
        lattice=list(LATTICE),
        iterations=res.iterations,
        history=[float(h) for h in res.history],
        volume_relative_error=float(abs(res.values["volume"][0] - v0) / v0),
        max_residual=res.max_residual,
    )


def test_setup(benchmark):
    benchmark.group = "nonlinear-setup"
    benchmark.extra_info.update(n_points=GEOMETRY.n_points, lattice=list(LATTICE))
    benchmark.pedantic(build, rounds=3, iterations=1, warmup_rounds=1)


def test_deformation_from_rest(benchmark):
    """One volume-constrained solve from the baseline plus applying it to all vertices."""
    benchmark.group = "nonlinear-deformation"
    built = {}

    def setup():
        model, targets = build()
        built["model"] = model
        return (model, targets), {}

    def deform(model, targets):
        return model.solve(targets)

    res = benchmark.pedantic(deform, setup=setup, rounds=3, iterations=1)
    info(benchmark, res, built["model"])
    assert res.converged and res.max_residual < 1e-12
    assert benchmark.extra_info["volume_relative_error"] < 1e-10


def test_design_step(benchmark):
    """New targets from the previous solution (what an optimizer's line search does)."""
    model, targets = build()
    model.solve(targets)
    nose, top = list(targets)
    rng = np.random.default_rng(3)
    sets = [
        {
            nose: np.array(targets[nose]) + rng.uniform(-0.03, 0.03, 3),
            top: targets[top] + rng.uniform(-0.02, 0.02),
        }
        for _ in range(6)
    ]
    it = iter(range(10**9))
    benchmark.group = "nonlinear-design-step"
    res = benchmark.pedantic(
        lambda: model.solve(sets[next(it) % len(sets)]), rounds=6, iterations=1
    )
    info(benchmark, res, model)
    assert res.max_residual < 1e-12


@pytest.mark.parametrize("what", ["gain", "vjp"])
def test_sensitivities(benchmark, what):
    """Exact dD/dX at a converged solution (KKT with the Lagrangian curvature), and a vjp."""
    model, targets = build()
    res = model.solve(targets)
    G = np.random.default_rng(0).normal(size=model.points.shape)

    def run():
        model._gain = None  # recompute at the same solution
        return model.gain() if what == "gain" else model.vjp(G)

    benchmark.group = "nonlinear-sensitivities"
    benchmark.pedantic(run, rounds=3, iterations=1)
    info(benchmark, res, model)

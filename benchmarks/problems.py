"""Problem generators shared by the benchmarks: seeded, made in code, no downloads."""

from __future__ import annotations

import numpy as np

import shapeparam as sp


def ellipsoid_surface(n_points: int, seed: int = 0) -> sp.Geometry:
    """``n_points`` vertices spread over an ellipsoid with semi-axes (1, 0.4, 0.15).

    Only vertex positions matter for the lattice solve and apply, so a seeded point sample on a
    wing-like ellipsoid stands in for a triangulation of that size.
    """
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n_points, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return sp.Geometry(v * np.array([1.0, 0.4, 0.15]), name=f"ellipsoid-{n_points}")


def table1_model(
    n_points: int,
    lattice_shape: tuple[int, int, int],
    n_pilots: int,
    energy: str = "elastic",
    seed: int = 0,
) -> tuple[sp.ShapeModel, dict]:
    """The paper's Table 1 set-up: a surface in a lattice with ``n_pilots`` pilot points.

    Returns the model and a random target set (each pilot point moved by up to 2 % of the
    span), so a deformation is ``model.solve(targets)``.
    """
    geo = ellipsoid_surface(n_points, seed)
    model = sp.ShapeModel(
        geo, sp.Lattice.around(geo, shape=lattice_shape, padding=0.1), energy=energy
    )
    rng = np.random.default_rng(seed + 1)
    verts = rng.choice(n_points, size=n_pilots, replace=False)
    targets = {}
    for v in verts:
        p = model.add(sp.PilotPoint(int(v)))
        targets[p] = geo.points[v] + rng.uniform(-0.02, 0.02, size=3)
    return model, targets

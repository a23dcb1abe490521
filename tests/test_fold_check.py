"""The compiled fold test equals the direct definition (unit directions, cosine below zero)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from shapeparam.core.orientation import FoldCheck
from shapeparam.geometry import Geometry


def reference_folded(check: FoldCheck, points: np.ndarray) -> np.ndarray:
    """The definition of :mod:`shapeparam.core.orientation`, with normalized directions."""
    p = points[check.elements]
    if check.elements.shape[1] == 3:
        v = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    else:
        v = p[:, 1] - p[:, 0]
    n = np.linalg.norm(v, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = v / n[:, None]
        cos = np.einsum("ij,ij->i", u[check.pairs[:, 0]], u[check.pairs[:, 1]])
    return np.unique(check.pairs[~(cos >= 0.0)].ravel())


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), scale=st.floats(0.0, 2.0), closed=st.booleans())
def test_polyline_folds_match_definition(seed, scale, closed):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2 * np.pi, 40, endpoint=not closed)
    base = np.c_[np.cos(t), 0.3 * np.sin(t)]
    check = FoldCheck.of(Geometry(base, closed=closed))
    moved = base + scale * rng.normal(size=base.shape)
    moved[rng.integers(0, 40)] = moved[rng.integers(0, 40)]  # a collapsed segment now and then
    np.testing.assert_array_equal(check.folded(moved), reference_folded(check, moved))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), scale=st.floats(0.0, 1.0))
def test_triangle_folds_match_definition(seed, scale):
    import trimesh

    rng = np.random.default_rng(seed)
    mesh = trimesh.creation.icosphere(subdivisions=2)
    check = FoldCheck.of(Geometry(mesh.vertices, faces=mesh.faces))
    moved = mesh.vertices + scale * rng.normal(size=mesh.vertices.shape)
    np.testing.assert_array_equal(check.folded(moved), reference_folded(check, moved))


def test_a_nan_coordinate_folds_its_neighbours():
    base = np.c_[np.linspace(0, 1, 6), np.zeros(6)]
    check = FoldCheck.of(Geometry(base))
    moved = base.copy()
    moved[3, 1] = np.nan
    assert check.folded(moved).tolist() == [1, 2, 3, 4]


def test_a_3d_point_cloud_has_nothing_to_fold():
    pts = np.random.default_rng(0).normal(size=(50, 3))
    check = FoldCheck.of(Geometry(pts))
    assert check.pairs.shape == (0, 2)
    assert check.folded(pts[::-1]).size == 0

"""The inside test of a lattice box on every face, edge and corner, and in its tolerance band.

Points exactly on the box, or outside it by less than the tolerance, are inside: they embed, and
their basis rows are the same whether or not some other point of the same call is outside (the
per-point test only runs when one is).  Points beyond the band are outside: named by
``outside="error"``, unmoved by ``outside="ignore"``.  2D and 3D, both conventions, every policy.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from shapeparam.errors import EmbeddingError
from shapeparam.lattice.lattice import Lattice

BOXES = {
    2: {"origin": [-0.3, 0.2], "lengths": [1.7, 0.4], "shape": (5, 4)},
    3: {"origin": [-0.3, 0.2, 1.1], "lengths": [1.7, 0.4, 0.9], "shape": (4, 3, 5)},
}
POLICIES = [
    ("clamped", "error"),
    ("clamped", "ignore"),
    ("blender", "error"),
    ("blender", "ignore"),
    ("blender", "extrapolate"),
]


def boundary_locals(dim: int) -> np.ndarray:
    """Local coordinates of every face centre, edge midpoint and corner of the unit box (each
    axis in {0, 0.5, 1}, at least one at 0 or 1), ``(3^d - 1, d)``."""
    grid = np.array(list(itertools.product([0.0, 0.5, 1.0], repeat=dim)))
    return grid[(grid != 0.5).any(axis=1)]


def world(lat: Lattice, u: np.ndarray, box: dict) -> np.ndarray:
    return np.asarray(box["origin"]) + u * np.asarray(box["lengths"])


def nudged(u: np.ndarray, amount: np.ndarray) -> np.ndarray:
    """Move every coordinate at 0 or 1 outwards by ``amount`` (per axis, local units)."""
    out = u.copy()
    out = np.where(u == 0.0, -amount, out)
    return np.where(u == 1.0, 1.0 + amount, out)


def lattice(dim, convention, outside):
    box = BOXES[dim]
    return Lattice(
        box["origin"], box["lengths"], box["shape"], convention=convention, outside=outside
    ), box


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize(("convention", "outside"), POLICIES)
@pytest.mark.parametrize("band", [0.0, 0.5], ids=["on-the-box", "inside-the-band"])
def test_box_and_band_points_are_inside_with_an_outside_point_present(
    dim, convention, outside, band
):
    lat, box = lattice(dim, convention, outside)
    u = nudged(boundary_locals(dim), band * lat._tol)
    pts = world(lat, u, box)
    far = world(lat, np.full((1, dim), 1.5), box)
    alone = lat.basis(pts).toarray()  # every point inside: the all-inside shortcut
    assert np.allclose(alone.sum(axis=1), 1.0)  # partition of unity: every point is moved
    if outside == "error":
        with pytest.raises(EmbeddingError, match=rf"point {len(pts)} at .* 1 of {len(pts) + 1} "):
            lat.basis(np.vstack([pts, far]))
        return
    both = lat.basis(np.vstack([pts, far])).toarray()  # the per-point test runs
    np.testing.assert_array_equal(both[: len(pts)], alone)
    D = np.random.default_rng(dim).normal(size=(lat.n_control, dim))
    moved = lat.embed(np.vstack([pts, far])).apply(D)
    np.testing.assert_allclose(moved[: len(pts)], pts + alone @ D, atol=1e-13)
    if outside == "ignore":
        assert (both[-1] == 0).all()
        np.testing.assert_array_equal(moved[-1], far[0])


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize(("convention", "outside"), [p for p in POLICIES if p[1] != "extrapolate"])
def test_points_just_beyond_the_band_are_outside(dim, convention, outside):
    lat, box = lattice(dim, convention, outside)
    u = nudged(boundary_locals(dim), 4.0 * lat._tol)
    for k in range(len(u)):  # each face, edge and corner on its own
        p = world(lat, u[k : k + 1], box)
        if outside == "error":
            with pytest.raises(EmbeddingError, match="point 0 at"):
                lat.basis(p)
        else:
            assert (lat.basis(p).toarray() == 0).all()
            np.testing.assert_array_equal(lat.embed(p).apply(np.ones((lat.n_control, dim))), p)


@pytest.mark.parametrize("dim", [2, 3])
def test_each_lower_and_upper_face_alone(dim):
    """One face point at a time next to an outside point (catches a one-sided comparison)."""
    lat, box = lattice(dim, "clamped", "ignore")
    far = world(lat, np.full((1, dim), -0.5), box)
    for a in range(dim):
        for side in (0.0, 1.0):
            u = np.full((1, dim), 0.5)
            u[0, a] = side
            p = world(lat, u, box)
            row = lat.basis(np.vstack([p, far])).toarray()[0]
            assert row.sum() == pytest.approx(1.0, abs=1e-14), (a, side)

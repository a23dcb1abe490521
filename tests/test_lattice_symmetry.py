"""Symmetry planes: pyGeo's mirrored FFD blocks, shared plane controls, symmetric deformation."""

from __future__ import annotations

import numpy as np
import pytest

from shapeparam.errors import InputError
from shapeparam.lattice.curvilinear import CurvilinearLattice
from shapeparam.lattice.multiblock import MultiBlockLattice
from shapeparam.lattice.symmetry import (
    mirror_lattice,
    mirror_lattices,
    symmetric_pairs,
    symmetrize,
)

S = np.array([1.0, -1.0, 1.0])  # reflection in the y = 0 plane


def half_wing(shape=(4, 5, 2)):
    """A swept, tapered half-wing block in y >= 0, its root face (j = 0) on y = 0 up to 1e-10."""
    i, j, k = np.meshgrid(*[np.linspace(0, 1, n) for n in shape], indexing="ij")
    span, chord = 3.0 * j, 1.0 - 0.4 * j
    x = chord * (1.1 * i - 0.05) + 0.6 * span
    z = (k - 0.5) * 0.25 * chord + 0.1 * span
    y = span + np.where(j == 0, 1e-10, 0.0)
    return CurvilinearLattice(np.stack([x, y, z], axis=-1), degree=[3, 2, 1], outside="ignore")


def inside_points(lat, n=40, seed=0):
    return lat.evaluate(np.random.default_rng(seed).uniform(0.02, 0.98, (n, 3)))


def test_the_mirror_is_the_reflection_with_the_first_index_reversed():
    lat = half_wing()
    m = mirror_lattice(lat, "y")
    G, M = lat.control_grid, m.control_grid
    on_plane = np.abs(G[..., 1]) <= 1e-8
    expected = G * S
    expected[on_plane, 1] = 0.0
    assert np.array_equal(M, expected[::-1])
    assert m.degrees == lat.degrees and m.outside == "ignore"
    # the mirrored map is the reflection of the original: X_m(1 - u, v, w) = S X(u, v, w)
    u = np.random.default_rng(1).uniform(0, 1, (30, 3))
    v = u.copy()
    v[:, 0] = 1 - v[:, 0]
    assert np.abs(m.evaluate(v) - lat.evaluate(u) * S).max() <= 1e-9  # plane nudged by 1e-10


def test_mirrored_blocks_share_the_plane_controls():
    lat = half_wing()
    blocks = mirror_lattices([lat], "y")
    assert len(blocks) == 2
    mb = MultiBlockLattice(blocks)
    n, face = lat.n_control, 4 * 2  # the j = 0 face: 4 x 2 controls
    assert mb.n_control == 2 * n - face
    a, b = symmetric_pairs(mb, "y")
    assert a.size == n - face
    P = mb.control_points
    assert np.all(P[a, 1] > 0) and np.allclose(P[b], P[a] * S, atol=1e-12)
    a2, b2 = symmetric_pairs(mb, "y", on_plane=True)
    assert a2.size == n and np.count_nonzero(a2 == b2) == face


def test_a_symmetric_displacement_deforms_symmetrically():
    mb = MultiBlockLattice(mirror_lattices([half_wing()], "y"))
    D = symmetrize(mb, 0.05 * np.random.default_rng(2).standard_normal((mb.n_control, 3)), "y")
    x = inside_points(mb.blocks[0])
    right, left = mb.deform(x, D), mb.deform(x * S, D)
    assert np.abs(left - right * S).max() <= 1e-12
    # points on the plane stay on it; the half wings stay joined there
    root = mb.blocks[0].evaluate(np.c_[np.linspace(0.05, 0.95, 9), np.zeros(9), np.full(9, 0.5)])
    root[:, 1] = 0.0
    assert np.abs(mb.deform(root, D)[:, 1]).max() <= 1e-12
    assert np.abs(mb.deform(root, D) - root).max() > 1e-3


def test_symmetry_errors_are_named():
    lat = half_wing()
    with pytest.raises(InputError, match="symmetry `plane` must be one of"):
        mirror_lattice(lat, "w")
    # a block alone is not symmetric: its controls have no mirror images
    with pytest.raises(InputError, match=r"control \d+ at .* has 0 mirror images"):
        symmetric_pairs(lat, "y")
    with pytest.raises(InputError, match="needs a CurvilinearLattice"):
        mirror_lattice(MultiBlockLattice([lat]), "y")

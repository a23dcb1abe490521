"""Nested (child) lattices: the parent carries the child, exact sensitivities through both."""

from __future__ import annotations

import numpy as np
import pytest

import shapeparam as sp
from shapeparam.errors import InputError
from shapeparam.lattice.curvilinear import CurvilinearLattice, box_grid
from shapeparam.lattice.lattice import Lattice
from shapeparam.lattice.nested import NestedLattice


def fig1b():
    foil = sp.airfoil.naca4("0012", n=121)
    parent = Lattice.around(foil, shape=(6, 4), padding=0.15)
    child = Lattice((-0.05, -0.08), (0.25, 0.16), (5, 4), outside="ignore")
    return foil, parent, child


def test_rows_are_the_parent_outside_and_child_times_carry_inside():
    foil, parent, child = fig1b()
    nested = NestedLattice(parent, [child], fix_boundary=False)
    W = nested.basis(foil.points).toarray()
    Wp, Wc = parent.basis(foil.points).toarray(), child.basis(foil.points).toarray()
    C = parent.basis(child.control_points).toarray()
    inside = Wc.sum(axis=1) > 0
    assert 0 < inside.sum() < foil.n_points
    ref = np.hstack([np.where(inside[:, None], Wc @ C, Wp), Wc])
    assert np.allclose(W, ref, atol=1e-15)
    assert np.array_equal(nested.carried(0).toarray(), C)


def test_an_affine_parent_motion_carries_the_child_exactly():
    foil, parent, child = fig1b()
    nested = NestedLattice(parent, [child])
    A = np.array([[1.02, 0.05], [-0.03, 0.97]])
    b = np.array([0.1, -0.02])
    Dp = parent.control_points @ (A - np.eye(2)).T + b
    D = np.vstack([Dp, np.zeros((nested.n_control - parent.n_control, 2))])
    moved = nested.deform(foil.points, D)
    assert np.allclose(moved, foil.points @ A.T + b, atol=1e-13)


def test_child_detail_stays_inside_the_child_and_vanishes_on_its_boundary():
    foil, parent, child = fig1b()
    nested = NestedLattice(parent, [child])
    own = nested.own_controls(0)
    assert own.size == 3 * 2 and nested.n_control == parent.n_control + 6  # 5x4 interior
    D = np.zeros((nested.n_control, 2))
    D[parent.n_control + 2] = [0.0, 0.02]
    # on the child's boundary its own detail is zero: boundary points do not move
    edge = child.origin + np.array([[0.0, 0.3], [1.0, 0.7], [0.4, 0.0], [0.6, 1.0]]) * child.lengths
    assert np.abs(nested.deform(edge, D) - edge).max() < 1e-15
    moved = nested.deform(foil.points, D)
    outside = child.basis(foil.points).sum(axis=1) == 0
    assert np.array_equal(moved[outside], foil.points[outside])
    assert np.abs(moved - foil.points).max() > 1e-3


def test_a_model_on_nested_lattices_has_exact_sensitivities_through_both_levels():
    foil, parent, child = fig1b()
    model = sp.ShapeModel(foil, deformer=NestedLattice(parent, [child]), energy="elastic")
    K = model.energy.matrix(model.deformer)
    assert K.shape == (2 * model.deformer.n_control,) * 2
    le = model.add(sp.PilotPoint(foil.nearest((0.0, 0.0))), name="le")
    up = model.add(sp.PilotPoint(foil.nearest((0.04, 0.03)), components="y"), name="up")
    mid = model.add(sp.PilotPoint(foil.nearest((0.5, 0.06)), components="y"), name="mid")
    model.add(sp.PilotPoint(foil.nearest((1.0, 0.0))), name="te")
    res = model.solve({up: foil.points[foil.nearest((0.04, 0.03)), 1] + 0.01, mid: 0.08})
    assert res.max_residual < 1e-12 and res.energy > 1e-8  # no free (zero-energy) detail
    S = model.sensitivities()
    assert model.labels()[:4] == ["le.x", "le.y", "up.y", "mid.y"]
    x0 = np.concatenate([np.atleast_1d(v) for v in model.values().values()])
    h = 1e-6
    for j in range(4):  # le (inside the child), up (inside), mid (parent only)
        x = x0.copy()
        x[j] += h
        bumped = model.solve({le: x[0:2], up: x[2], mid: x[3]}).points
        fd = (bumped - res.points).ravel() / h
        assert np.allclose(fd, S[:, j], atol=1e-6), model.labels()[j]
    # the vector-Jacobian product agrees with the matrix
    G = np.random.default_rng(0).normal(size=foil.points.shape)
    assert np.allclose(model.vjp(G), S.T @ G.ravel(), atol=1e-10)


def test_curvilinear_children_and_parents_nest():
    grid = box_grid((0, 0, 0), (2, 1, 1), (5, 3, 3))
    grid[..., 2] += 0.2 * grid[..., 0]  # dihedral
    parent = CurvilinearLattice(grid)
    child = CurvilinearLattice(
        box_grid((0.2, 0.2, 0.3), (0.5, 0.5, 0.5), (4, 4, 4)), outside="ignore"
    )
    nested = NestedLattice(parent, [child])
    pts = parent.evaluate(np.random.default_rng(1).uniform(0.05, 0.95, (200, 3)))
    Dp = np.tile([0.0, 0.0, 0.1], (parent.n_control, 1))
    D = np.vstack([Dp, np.zeros((nested.n_control - parent.n_control, 3))])
    assert np.allclose(nested.deform(pts, D), pts + [0, 0, 0.1], atol=1e-12)


def test_bad_nestings_are_named():
    _, parent, _ = fig1b()
    with pytest.raises(InputError, match="outside='ignore'"):
        NestedLattice(parent, [Lattice((0, 0), (0.1, 0.1), (3, 3))])
    far = Lattice((5.0, 5.0), (1, 1), (3, 3), outside="ignore")
    with pytest.raises(InputError, match="child 0's control points must lie inside"):
        NestedLattice(parent, [far])
    with pytest.raises(InputError, match="at least one child"):
        NestedLattice(parent, [])

"""Rigid section groups: exact jacobians, exact rigid motions through the solver."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.core.design import Design
from shapeparam.errors import InputError
from shapeparam.wing.baseline import straight_wing
from shapeparam.wing.section_group import (
    SectionGroup,
    add_section_group,
    rotation,
    rotation_derivatives,
)
from shapeparam.wing.sections import station_section

WING = straight_wing(n_span=9, n_chord=16, semispan=2.0)
PAD = np.array([0.1, 0.05, 0.1])

angles = st.floats(-1.2, 1.2)
params = st.tuples(
    st.floats(-0.5, 0.5),
    st.floats(-0.5, 0.5),
    st.floats(-0.5, 0.5),
    angles,
    angles,
    angles,
    st.floats(0.6, 1.5),
)


def _model(shape=(4, 6, 3), energy="laplacian"):
    lo, hi = WING.bounds
    return sp.ShapeModel(WING, sp.Lattice(lo - PAD, hi - lo + 2 * PAD, shape), energy=energy)


def _elementary(axis: int, a: float) -> np.ndarray:
    """Independent reference: Rodrigues' formula about a coordinate axis."""
    k = np.zeros(3)
    k[axis] = 1.0
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * Kx + (1 - np.cos(a)) * Kx @ Kx


@given(angles, angles, angles)
def test_rotation_is_x_y_z_composition_and_orthonormal(rx, ry, rz):
    R = rotation(rx, ry, rz)
    ref = _elementary(0, rx) @ _elementary(1, ry) @ _elementary(2, rz)
    np.testing.assert_allclose(R, ref, atol=1e-14)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0)
    h = 1e-6
    for i, dR in enumerate(rotation_derivatives(rx, ry, rz)):
        a = np.array([rx, ry, rz])
        e = np.zeros(3)
        e[i] = h
        fd = (rotation(*(a + e)) - rotation(*(a - e))) / (2 * h)
        np.testing.assert_allclose(dR, fd, atol=1e-9)


@given(params, st.booleans(), st.floats(0.5, 2.0))
def test_group_jacobian_matches_finite_differences(q, thick, tau):
    sec = station_section(WING, 4)
    g = SectionGroup.from_section(sec, WING.points, thickness=thick)
    x = np.array(q + ((tau,) if thick else ()))
    J = g.jacobian(x)
    assert J.shape == (3 * g.vertices.size, x.size)
    h = 1e-6
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        fd = (g.evaluate(x + e) - g.evaluate(x - e)) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, atol=1e-8)


@given(params)
def test_group_transform_is_a_similarity_about_the_pivot(q):
    sec = station_section(WING, 3)
    g = SectionGroup.from_section(sec, WING.points)
    x = np.array(q)
    X = g.positions(x)
    P = g.rest
    # distances scale by s, the pivot moves by t
    dP = np.linalg.norm(P[:, None] - P[None], axis=-1)
    dX = np.linalg.norm(X[:, None] - X[None], axis=-1)
    np.testing.assert_allclose(dX, x[6] * dP, atol=1e-12)
    np.testing.assert_allclose(g.apply(x, g.pivot[None]), [g.pivot + x[:3]], atol=1e-14)
    np.testing.assert_allclose(g.inverse(x, X), P, atol=1e-12)
    np.testing.assert_allclose(g.positions(g.initial()), P, atol=0)


def test_quarter_chord_pivot_and_twist_about_it():
    sec = station_section(WING, 2)
    g = SectionGroup.from_section(sec, WING.points)
    np.testing.assert_allclose(g.pivot, [0.25, WING.points[sec.le_vertex, 1], 0.0])
    x = g.initial()
    x[g.index("ry")] = np.radians(5.0)  # nose up
    X = g.apply(x, WING.points[[sec.le_vertex, sec.te_vertex]])
    assert X[0, 2] > 0 > X[1, 2]
    chord = X[1] - X[0]
    assert np.degrees(np.arctan2(-chord[2], chord[0])) == pytest.approx(5.0)


@cache
def _three_groups() -> tuple[Design, list[SectionGroup]]:
    model = _model()
    design = Design(model)
    groups = [add_section_group(design, station_section(WING, k)) for k in (0, 4, 8)]
    return design, groups


@given(st.lists(params, min_size=3, max_size=3))
def test_rigid_sections_are_matched_exactly_by_the_solver(qs):
    design, groups = _three_groups()
    values = {name: v for g, q in zip(groups, qs) for name, v in zip(g.inputs, q)}
    res = design.solve(values)
    for g, q in zip(groups, qs):
        np.testing.assert_allclose(res.points[g.vertices], g.positions(np.array(q)), atol=1e-9)
    assert res.max_residual < 1e-9


@cache
def _all_pinned(energy: str) -> tuple[Design, list[SectionGroup]]:
    model = _model(energy=energy)
    design = Design(model)
    pivot = np.array([0.25, 1.0, 0.0])
    groups = []
    for k in range(len(WING.sections)):
        loop = WING.sections[f"station-{k}"]
        g = SectionGroup(f"s{k}", loop, WING.points[loop], pivot)
        model.add(g.parameter())
        design.add(g)
        groups.append(g)
    return design, groups


@pytest.mark.parametrize("energy", ["laplacian", "elastic", "least-squares"])
@given(q=params)
def test_a_global_rigid_motion_of_all_sections_moves_the_whole_surface_rigidly(energy, q):
    """All vertices of all stations pinned, one rigid motion + scale (same pivot) for all."""
    design, groups = _all_pinned(energy)
    res = design.solve({n: v for g in groups for n, v in zip(g.inputs, q)})
    np.testing.assert_allclose(res.points, groups[0].apply(np.array(q), WING.points), atol=1e-9)


def test_sensitivities_to_the_seven_parameters_equal_finite_differences():
    model = _model()
    design = Design(model)
    groups = [add_section_group(design, station_section(WING, k)) for k in (0, 4, 8)]
    tip = groups[-1]
    x0 = {n: v for n, v in zip(tip.inputs, (0.1, -0.1, 0.2, 0.3, -0.2, 0.1, 0.9))}
    design.solve(x0)
    S = design.sensitivities(list(tip.inputs))
    h = 1e-6
    for i, name in enumerate(tip.inputs):
        xp, xm = dict(x0), dict(x0)
        xp[name] += h
        xm[name] -= h
        fd = (design.solve(xp).points - design.solve(xm).points).reshape(-1) / (2 * h)
        np.testing.assert_allclose(S[:, i], fd, atol=1e-7)


def test_group_validation():
    with pytest.raises(InputError, match="repeated vertex"):
        SectionGroup("g", [1, 1], [[0, 0, 0], [1, 0, 0]], [0, 0, 0])
    with pytest.raises(InputError, match="2 vertices but 1"):
        SectionGroup("g", [1, 2], [[0, 0, 0]], [0, 0, 0])
    g = SectionGroup("g", [1, 2], [[0, 0, 0], [1, 0, 0]], [0, 0, 0])
    with pytest.raises(InputError, match="no input 'twist'"):
        g.index("twist")
    with pytest.raises(InputError, match="takes 7 inputs"):
        g.positions(np.zeros(3))

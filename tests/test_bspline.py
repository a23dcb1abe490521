"""1D lattice bases: clamped B-splines vs an independent recursion, Blender vs its C loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.interpolate import BSpline

from shapeparam.errors import InputError
from shapeparam.lattice.bspline import (
    blender_basis,
    blender_weights,
    clamped_basis,
    clamped_degree,
    clamped_knots,
    greville,
    uniform_positions,
)


def dense(values, first, n_ctrl):
    """(m, n_ctrl) matrix of a windowed basis."""
    m, w = values.shape
    out = np.zeros((m, n_ctrl))
    for j in range(m):
        out[j, first[j] : first[j] + w] = values[j]
    return out


# ---------------------------------------------------------------- independent references
def naive_cox_de_boor(i, p, u, knots):
    """Textbook recursion N_{i,p}(u) with 0/0 = 0; u = 1 belongs to the last non-empty span."""
    if p == 0:
        last = knots[-1]
        if u == last:
            # the last non-empty span [t_k, t_{k+1}) is closed at the end of the domain
            k = max(j for j in range(len(knots) - 1) if knots[j] < knots[j + 1])
            return 1.0 if i == k else 0.0
        return 1.0 if knots[i] <= u < knots[i + 1] else 0.0
    out = 0.0
    den = knots[i + p] - knots[i]
    if den > 0:
        out += (u - knots[i]) / den * naive_cox_de_boor(i, p - 1, u, knots)
    den = knots[i + p + 1] - knots[i + 1]
    if den > 0:
        out += (knots[i + p + 1] - u) / den * naive_cox_de_boor(i + 1, p - 1, u, knots)
    return out


def blender_loop(u, n):
    """Blender's calc_latt_deform along one axis, written as its C loop (scalar)."""
    row = [0.0] * n
    if n > 1:
        s = u * (n - 1)
        ui = math.floor(s)
        t = s - ui
        tu = [
            -(t**3) / 6 + t**2 / 2 - t / 2 + 1 / 6,
            t**3 / 2 - t**2 + 2 / 3,
            -(t**3) / 2 + t**2 / 2 + t / 2 + 1 / 6,
            t**3 / 6,
        ]
    else:
        ui, tu = 0, [0.0, 1.0, 0.0, 0.0]
    for uu in range(ui - 1, ui + 3):
        w = tu[uu - ui + 1]
        idx = 0 if uu <= 0 else (uu if uu < n else n - 1)
        row[idx] += w
    return row


def sample_parameters(n_ctrl, rng, m=40):
    """Random parameters plus the knots, 0 and 1."""
    return np.unique(np.concatenate([rng.random(m), clamped_knots(n_ctrl), [0.0, 1.0]]))


# ---------------------------------------------------------------- clamped
@pytest.mark.parametrize("n_ctrl", range(1, 10))
def test_clamped_matches_naive_recursion(n_ctrl):
    rng = np.random.default_rng(n_ctrl)
    u = sample_parameters(n_ctrl, rng)
    values, first = clamped_basis(u, n_ctrl)
    p, knots = clamped_degree(n_ctrl), clamped_knots(n_ctrl)
    expected = np.array([[naive_cox_de_boor(i, p, x, knots) for i in range(n_ctrl)] for x in u])
    np.testing.assert_allclose(dense(values, first, n_ctrl), expected, rtol=0, atol=1e-14)


@pytest.mark.parametrize("n_ctrl", range(2, 10))
def test_clamped_matches_scipy_design_matrix(n_ctrl):
    u = sample_parameters(n_ctrl, np.random.default_rng(100 + n_ctrl))
    p, knots = clamped_degree(n_ctrl), clamped_knots(n_ctrl)
    expected = BSpline.design_matrix(u, knots, p).toarray()
    values, first = clamped_basis(u, n_ctrl)
    np.testing.assert_allclose(dense(values, first, n_ctrl), expected, rtol=0, atol=1e-14)


def test_clamped_knot_vector_and_degree():
    np.testing.assert_array_equal(clamped_knots(6), [0, 0, 0, 0, 1 / 3, 2 / 3, 1, 1, 1, 1])
    assert [clamped_degree(n) for n in (1, 2, 3, 4, 5, 9)] == [0, 1, 2, 3, 3, 3]


@given(st.integers(2, 12), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=30))
def test_clamped_partition_of_unity_nonnegative_and_linear_precision(n_ctrl, us):
    u = np.array(us)
    values, first = clamped_basis(u, n_ctrl)
    np.testing.assert_allclose(values.sum(axis=1), 1.0, atol=1e-14)
    assert (values >= -1e-15).all()
    # the Greville abscissae reproduce the identity: sum_i g_i N_i(u) = u
    g = greville(n_ctrl)
    np.testing.assert_allclose(dense(values, first, n_ctrl) @ g, u, atol=1e-14)


@pytest.mark.parametrize("n_ctrl", [2, 3, 4])
def test_clamped_short_axis_is_bernstein(n_ctrl):
    p = n_ctrl - 1
    u = np.linspace(0.0, 1.0, 23)
    values, first = clamped_basis(u, n_ctrl)
    bern = np.array(
        [[math.comb(p, i) * x**i * (1 - x) ** (p - i) for i in range(n_ctrl)] for x in u]
    )
    np.testing.assert_allclose(dense(values, first, n_ctrl), bern, atol=1e-15)
    np.testing.assert_allclose(greville(n_ctrl), np.arange(n_ctrl) / p, atol=1e-15)


def test_clamped_endpoints_interpolate_the_end_controls():
    for n_ctrl in range(2, 9):
        values, first = clamped_basis([0.0, 1.0], n_ctrl)
        d = dense(values, first, n_ctrl)
        np.testing.assert_array_equal(d[0], np.eye(n_ctrl)[0])
        np.testing.assert_array_equal(d[1], np.eye(n_ctrl)[-1])


def test_clamped_clips_parameters_outside_the_domain():
    values, first = clamped_basis([-0.5, 1.5], 5)
    ref_values, ref_first = clamped_basis([0.0, 1.0], 5)
    np.testing.assert_array_equal(values, ref_values)
    np.testing.assert_array_equal(first, ref_first)


# ---------------------------------------------------------------- blender
@pytest.mark.parametrize("n_ctrl", [1, 2, 3, 4, 5, 8])
def test_blender_matches_the_c_loop_inside_and_outside(n_ctrl):
    rng = np.random.default_rng(n_ctrl)
    u = np.concatenate(
        [rng.uniform(-1.5, 2.5, 60), np.arange(n_ctrl) / max(n_ctrl - 1, 1), [0.0, 1.0, -7.0, 9.0]]
    )
    values, first = blender_basis(u, n_ctrl)
    expected = np.array([blender_loop(x, n_ctrl) for x in u])
    np.testing.assert_allclose(dense(values, first, n_ctrl), expected, rtol=0, atol=1e-15)


def test_blender_weights_are_the_uniform_cubic_bspline():
    t = np.linspace(0.0, 1.0, 11, endpoint=False)
    w = blender_weights(t)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-15)

    # uniform cubic B-spline: B(x) piecewise cubic on [-2, 2]; weight k sits at x = t + 1 - k
    def b3(x):
        x = abs(x)
        return (4 - 6 * x**2 + 3 * x**3) / 6 if x < 1 else ((2 - x) ** 3 / 6 if x < 2 else 0.0)

    expected = np.array([[b3(ti + 1 - k) for k in range(4)] for ti in t])
    np.testing.assert_allclose(w, expected, atol=1e-15)


@given(st.integers(1, 10), st.lists(st.floats(-3.0, 4.0), min_size=1, max_size=30))
def test_blender_partition_of_unity(n_ctrl, us):
    values, first = blender_basis(np.array(us), n_ctrl)
    np.testing.assert_allclose(values.sum(axis=1), 1.0, atol=1e-14)
    assert values.shape[1] == min(4, n_ctrl)
    assert ((first >= 0) & (first <= n_ctrl - values.shape[1])).all()


def test_uniform_positions():
    np.testing.assert_array_equal(uniform_positions(5), [0, 0.25, 0.5, 0.75, 1])
    np.testing.assert_array_equal(uniform_positions(1), [0.0])


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("fn", [clamped_basis, blender_basis])
def test_bad_input(fn):
    with pytest.raises(InputError, match="n_ctrl"):
        fn([0.5], 0)
    with pytest.raises(InputError, match="n_ctrl"):
        fn([0.5], 2.5)
    with pytest.raises(InputError, match="non-finite parameter at index 1"):
        fn([0.5, np.nan], 4)

"""Per-axis lattice bases: independent references, partition of unity, derivatives by FD."""

from __future__ import annotations

from math import comb

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline

from shapeparam.errors import InputError
from shapeparam.lattice.bases import KINDS, AxisBasis, axis_bases
from shapeparam.lattice.bspline import blender_basis, clamped_basis


def dense(basis: AxisBasis, u, **kw):
    values, first = basis.evaluate(u, **kw)
    out = np.zeros((len(u), basis.n))
    for r, (v, f) in enumerate(zip(values, first)):
        out[r, f : f + v.size] += v
    return out


def pygeo_knots(n, k):
    """pyGeo's ``uniformKnots(N, k)`` (pyBlock.py), written from its definition."""
    knots = np.zeros(n + k)
    knots[-k:] = 1.0
    knots[k - 1 : -k + 1] = np.linspace(0, 1, n - k + 2)
    return knots


@given(n=st.integers(2, 9), p=st.integers(1, 5), seed=st.integers(0, 99))
@settings(max_examples=40, deadline=None)
def test_bspline_axis_matches_scipy_with_pygeo_knots(n, p, seed):
    p = min(p, n - 1)
    u = np.random.default_rng(seed).random(50)
    u[:2] = 0.0, 1.0
    basis = AxisBasis("bspline", n, degree=p)
    knots = pygeo_knots(n, p + 1)
    assert np.array_equal(basis.knots, knots)
    ref = BSpline.design_matrix(u, knots, p, extrapolate=False).toarray()
    ref[u == 1.0] = 0.0
    ref[u == 1.0, -1] = 1.0  # the last basis function is 1 at the clamped end
    assert np.allclose(dense(basis, u), ref, atol=1e-14)


@pytest.mark.parametrize("n", [2, 3, 5, 8])
def test_bernstein_is_the_binomial_formula_and_equals_a_full_degree_bspline(n):
    u = np.linspace(0, 1, 23)
    ref = np.array([[comb(n - 1, i) * t**i * (1 - t) ** (n - 1 - i) for i in range(n)] for t in u])
    assert np.allclose(dense(AxisBasis("bernstein", n), u), ref, atol=1e-14)
    assert np.allclose(dense(AxisBasis("bspline", n, degree=n - 1), u), ref, atol=1e-14)


def test_blender_bspline_kind_is_the_existing_blender_basis():
    u = np.linspace(-0.4, 1.4, 37)
    for n in (1, 2, 3, 4, 7):
        v, f = AxisBasis("blender-bspline", n).evaluate(u, clip=False)
        v0, f0 = blender_basis(u, n)
        assert np.allclose(v, v0, atol=1e-15) and np.array_equal(f, f0)


def test_clamped_kind_is_the_existing_clamped_basis():
    u = np.linspace(0, 1, 41)
    for n in (2, 3, 4, 9):
        v, f = AxisBasis("bspline", n).evaluate(u)
        v0, f0 = clamped_basis(u, n)
        assert np.allclose(v, v0, atol=1e-15) and np.array_equal(f, f0)


def test_blender_weights_at_the_nodes():
    """At t = 0 the weights are Blender's: linear/cardinal/Catmull-Rom interpolate, B-spline
    gives (1/6, 2/3, 1/6)."""
    n = 5
    nodes = np.arange(n) / (n - 1)
    for kind in ("blender-linear", "blender-cardinal", "blender-catmull-rom"):
        W = dense(AxisBasis(kind, n), nodes, clip=False)
        assert np.allclose(W, np.eye(n), atol=1e-15), kind
    W = dense(AxisBasis("blender-bspline", n), nodes[1:-1], clip=False)
    assert np.allclose(W[1, 1:4], [1 / 6, 2 / 3, 1 / 6])


@pytest.mark.parametrize("kind", list(KINDS))
@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_partition_of_unity_and_derivatives_by_finite_differences(kind, n):
    basis = AxisBasis(kind, n)
    rng = np.random.default_rng(n)
    u = rng.uniform(0.01, 0.99, 60)
    # keep away from knots/nodes, where one-sided pieces differ
    u = u[np.min(np.abs(u[:, None] * (n - 1) - np.arange(n)[None, :]), axis=1) > 0.02]
    W = dense(basis, u)
    assert np.allclose(W.sum(axis=1), 1.0, atol=1e-14)
    _values, first, dvalues = basis.evaluate(u, derivative=True)
    dW = np.zeros_like(W)
    for r, (v, f) in enumerate(zip(dvalues, first)):
        dW[r, f : f + v.size] += v
    h = 1e-6
    fd = (dense(basis, u + h) - dense(basis, u - h)) / (2 * h)
    assert np.allclose(dW, fd, atol=1e-6 * max(1, n**2))
    assert np.allclose(dW.sum(axis=1), 0.0, atol=1e-12)


def test_rest_map_of_blender_axes_is_piecewise_linear():
    b = AxisBasis("blender-catmull-rom", 5)
    assert b.rest().kind == "bspline" and b.rest().degree == 1
    assert np.allclose(b.rest().rest_parameters, np.linspace(0, 1, 5))
    assert AxisBasis("bspline", 6).rest() is not None and AxisBasis("bspline", 6).reproduces_affine


def test_bad_bases_are_named():
    with pytest.raises(InputError, match="unknown lattice basis 'nurbs'"):
        AxisBasis("nurbs", 4)
    with pytest.raises(InputError, match=r"1\.\.3, got 4"):
        AxisBasis("bspline", 4, degree=4)
    with pytest.raises(InputError, match="only applies to 'bspline'"):
        AxisBasis("bernstein", 4, degree=2)
    with pytest.raises(InputError, match="lattice axis 1"):
        axis_bases((4, 1), "bspline")
    with pytest.raises(InputError, match="one per axis"):
        axis_bases((4, 4), ["bspline"])


def test_degree_per_axis():
    axes = axis_bases((5, 5, 3), ["bspline", "bspline", "bernstein"], [1, 3, None])
    assert [b.polynomial_degree for b in axes] == [1, 3, 2]
    assert [b.width for b in axes] == [2, 4, 3]

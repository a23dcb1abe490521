"""The stacked parameter set: values, jacobian and Hessian against independent references.

The references are the parameters themselves one at a time (values), central differences of the
stacked values (jacobian) and of the weighted stacked jacobian (Hessian), and the model's own
solve (``dF/dD`` chained through the basis rows reproduces the linear system it factorizes).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.constraints.angle import Angle
from shapeparam.constraints.area import EnclosedArea
from shapeparam.constraints.distance import Distance
from shapeparam.core.stacked import ParameterStack, StackedParameters
from shapeparam.errors import ShapeParamError


def foil_stack(n: int = 41) -> tuple[sp.Geometry, ParameterStack]:
    foil = sp.airfoil.naca4("0012", n=n)
    iu, il = sp.airfoil.station(foil, 0.4)
    params = [
        Distance(iu, il, name="t"),
        sp.PilotPoint(foil.nearest((0, 0)), name="le"),
        EnclosedArea.of(foil, name="area"),
        Angle((0, 3), (n - 1, n - 4), name="w"),
        sp.PilotPoint(iu, components="y", name="up"),  # shares a vertex with "t"
    ]
    for p in params:
        p.bind(foil)
    return foil, ParameterStack.of(params, dim=2)


def test_structure_of_the_stack():
    _, stack = foil_stack()
    assert stack.names == ("t", "le", "area", "w", "up")
    assert stack.size == 1 + 2 + 1 + 1 + 1
    assert stack.offsets.tolist() == [0, 1, 3, 4, 5, 6]
    assert np.array_equal(
        stack.vertices, np.unique(np.concatenate([p.vertices for p in stack.parameters]))
    )
    for b in stack.blocks:  # each block's local positions point back at its own vertices
        assert np.array_equal(stack.vertices[b.local], b.parameter.vertices)
    assert not stack.linear


def test_values_are_the_parameters_one_at_a_time():
    foil, stack = foil_stack()
    P = foil.points[stack.vertices]
    expected = np.concatenate(
        [np.atleast_1d(p.value(foil.points[p.vertices])) for p in stack.parameters]
    )
    assert np.array_equal(stack.values(P), expected)


@given(seed=st.integers(0, 1000))
@settings(max_examples=10, deadline=None)
def test_jacobian_and_hessian_are_the_derivatives(seed):
    foil, stack = foil_stack(n=21)
    rng = np.random.default_rng(seed)
    P = foil.points[stack.vertices] + 0.002 * rng.standard_normal((stack.vertices.size, 2))
    w = rng.standard_normal(stack.size)
    s = stack.assemble(P, weights=w)
    flat, h = P.reshape(-1), 1e-6
    fd_J = np.zeros(s.shape)
    fd_H = np.zeros((flat.size, flat.size))
    for c in range(flat.size):
        e = np.zeros(flat.size)
        e[c] = h
        Pp, Pm = (flat + e).reshape(P.shape), (flat - e).reshape(P.shape)
        fd_J[:, c] = (stack.values(Pp) - stack.values(Pm)) / (2 * h)
        fd_H[:, c] = w @ (stack.jacobian(Pp) - stack.jacobian(Pm)).toarray() / (2 * h)
    assert np.abs(s.jacobian.toarray() - fd_J).max() <= 1e-7 * max(1.0, np.abs(fd_J).max())
    H = s.hessian.toarray()
    assert np.allclose(H, H.T, atol=1e-12)
    assert np.abs(H - fd_H).max() <= 1e-5 * max(1.0, np.abs(fd_H).max())


def test_the_value_object_is_read_only():
    foil, stack = foil_stack()
    s = stack.assemble(foil.points[stack.vertices])
    assert isinstance(s, StackedParameters) and s.hessian is None
    with pytest.raises(ValueError):
        s.values[0] = 1.0
    with pytest.raises(ValueError):
        stack.vertices[0] = 0
    with pytest.raises(AttributeError):
        s.values = np.zeros(3)  # type: ignore[misc]
    assert set(s.split(s.values)) == set(stack.names)
    assert s.split(s.values)["le"].shape == (2,)


def test_chain_is_the_models_linear_system():
    """``dF/dD`` from the stacked jacobian and the basis rows is the jacobian the model solves."""
    foil = sp.airfoil.naca4("0012", n=41)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
    model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    s = model.stacked()
    J = s.chain(model.embedding.rows(s.vertices))
    assert np.abs((J - model._build_system().J).toarray()).max() == 0.0
    with pytest.raises(ShapeParamError, match="rows for 2 stacked vertices"):
        s.chain(model.embedding.rows([0, 1, 2]))


def test_bad_shapes_are_named():
    foil, stack = foil_stack()
    with pytest.raises(ShapeParamError, match="`P` must have shape"):
        stack.assemble(foil.points[:5])
    with pytest.raises(ShapeParamError, match="`weights` must have shape"):
        stack.hessian(foil.points[stack.vertices], np.ones(2))

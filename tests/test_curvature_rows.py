"""The curvature projection on grouped basis rows equals the dense ``Wᵀ H W`` (independent)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps
import trimesh

import shapeparam as sp
from shapeparam.constraints.volume import EnclosedVolume
from shapeparam.core.deformer import expand_basis
from shapeparam.core.newton import _project_grouped, _window_groups


@pytest.mark.parametrize("shape", [(5, 5, 5), (4, 6, 5), (8, 3, 4)])
def test_grouped_projection_equals_the_dense_one(shape):
    m = trimesh.creation.uv_sphere(count=[20, 30])
    geo = sp.Geometry(m.vertices * np.array([1.0, 0.4, 0.15]), faces=m.faces)
    lat = sp.Lattice.around(geo, shape=shape)
    emb = lat.embed(geo.points)
    vol = EnclosedVolume.of(geo)
    loc = np.asarray(vol.vertices)
    rng = np.random.default_rng(0)
    P = geo.points[loc] + rng.normal(scale=0.01, size=(loc.size, 3))
    Hp = sps.coo_array(vol.hessian(P, np.array([1.7])))
    W = emb.rows(np.arange(geo.n_points))
    grouped = _window_groups(W, loc)
    assert grouped is not None
    got = _project_grouped(Hp, grouped, 3, lat.n_control)
    Wx = expand_basis(W[loc], 3).toarray()
    ref = Wx.T @ Hp.toarray() @ Wx
    ref = 0.5 * (ref + ref.T)
    np.testing.assert_allclose(got, ref, atol=1e-13 * np.abs(ref).max())


def test_rows_of_varying_width_are_not_grouped():
    W = sps.csr_array(np.triu(np.random.default_rng(1).random((10, 10))))
    assert _window_groups(W, np.arange(10)) is None

"""Deforming volume meshes: outside points still, smooth across the box, exact adjoint, checks."""

from __future__ import annotations

import numpy as np
import pytest

import shapeparam as sp
from shapeparam.errors import EmbeddingError, MeshQualityError
from shapeparam.io.volume_mesh import VolumeMesh
from shapeparam.volume.build import structured_hex_mesh
from shapeparam.volume.check import deform_checked
from shapeparam.volume.deform import MeshDeformation, frozen_controls
from shapeparam.volume.foldover import lattice_jacobian


def _model():
    foil = sp.airfoil.naca4("0012", n=81)
    lat = sp.Lattice.around(foil, shape=(12, 8), padding=0.5)
    model = sp.ShapeModel(foil, deformer=lat, energy="elastic")
    top = model.add(sp.PilotPoint(foil.nearest((0.35, 0.06)), components="y"))
    model.add(sp.PilotPoint(foil.nearest((0.0, 0.0))))
    model.add(sp.PilotPoint(foil.nearest((1.0, 0.0))))
    return foil, lat, model, top


def _background(n=41):
    x, y = np.meshgrid(np.linspace(-2, 3, n), np.linspace(-2, 2, n), indexing="ij")
    return np.column_stack([x.ravel(), y.ravel()])


def test_surface_is_a_point_set_of_the_same_deformation():
    foil, lat, model, top = _model()
    res = model.solve({top: 0.09})
    pts = np.vstack([_background(), foil.points])
    md = MeshDeformation(lat, VolumeMesh(pts))
    md.check_surface(foil.points)
    moved = md.apply(res.D)
    np.testing.assert_allclose(moved[-foil.n_points :], res.points, rtol=0, atol=1e-14)
    # points outside the lattice box stay exactly still
    u = lat.to_local(pts)
    outside = ((u < 0) | (u > 1)).any(axis=1)
    assert outside.sum() > 100
    np.testing.assert_array_equal(moved[outside], pts[outside])


def test_frozen_layers_make_the_motion_c1_across_the_box_face():
    _, lat, model, top = _model()
    D = model.solve({top: 0.1}).D
    rng = np.random.default_rng(0)
    D = D + 0.02 * rng.standard_normal(D.shape)  # move every control, frozen ones too
    face_x = lat.origin[0] + lat.lengths[0]
    y0 = lat.origin[1] + 0.5 * lat.lengths[1]
    h = 1e-4
    line = np.array([[face_x - 2 * h, y0], [face_x - h, y0], [face_x, y0], [face_x + h, y0]])
    for layers, order in ((1, 0), (2, 1)):
        md = MeshDeformation(lat, VolumeMesh(line), freeze_layers=layers)
        disp = md.displacement(D)
        assert np.abs(disp[2]).max() < 1e-12  # continuous: zero on the face
        slope_in = (disp[2] - disp[1]) / h
        if order == 1:
            assert np.abs(slope_in).max() < 1e-3  # first derivative vanishes too (O(h))
        else:
            assert np.abs(slope_in).max() > 1e-2  # one layer: a kink remains
    md0 = MeshDeformation(lat, VolumeMesh(line), freeze_layers=0)
    assert np.abs(md0.displacement(D)[2]).max() > 1e-3


def test_apply_transpose_is_the_adjoint_and_chunks_agree():
    _, lat, _, _ = _model()
    D = np.random.default_rng(1).standard_normal((lat.n_control, 2))
    pts3 = np.column_stack([_background(23), np.zeros(23 * 23)])
    mesh = VolumeMesh(pts3)
    md = MeshDeformation(lat, mesh, coordinates=(0, 1))
    G = np.random.default_rng(2).standard_normal(pts3.shape)
    lhs = np.sum(md.displacement(D) * G)
    rhs = np.sum(D * md.apply_transpose(G))
    assert lhs == pytest.approx(rhs, rel=1e-12)
    np.testing.assert_array_equal(md.displacement(D)[:, 2], 0.0)
    streamed = MeshDeformation(lat, mesh, coordinates=(0, 1), chunk=37)
    np.testing.assert_allclose(streamed.apply(D), md.apply(D), rtol=0, atol=1e-14)
    np.testing.assert_allclose(streamed.apply_transpose(G), md.apply_transpose(G), atol=1e-12)
    assert np.all(md.apply_transpose(G)[md.frozen] == 0.0)


def test_lattice_too_tight_for_the_frozen_layers_is_refused():
    foil = sp.airfoil.naca4("0012", n=41)
    lat = sp.Lattice.around(foil, shape=(6, 5), padding=0.05)
    md = MeshDeformation(lat, VolumeMesh(foil.points))
    with pytest.raises(EmbeddingError, match="frozen outer control layer"):
        md.check_surface(foil.points)
    with pytest.raises(sp.errors.InputError, match="cannot freeze 2 outer layer"):
        frozen_controls(sp.Lattice.around(foil, shape=(4, 4)), 2)


def test_inverting_deformation_is_refused_with_where():
    g = np.stack(
        np.meshgrid(np.linspace(0, 1, 9), np.linspace(0, 1, 9), [0.0, 0.1], indexing="ij"), axis=-1
    )
    mesh = structured_hex_mesh(g)
    lat = sp.Lattice((-0.1, -0.1), (1.2, 1.2), (8, 8))
    md = MeshDeformation(lat, mesh, coordinates=(0, 1), freeze_layers=2)
    D = np.zeros((lat.n_control, 2))
    _, report = deform_checked(md, D)
    assert report.after.n_inverted == 0 and report.fold.min_det == pytest.approx(1.0, abs=1e-6)
    grid = D.reshape(8, 8, 2)
    grid[3, 3:5, 0] = 0.6  # push a column of controls far past its neighbours: a fold
    with pytest.raises(MeshQualityError, match=r"inverts \d+ cell\(s\).*cell \d+ at") as info:
        deform_checked(md, D)
    rep = info.value.report
    assert rep.after.n_inverted > 0 and rep.fold.min_det < 0
    fold_x = rep.fold.folds[:, 0]
    cell_x = [c[0] for c in rep.after.inverted_centres]  # reported where the fold is
    assert fold_x.min() - 0.3 < min(cell_x) and max(cell_x) < fold_x.max() + 0.3
    _, rep2 = deform_checked(md, D, allow_inverted=True)
    assert rep2.after.n_inverted == rep.after.n_inverted
    assert lattice_jacobian(lat, np.zeros_like(D)).min_det == pytest.approx(1.0, abs=1e-6)

"""Multi-block lattices: shared face controls, one deformation, energies summed on them."""

from __future__ import annotations

import numpy as np
import pytest

import shapeparam as sp
from shapeparam.errors import EmbeddingError, InputError
from shapeparam.io import read_lattices, write_plot3d
from shapeparam.lattice.curvilinear import CurvilinearLattice, box_grid
from shapeparam.lattice.energies import ElasticEnergy


def two_blocks(tmp_path):
    """A wing-like pair: an inboard box and a swept outboard block sharing their face."""
    a = box_grid((0.0, 0.0, 0.0), (1.0, 2.0, 0.5), (4, 3, 2))
    b = box_grid((0.0, 2.0, 0.0), (1.0, 2.0, 0.5), (4, 3, 2))
    b[..., 0] += 0.3 * (b[..., 1] - 2.0)  # swept outboard
    path = tmp_path / "two.xyz"
    write_plot3d(path, [a, b])
    return read_lattices(path, outside="ignore")


def test_the_common_face_is_one_set_of_controls(tmp_path):
    blocks = two_blocks(tmp_path)
    mb = sp.MultiBlockLattice(blocks)
    assert mb.n_control == 24 + 24 - 4 * 2  # the common face: 4 x 2 controls, counted once
    face_a = mb.global_index(0).reshape(4, 3, 2)[:, -1, :]
    face_b = mb.global_index(1).reshape(4, 3, 2)[:, 0, :]
    assert np.array_equal(face_a, face_b)


def test_a_shared_control_moves_both_sides_continuously(tmp_path):
    blocks = two_blocks(tmp_path)
    mb = sp.MultiBlockLattice(blocks)
    g = mb.global_index(0).reshape(4, 3, 2)[1, -1, 0]
    D = np.zeros((mb.n_control, 3))
    D[g] = [0.0, 0.0, 0.2]
    eps = 1e-9
    pts = np.array([[0.4, 2.0 - eps, 0.1], [0.4, 2.0 + eps, 0.1]])
    moved = mb.deform(pts, D)
    assert np.allclose(moved[0], moved[1], atol=1e-7) and moved[0, 2] > 0.11
    # translating every control translates every point (shared controls count once)
    assert np.allclose(mb.deform(pts, np.tile([0.1, 0, 0], (mb.n_control, 1))), pts + [0.1, 0, 0])
    with pytest.raises(EmbeddingError, match="in no block"):
        mb.basis([[5.0, 5.0, 5.0]])


def test_the_energy_is_the_sum_of_the_blocks_on_shared_controls(tmp_path):
    blocks = two_blocks(tmp_path)
    mb = sp.MultiBlockLattice(blocks)
    E = ElasticEnergy(1.0, 0.3)
    K = E.matrix(mb)
    D = np.random.default_rng(0).normal(size=(mb.n_control, 3))
    parts = sum(
        (D[mb.global_index(b)].ravel() @ E.matrix(blk) @ D[mb.global_index(b)].ravel())
        for b, blk in enumerate(blocks)
    )
    assert np.isclose(D.ravel() @ K @ D.ravel(), parts, rtol=1e-12)
    rot = np.cross([0.1, 0.2, -0.3], mb.control_points)
    assert abs(rot.ravel() @ K @ rot.ravel()) < 1e-12 * np.abs(K).max()


def test_a_model_on_two_blocks_meets_targets_across_the_face(tmp_path):
    blocks = two_blocks(tmp_path)
    mb = sp.MultiBlockLattice(blocks)
    rng = np.random.default_rng(1)
    pts = np.vstack(
        [
            blocks[0].evaluate(rng.uniform(0.05, 0.95, (40, 3))),
            blocks[1].evaluate(rng.uniform(0.05, 0.95, (40, 3))),
        ]
    )
    model = sp.ShapeModel(sp.Geometry(pts), deformer=mb, energy="elastic")
    a = model.add(sp.PilotPoint(3), name="a")
    b = model.add(sp.PilotPoint(50), name="b")
    res = model.solve({a: pts[3] + [0, 0, 0.05], b: pts[50] + [0, 0, -0.02]})
    assert res.max_residual < 1e-12


def test_bad_block_sets_are_named():
    g = box_grid((0, 0, 0), (1, 1, 1), (3, 3, 3))
    with pytest.raises(InputError, match="outside='ignore'"):
        sp.MultiBlockLattice([CurvilinearLattice(g)])
    with pytest.raises(InputError, match="at least one block"):
        sp.MultiBlockLattice([])

"""PyGeM .prm files: PyGeM's own stored outputs reproduced, round trips, named errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from shapeparam.errors import FileFormatError, InputError
from shapeparam.io.pygem_prm import (
    PygemFFD,
    prm_from_lattice,
    pygem_rotation,
    read_prm,
    write_prm,
)

DATA = Path(__file__).parent / "data" / "pygem"


def test_reading_and_applying_reproduces_pygems_stored_sphere():
    """PyGeM's test_ffd_sphere_mod: parameters_test_ffd_sphere.prm on meshpoints_sphere_orig
    gives meshpoints_sphere_mod (PyGeM's own stored output)."""
    ffd = read_prm(DATA / "parameters_test_ffd_sphere.prm")
    pts = np.load(DATA / "meshpoints_sphere_orig.npy")
    ref = np.load(DATA / "meshpoints_sphere_mod.npy")
    out = ffd.deform(pts)
    assert np.abs(out - ref).max() <= 1e-12 * np.abs(ref).max()
    moved = np.abs(ref - pts).max(axis=1) > 0
    assert 0 < moved.sum() < len(pts)  # some points are outside the box and stay


def test_identity_file_moves_nothing():
    ffd = read_prm(DATA / "parameters_test_ffd_identity.prm")
    pts = np.load(DATA / "meshpoints_sphere_orig.npy")[::7]
    assert np.abs(ffd.deform(pts) - pts).max() <= 1e-12 * np.abs(pts).max()


def test_rotation_convention_is_pygems():
    """PyGeM's test_read_parameters_rotation_matrix and position_vertices (8 digits)."""
    ffd = read_prm(DATA / "parameters_sphere.prm")
    expected = [
        [0.98162718, 0.0, 0.190809],
        [0.06619844, 0.93788893, -0.34056147],
        [-0.17895765, 0.34693565, 0.92065727],
    ]
    assert np.allclose(ffd.rotation, expected, atol=1e-8)
    vertices = ffd.origin + np.vstack([np.zeros(3), (ffd.rotation @ np.diag(ffd.lengths)).T])
    assert np.allclose(
        vertices,
        [
            [-20.0, -55.0, -45.0],
            [24.17322326, -52.02107006, -53.05309404],
            [-20.0, 29.41000412, -13.77579136],
            [-2.82719042, -85.65053198, 37.85915459],
        ],
        atol=1e-7,
    )
    R = pygem_rotation([20.0, -30.0, 45.0])
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-15) and np.isclose(np.linalg.det(R), 1.0)


def test_bernstein_and_cubic_bspline_differ_on_six_points_as_the_issue_says():
    """6x6x6 controls: PyGeM's Bernstein (degree 5) is not a cubic B-spline; the lattice must
    use PyGeM's basis to reproduce it."""
    ffd = PygemFFD((6, 6, 6), np.zeros(3), np.ones(3), np.zeros(3), np.zeros((6, 6, 6, 3)))
    ffd.mu[3, 3, 3] = [0.0, 0.0, 1.0]
    pt = np.array([[0.55, 0.55, 0.55]])
    from math import comb

    b = [comb(5, i) * 0.55**i * 0.45 ** (5 - i) for i in range(6)]
    assert ffd.deform(pt)[0, 2] - 0.55 == pytest.approx(b[3] ** 3, rel=1e-12)


def test_write_read_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(0)
    ffd = PygemFFD(
        (3, 4, 2),
        rng.normal(size=3),
        rng.uniform(1, 5, 3),
        rng.uniform(-40, 40, 3),
        rng.normal(size=(3, 4, 2, 3)),
    )
    path = write_prm(tmp_path / "a.prm", ffd)
    back = read_prm(path)
    for name in ("origin", "lengths", "angles", "mu"):
        assert getattr(back, name).tobytes() == getattr(ffd, name).tobytes()
    # a lattice and its displacements go back to the same box and weights
    again = prm_from_lattice(back.lattice(), back.displacements)
    assert np.allclose(again.angles, ffd.angles, atol=1e-9)
    assert np.allclose(again.mu, ffd.mu, atol=1e-12)
    with pytest.raises(InputError, match="exists"):
        write_prm(path, ffd, overwrite=False)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda t: t.replace("box length y: 90.0\n", ""), "missing key 'box length y'"),
        (lambda t: t.replace("[Parameters weights]", "[Weights]"), r"missing section \[Parameters"),
        (lambda t: t.replace("2   0   0    .8", "2   0   0"), r":\d+: 'parameter x': expected"),
        (
            lambda t: t.replace("2   0   0    .8", "3   0   0    .8"),
            r"control \(3, 0, 0\) is outside",
        ),
        (lambda t: t.replace("box length x: 45.0", "box length x: -45"), "must be positive"),
        (lambda t: t.replace("rotation angle y: 10", "rotation angle y: ten"), "must be a number"),
    ],
)
def test_bad_files_are_named(tmp_path, edit, match):
    text = (DATA / "parameters_test_ffd_sphere.prm").read_text()
    path = tmp_path / "bad.prm"
    path.write_text(edit(text))
    with pytest.raises(FileFormatError, match=match):
        read_prm(path)


def test_a_lattice_pygem_cannot_express_is_refused():
    from shapeparam.lattice.curvilinear import CurvilinearLattice, box_grid

    grid = box_grid(np.zeros(3), np.ones(3), (3, 3, 3))
    sheared = grid.copy()
    sheared[..., 0] += 0.3 * sheared[..., 1]
    lat = CurvilinearLattice(sheared, basis="bernstein")
    with pytest.raises(InputError, match="not an orthonormal"):
        prm_from_lattice(lat, np.zeros((27, 3)))
    with pytest.raises(InputError, match="Bernstein"):
        prm_from_lattice(CurvilinearLattice(grid), np.zeros((27, 3)))

"""Mesh quality against independent references, and against OpenFOAM's checkMesh."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from shapeparam.io.volume_files import read_volume_mesh
from shapeparam.io.volume_mesh import CellBlock, VolumeMesh
from shapeparam.volume.build import polymesh_from_elements, structured_hex_mesh
from shapeparam.volume.quality import mesh_quality, scaled_jacobians


def _grid(n=(3, 3, 2)):
    axes = [np.linspace(0, 1, k + 1) for k in n]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


@given(st.lists(st.floats(-0.6, 0.6), min_size=9, max_size=9))
def test_affine_block_volume_is_det_times_volume(entries):
    A = np.eye(3) + np.array(entries).reshape(3, 3)
    det = np.linalg.det(A)
    if det < 0.05:
        A[:, 0] *= -1 if det < 0 else 1
        det = np.linalg.det(A)
    if det < 0.05:
        return
    mesh = structured_hex_mesh(_grid() @ A.T)
    q = mesh_quality(mesh)
    assert q.total_volume == pytest.approx(det, rel=1e-12)
    assert q.min_volume == pytest.approx(det / 18, rel=1e-12)  # 18 equal cells
    assert q.n_inverted == 0


def test_unit_cube_ideal_and_shear_angle():
    q = mesh_quality(structured_hex_mesh(_grid()))
    assert q.min_scaled_jacobian == pytest.approx(1.0, abs=1e-14)
    assert q.max_non_orthogonality == pytest.approx(0.0, abs=1e-6)
    g = _grid()
    g[..., 0] += np.tan(np.radians(20.0)) * g[..., 1]  # shear by 20 degrees
    q = mesh_quality(structured_hex_mesh(g))
    assert q.max_non_orthogonality == pytest.approx(20.0, rel=1e-9)
    assert q.min_scaled_jacobian == pytest.approx(np.cos(np.radians(20.0)), rel=1e-12)


def test_inverted_cell_is_found_and_located():
    g = _grid((4, 1, 1))
    g[2, :, :, 0] = 0.1  # the plane x = 0.5 pushed behind x = 0.25: two cells fold
    q = mesh_quality(structured_hex_mesh(g))
    assert q.n_inverted >= 1
    assert q.min_volume < 0
    xs = [c[0] for c in q.inverted_centres]
    assert all(0.0 < x < 0.8 for x in xs)


def test_tetra_scaled_jacobian_and_sign():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    good = VolumeMesh(pts, (CellBlock("tetra", [[0, 1, 2, 3]]),))
    bad = VolumeMesh(pts, (CellBlock("tetra", [[0, 2, 1, 3]]),))
    assert scaled_jacobians(good)[0] > 0 > scaled_jacobians(bad)[0]
    assert mesh_quality(good).total_volume == pytest.approx(1 / 6, rel=1e-14)
    assert mesh_quality(bad).n_inverted == 1


def _foam_env():
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", "/usr/share/openfoam")
    return env


@pytest.mark.skipif(
    shutil.which("checkMesh") is None, reason="OpenFOAM's checkMesh is not installed"
)
def test_numbers_agree_with_checkmesh(tmp_path):
    rng = np.random.default_rng(3)
    g = _grid((5, 4, 3))
    g[..., 0] += 0.3 * g[..., 1]
    g[1:-1, 1:-1, 1:-1] += 0.05 * rng.standard_normal(g[1:-1, 1:-1, 1:-1].shape)
    mesh = structured_hex_mesh(g)
    polymesh_from_elements(tmp_path / "case", mesh)
    system = tmp_path / "case" / "system"
    system.mkdir()
    (system / "controlDict").write_text(
        "FoamFile { version 2.0; format ascii; class dictionary; object controlDict; }\n"
        "application none; startFrom startTime; startTime 0; stopAt endTime; endTime 1;\n"
        "deltaT 1; writeControl timeStep; writeInterval 1; writePrecision 16;\n"
    )
    (system / "fvSchemes").write_text(
        "FoamFile { version 2.0; format ascii; class dictionary; object fvSchemes; }\n"
        "ddtSchemes {} gradSchemes {} divSchemes {} laplacianSchemes {}\n"
        "interpolationSchemes {} snGradSchemes {}\n"
    )
    (system / "fvSolution").write_text(
        "FoamFile { version 2.0; format ascii; class dictionary; object fvSolution; }\n"
    )
    out = subprocess.run(
        ["checkMesh", "-case", str(tmp_path / "case")],
        check=False,
        capture_output=True,
        text=True,
        env=_foam_env(),
        timeout=120,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    log = out.stdout
    num = r"([-+0-9.eE]+)"
    vmin, vmax, vtot = map(
        float,
        re.search(
            rf"Min volume = {num}\. Max volume = {num}\.\s+Total volume = {num}\.", log
        ).groups(),
    )
    omax, oavg = map(
        float, re.search(rf"non-orthogonality Max: {num} average: {num}", log).groups()
    )
    skew = float(re.search(rf"Max skewness = {num}", log).group(1))
    q = mesh_quality(read_volume_mesh(tmp_path / "case"))
    assert q.min_volume == pytest.approx(vmin, rel=1e-9)
    assert q.max_volume == pytest.approx(vmax, rel=1e-9)
    assert q.total_volume == pytest.approx(vtot, rel=1e-9)
    assert q.max_non_orthogonality == pytest.approx(omax, rel=1e-9)
    assert q.mean_non_orthogonality == pytest.approx(oavg, rel=1e-9)
    assert q.max_skewness == pytest.approx(skew, rel=1e-9)

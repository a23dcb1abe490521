"""Coarsened copies of the tutorial NACA 0012 mesh (needs ``openfoam-examples`` for the mesh;
``checkMesh`` for the last test)."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest

from shapeparam.errors import InputError
from shapeparam.io.foam import PolyTopology, read_polymesh
from shapeparam.io.volume_mesh import VolumeMesh
from shapeparam.volume.quality import mesh_quality
from shapeparam_openfoam.coarsen import cgrid_structure, coarsen_cgrid, write_coarse_tutorial_mesh
from shapeparam_openfoam.mesh import naca0012_ogrid, tutorial_mesh_dir


@pytest.fixture(scope="module")
def tutorial():
    d = tutorial_mesh_dir()
    if d is None:
        pytest.skip("OpenFOAM's tutorials (openfoam-examples) are not installed")
    mesh = read_polymesh(d)
    return mesh, cgrid_structure(mesh)


def test_tutorial_mesh_is_one_merged_wake_cgrid(tutorial):
    mesh, g = tutorial
    assert g.shape == (701, 55) and g.wall == (151, 549)
    assert (g.shape[0] - 1) * (g.shape[1] - 1) == mesh.topology.n_cells  # every cell once
    f = g.front
    # the wake is merged: row 0 visits its points twice, in mirror order
    np.testing.assert_array_equal(f[:152, 0], f[:548:-1, 0])
    wall = np.unique(np.concatenate([mesh.marker_points(p) for p in ("pressure", "suction")]))
    assert set(f[151:550, 0].tolist()) <= set(wall.tolist())
    assert np.unique(f[151:549, 0]).size == 398  # the closed wall loop, each point once
    far = set(mesh.marker_points("inlet").tolist())
    assert set(f[:, -1].tolist()) | set(f[0].tolist()) | set(f[-1].tolist()) <= far
    p = mesh.points
    np.testing.assert_allclose(p[g.back, :2], p[f, :2], rtol=0, atol=1e-12)
    assert (p[g.back, 2] > p[f, 2]).all()


def test_structure_does_not_depend_on_the_point_numbering(tutorial):
    mesh, g = tutorial
    rng = np.random.default_rng(3)
    perm = rng.permutation(mesh.n_points)  # new index of each old point
    t = mesh.topology
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)
    topo = PolyTopology(t.face_offsets, perm[t.face_points], t.owner, t.neighbour, t.patches)
    shuffled = VolumeMesh(mesh.points[inv], (), {}, topo, mesh.source, "openfoam", {})
    g2 = cgrid_structure(shuffled)
    assert g2.shape == g.shape and g2.wall == g.wall
    np.testing.assert_array_equal(g2.front, perm[g.front])
    np.testing.assert_array_equal(g2.back, perm[g.back])


def test_coarse_mesh_is_a_subset_of_the_tutorial_grid_lines(tutorial):
    mesh, g = tutorial
    c = coarsen_cgrid(mesh, n_wall=64, n_wake=16, n_normal=16, grid=g)
    assert c.n_cells == (64 + 2 * 16) * 16
    # every coarse point is a tutorial point, exactly
    fine = {tuple(r) for r in np.asarray(mesh.points).tolist()}
    assert all(tuple(r) in fine for r in np.asarray(c.points).tolist())
    assert list(c.markers) == ["frontBack", "inlet", "pressure", "suction"]
    for side, sign in (("pressure", -1), ("suction", 1)):
        quads = c.markers[side][0].connectivity
        assert quads.shape == (32, 4)
        ymid = c.points[quads][:, :, 1].mean(axis=1)
        assert (np.sign(ymid) == sign).all()
    q, qf = mesh_quality(c), mesh_quality(mesh)
    assert q.n_inverted == 0
    # the same domain up to the coarser polygons of the wall and the farfield
    assert q.total_volume == pytest.approx(qf.total_volume, rel=2e-3)
    # the wall's leading and trailing edge points are kept
    wall = np.unique(np.concatenate([c.marker_points(p) for p in ("pressure", "suction")]))
    x = c.points[wall, 0]
    assert x.min() == mesh.points[g.front[350, 0], 0] and x.max() == mesh.points[g.front[151, 0], 0]


def test_bad_requests_and_meshes_are_named(tutorial):
    mesh, g = tutorial
    with pytest.raises(InputError, match="must be even"):
        coarsen_cgrid(mesh, n_wall=63, grid=g)
    with pytest.raises(InputError, match="cannot keep 999 intervals"):
        coarsen_cgrid(mesh, n_wake=999, grid=g)
    o = naca0012_ogrid(32, 8)
    with pytest.raises(InputError, match="no frontBack patch"):
        cgrid_structure(o)  # an element mesh, no OpenFOAM topology


def test_ogrid_is_not_taken_for_a_cgrid(tmp_path):
    from shapeparam_openfoam.mesh import write_ogrid_case_mesh

    write_ogrid_case_mesh(tmp_path / "o", n_around=32, n_radial=8)
    # its seam from the trailing edge looks like a wake line, but the grid is not a C
    with pytest.raises(InputError, match="not a C-grid"):
        cgrid_structure(read_polymesh(tmp_path / "o"))


def test_written_coarse_mesh_passes_checkmesh(tutorial, tmp_path):
    from shapeparam_openfoam.env import find_project_dir, foam_environment
    from shapeparam_openfoam.naca import tutorial_case

    if shutil.which("checkMesh") is None or find_project_dir() is None:
        pytest.skip("OpenFOAM's checkMesh is not installed")
    case = tmp_path / "coarse"
    write_coarse_tutorial_mesh(case, n_wall=100, n_wake=24, n_normal=27)
    template = tutorial_case("sensitivityMaps", "naca0012", "laminar", "lift")
    shutil.copytree(template / "system", case / "system")
    # checkMesh exits with 1 when a check fails; its report is what is tested
    proc = subprocess.run(
        ["checkMesh"], cwd=case, env=foam_environment(), capture_output=True, text=True
    )
    text = proc.stdout
    assert "End" in text, proc.stderr[-2000:]
    ours = mesh_quality(read_polymesh(case))
    assert re.search(r"cells:\s+3996\b", text)
    assert "Cell volumes OK" in text and "Max skewness" in text and "OK." in text
    total = float(re.search(r"Total volume = ([0-9.eE+-]+)\.", text).group(1))
    assert ours.total_volume == pytest.approx(total, rel=1e-9)
    nonorth = float(re.search(r"non-orthogonality Max: ([0-9.eE+-]+)", text).group(1))
    assert ours.max_non_orthogonality == pytest.approx(nonorth, rel=1e-9)
    # the one check it fails is the aspect ratio (wall cells, as in the tutorial's own mesh
    # whose maximum is 869; here 2225)
    failed = [ln for ln in text.splitlines() if ln.strip().startswith("***")]
    assert all("aspect ratio" in ln for ln in failed), failed

"""SU2's own FFD output, reproduced: control points placed from config corners, the parametric
coordinates SU2_DEF computed for each surface point, and control-point design variables
applied as SU2 applies them.

The data are SU2 meshes written by ``SU2_DEF`` with ``DV_KIND= FFD_SETTING`` and the configs
that defined their boxes (su2code/Tutorials, see ``tests/data/SOURCE.md``).  SU2 writes
control points with 15 significant digits and parametric coordinates with 16.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from shapeparam.errors import FileFormatError, InputError
from shapeparam.io.su2_dv import read_su2_config_dvs, su2_displacements
from shapeparam.io.su2_ffd import read_su2_config_ffd, read_su2_ffd

DATA = Path(__file__).parent / "data" / "su2"
VENTURI = DATA / "venturi"
WEDGE = DATA / "wedge"
CASES = {
    "venturi": (VENTURI / "mesh_out.su2", VENTURI / "species3_primitiveVenturi.cfg", "wall"),
    "wedge": (
        WEDGE / "mesh_wedge_inv_FFD.su2",
        WEDGE / "inv_wedge_ROE_multiobj_combo.cfg",
        "lower",
    ),
}


def mesh_points_and_marker(path: Path, marker: str) -> tuple[np.ndarray, np.ndarray]:
    """Point coordinates ``(n, 2)`` of a 2D SU2 mesh and the point indices of one marker —
    read directly here, independent of the library's readers."""
    lines = path.read_text().splitlines()
    i = next(n for n, s in enumerate(lines) if s.startswith("NPOIN="))
    n = int(lines[i].split("=")[1].split()[0])
    pts = np.array([[float(v) for v in s.split()[:2]] for s in lines[i + 1 : i + 1 + n]])
    m = lines.index(f"MARKER_TAG= {marker}")
    ne = int(lines[m + 1].split("=")[1])
    ids = {int(v) for s in lines[m + 2 : m + 2 + ne] for v in s.split()[1:]}
    return pts, np.array(sorted(ids))


def bernstein_map(grid: np.ndarray, u: np.ndarray) -> np.ndarray:
    """SU2's Bezier volume of a 2D control grid ``(p+1, q+1, 2)`` at ``u`` ``(m, 2)``, summed
    term by term from the binomial formula (an independent reference)."""
    p, q = grid.shape[0] - 1, grid.shape[1] - 1
    out = np.zeros((len(u), 2))
    for i in range(p + 1):
        bi = math.comb(p, i) * u[:, 0] ** i * (1 - u[:, 0]) ** (p - i)
        for j in range(q + 1):
            bj = math.comb(q, j) * u[:, 1] ** j * (1 - u[:, 1]) ** (q - j)
            out += (bi * bj)[:, None] * grid[i, j]
    return out


@pytest.mark.parametrize("case", sorted(CASES))
def test_config_corners_place_the_controls_su2_wrote(case):
    mesh, cfg, _ = CASES[case]
    (ours,) = read_su2_config_ffd(cfg, dim=2)
    (su2,) = read_su2_ffd(mesh)
    assert ours.tag == su2.tag and ours.degrees == su2.degrees
    assert ours.blending == su2.blending == "BEZIER"
    # SU2 writes the controls with 15 significant digits: agreement to that rounding
    diff = np.abs(ours.control_grid - su2.control_grid)
    assert np.all(diff <= 5e-15 * np.abs(su2.control_grid))


@pytest.mark.parametrize("case", sorted(CASES))
def test_inversion_reproduces_su2_parametric_coordinates(case):
    mesh, _, marker = CASES[case]
    (box,) = read_su2_ffd(mesh)
    lat = box.lattice(outside="ignore")
    pts, on_marker = mesh_points_and_marker(mesh, marker)
    ids = np.array([pt for _, pt, _ in box.surface])
    u_su2 = box.surface_parameters[:, :2]
    assert np.all(box.surface_parameters[:, 2] == 0.5)  # the 2D box's extrusion mid-plane

    # the marker points SU2 found inside the box are the ones we embed
    u_all, inside = lat.locate(pts[on_marker])
    assert inside is not None
    assert set(on_marker[inside].tolist()) == set(ids.tolist())

    u = lat.to_local(pts[ids])
    err = np.abs(u - u_su2)
    # one venturi point lies on the box face x = 0.15 (u = 1): SU2 stored 1 - 1e-10 there
    face = np.isclose(u_su2[:, 0], 1.0 - 1e-10, rtol=0, atol=1e-16)
    assert face.sum() == (1 if case == "venturi" else 0)
    assert err[~face].max() <= 1e-12
    assert np.all(np.abs(u[face, 0] - 1.0) <= 1e-15) and np.all(err[face] <= 1.0000001e-10)
    # SU2's map at SU2's parameters returns the mesh points: our Bernstein volume is SU2's
    back = lat.evaluate(u_su2[~face])
    assert np.abs(back - pts[ids][~face]).max() <= 1e-12 * lat.size


@pytest.mark.parametrize(
    "mesh, cfg",
    [
        (WEDGE / "mesh_wedge_inv_FFD.su2", WEDGE / "inv_wedge_ROE_multiobj_combo.cfg"),
        (VENTURI / "mesh_out.su2", VENTURI / "species3_primitiveVenturi_deform.cfg"),
    ],
)
def test_control_point_design_variables_deform_as_su2(mesh, cfg):
    (box,) = read_su2_ffd(mesh)
    dvs = read_su2_config_dvs(cfg)
    D = su2_displacements(box, dvs)
    assert np.abs(D).max() > 0
    moved_grid = box.control_grid[:, :, 0, :2] + D.reshape(box.control_grid.shape[:2] + (2,))
    lat = box.lattice(outside="ignore")
    ids = np.array([pt for _, pt, _ in box.surface])
    pts, _ = mesh_points_and_marker(mesh, box.surface[0][0])
    u_su2 = box.surface_parameters[:, :2]
    reference = bernstein_map(moved_grid, u_su2)
    # SU2_DEF evaluates the moved box at the parametric coordinates stored in the mesh
    as_su2 = lat.evaluate(u_su2, D)
    assert np.abs(as_su2 - reference).max() <= 1e-12 * lat.size
    assert np.abs(as_su2 - pts[ids]).max() > 1e-3 * np.abs(D).max()  # the surface moved
    # embedding the points ourselves gives the same surface, except where SU2 stored
    # 1 - 1e-10 for a point on the box face (u = 1): there the two differ by SU2's offset
    ours = lat.embed(pts[ids]).apply(D)
    face = u_su2[:, 0] == 1.0 - 1e-10
    assert np.abs(ours - reference)[~face].max() <= 1e-12 * lat.size
    assert np.abs(ours - reference)[face].max(initial=0.0) <= 2e-10 * lat.size


def test_the_two_dv_conventions_of_su2(tmp_path):
    cfg = tmp_path / "dv.cfg"
    cfg.write_text(
        "DV_KIND= FFD_CONTROL_POINT_2D, FFD_CONTROL_POINT_2D\n"
        "DV_PARAM= (MAIN_BOX, -1, 1, 0.0, 2.0); (MAIN_BOX, 3, 0, 0.0, 0.0)\n"
        "DV_VALUE= 0.25, \\\n   0.1, -0.2\nOPT_RELAX_FACTOR= 2.0\n"
    )
    a, b = read_su2_config_dvs(cfg)
    assert a.index == (-1, 1) and np.array_equal(a.movement, [0.0, 1.0])  # 2.0 * 0.25 * 2
    assert np.array_equal(b.movement, [0.1, -0.2])  # zero movement: the values are the movement
    (box,) = read_su2_ffd(WEDGE / "mesh_wedge_inv_FFD.su2")
    D = su2_displacements(box, [a, b]).reshape(11, 2, 2)
    assert np.array_equal(D[:, 1], np.tile([0.0, 1.0], (11, 1)))  # -1: every i on row j = 1
    assert np.array_equal(D[3, 0], [0.1, -0.2]) and np.count_nonzero(D[:, 0]) == 2
    cfg.write_text("DV_KIND= FFD_TWIST\nDV_PARAM= (MAIN_BOX, 0, 0, 0, 1, 0, 0)\nDV_VALUE= 1\n")
    with pytest.raises(InputError, match="FFD_TWIST"):
        read_su2_config_dvs(cfg)
    cfg.write_text("DV_KIND= FFD_CONTROL_POINT_2D\nDV_PARAM= (MAIN_BOX, 3, 0)\nDV_VALUE= 1\n")
    with pytest.raises(FileFormatError, match="DV_PARAM group 0"):
        read_su2_config_dvs(cfg)
    cfg.write_text(
        "DV_KIND= FFD_CONTROL_POINT_2D\nDV_PARAM= (MAIN_BOX, 30, 0, 0, 1)\nDV_VALUE= 1\n"
    )
    with pytest.raises(InputError, match=r"index \(30, 0\) is outside"):
        su2_displacements(box, read_su2_config_dvs(cfg))


def test_config_continuation_lines_and_su2_tokenizing(tmp_path):
    # the venturi config spreads FFD_DEFINITION over lines ending in '\' and misses a comma
    text = (VENTURI / "species3_primitiveVenturi.cfg").read_text()
    assert "0.15, 0.01, 0.0 \\\n0.15" in text
    (box,) = read_su2_config_ffd(VENTURI / "species3_primitiveVenturi.cfg", dim=2)
    assert np.array_equal(
        box.corners[:4, :2], [[0.065, 0.01], [0.15, 0.01], [0.15, 0.02], [0.065, 0.02]]
    )
    cfg = tmp_path / "two.cfg"
    cfg.write_text(
        "FFD_DEFINITION= (A, 0,0,0, 1,0,0, 1,1,0, 0,1,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0); "
        "(B, 2,0,0, 3,0,0, 3,1,0, 2,1,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0)\n"
        "FFD_DEGREE= (3, 1, 0); (2, 2, 0)\nFFD_BLENDING= BSPLINE_UNIFORM\nFFD_BSPLINE_ORDER= 3, 2, 2\n"
    )
    a, b = read_su2_config_ffd(cfg, dim=2)
    assert (a.tag, a.degrees, b.tag, b.degrees) == ("A", (3, 1, 1), "B", (2, 2, 1))
    assert a.orders == (3, 2, 2)
    cfg.write_text(
        cfg.read_text().replace("FFD_BSPLINE_ORDER= 3, 2, 2", "FFD_BSPLINE_ORDER= 5, 2, 2")
    )
    with pytest.raises(FileFormatError, match="FFD_BSPLINE_ORDER"):
        read_su2_config_ffd(cfg, dim=2)


def su2_knots(order: int, n: int) -> np.ndarray:
    """SU2's open uniform knot vector (``CBSplineBlending::SetOrder``): ``order`` zeros,
    ``(i + 1) / (n - order + 1)`` for the ``n - order`` interior knots, ``order`` ones."""
    inner = [(i + 1) / (n - order + 1) for i in range(n - order)]
    return np.array([0.0] * order + inner + [1.0] * order)


def cox_de_boor(knots: np.ndarray, order: int, i: int, t: float) -> float:
    """B-spline basis ``N_{i,order}(t)`` by the recursive definition (half-open spans; the last
    non-empty span closed at t = 1)."""
    if order == 1:
        last = knots[i + 1] == knots[-1] and knots[i] < knots[i + 1]
        return float(knots[i] <= t < knots[i + 1] or (last and t == knots[-1]))
    out = 0.0
    if knots[i + order - 1] > knots[i]:
        out += (
            (t - knots[i]) / (knots[i + order - 1] - knots[i]) * cox_de_boor(knots, order - 1, i, t)
        )
    if knots[i + order] > knots[i + 1]:
        out += (
            (knots[i + order] - t)
            / (knots[i + order] - knots[i + 1])
            * cox_de_boor(knots, order - 1, i + 1, t)
        )
    return out


def test_bspline_uniform_blending_is_su2s_open_uniform_bspline(tmp_path):
    """A 3D ``BSPLINE_UNIFORM`` box of orders (4, 3, 2) on curved controls: the lattice is SU2's
    tensor-product B-spline on SU2's knots, evaluated here term by term."""
    shape, orders = (7, 5, 2), (4, 3, 2)
    rng = np.random.default_rng(5)
    i, j, k = np.meshgrid(*[np.linspace(0, 1, n) for n in shape], indexing="ij")
    grid = np.stack([2.0 * i + 0.1 * np.sin(3 * j), 1.0 * j + 0.05 * i**2, 0.3 * k + 0.1 * i], -1)
    grid = grid + 0.01 * rng.standard_normal(grid.shape)
    lines = ["NDIME= 3", "FFD_NBOX= 1", "FFD_NLEVEL= 1", "FFD_TAG= B", "FFD_LEVEL= 0"]
    lines += [f"FFD_DEGREE_{a}= {n - 1}" for a, n in zip("IJK", shape)]
    lines += ["FFD_BLENDING= BSPLINE_UNIFORM"]
    lines += [f"BSPLINE_ORDER_{a}= {o}" for a, o in zip("IJK", orders)]
    lines += ["FFD_PARENTS= 0", "FFD_CHILDREN= 0", "FFD_CORNER_POINTS= 8"]
    lines += [" ".join(map(repr, grid[c].tolist())) for c in [(0, 0, 0)] * 8]
    lines.append(f"FFD_CONTROL_POINTS= {grid[..., 0].size}")
    lines += [
        f"{a} {b} {c} " + " ".join(map(repr, grid[a, b, c].tolist()))
        for a, b, c in np.ndindex(*shape)
    ]
    lines.append("FFD_SURFACE_POINTS= 0")
    (tmp_path / "b.su2").write_text("\n".join(lines) + "\n")
    (box,) = read_su2_ffd(tmp_path / "b.su2")
    lat = box.lattice()
    knots = [su2_knots(o, n) for o, n in zip(orders, shape)]
    u = np.vstack([rng.uniform(0, 1, (25, 3)), [[1 - 1e-10, 0.5, 1e-10], [0.0, 1 - 1e-10, 0.3]]])
    ref = np.zeros((len(u), 3))
    for n, t in enumerate(u):
        Ns = [
            np.array([cox_de_boor(kn, o, q, t[a]) for q in range(m)])
            for a, (kn, o, m) in enumerate(zip(knots, orders, shape))
        ]
        ref[n] = np.einsum("a,b,c,abcx->x", *Ns, grid)
    assert np.abs(lat.evaluate(u) - ref).max() <= 1e-12 * lat.size


@pytest.mark.parametrize(
    "path", [DATA / "wedge" / "mesh_wedge_inv_FFD.su2", DATA / "venturi" / "mesh_out.su2"]
)
def test_meshes_with_an_ffd_section_read_as_volume_meshes(path, tmp_path):
    """SU2_DEF's meshes carry their FFD box (and periodic data) after the markers: the volume
    reader skips those rows, and a rewrite keeps them byte for byte."""
    from shapeparam.io.su2 import read_su2, write_su2

    mesh = read_su2(path)
    pts, _ = mesh_points_and_marker(path, next(iter(mesh.markers)))
    np.testing.assert_array_equal(mesh.points, pts)
    moved = mesh.with_points(mesh.points + 1e-3)
    out = write_su2(tmp_path / "moved.su2", moved)
    before, after = path.read_bytes(), out.read_bytes()
    tail = before.index(b"FFD_NBOX=")
    assert after[after.index(b"FFD_NBOX=") :] == before[tail:]
    np.testing.assert_allclose(read_su2(out).points, pts + 1e-3, rtol=0, atol=1e-15)

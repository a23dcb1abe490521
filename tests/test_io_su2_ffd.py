"""SU2 FFD boxes: mesh FFD sections and config keywords, read and written, named errors."""

from __future__ import annotations

import numpy as np
import pytest

from shapeparam.errors import FileFormatError
from shapeparam.io.su2_ffd import read_su2_config_ffd, read_su2_ffd, su2_ffd_text, write_su2_ffd

CORNERS_2D = [(-0.55, -0.55), (0.55, -0.55), (0.55, 0.55), (-0.55, 0.55)]


def section_2d(ni=5, blending="BEZIER", extra=""):
    lines = [
        "NDIME= 2",
        "NPOIN= 0",
        "FFD_NBOX= 1",
        "FFD_NLEVEL= 1",
        "FFD_TAG= MAIN_BOX",
        "FFD_LEVEL= 0",
        f"FFD_DEGREE_I= {ni - 1}",
        "FFD_DEGREE_J= 1",
        f"FFD_BLENDING= {blending}",
    ]
    if blending == "BSPLINE_UNIFORM":
        lines += ["BSPLINE_ORDER_I= 3", "BSPLINE_ORDER_J= 2"]
    lines += ["FFD_PARENTS= 0", "FFD_CHILDREN= 0", "FFD_CORNER_POINTS= 4"]
    lines += [f"{x}\t{y}" for x, y in CORNERS_2D]
    lines.append(f"FFD_CONTROL_POINTS= {ni * 4}")
    for i in range(ni):
        x = -0.55 + 1.1 * i / (ni - 1)
        for j in range(2):
            for k in range(2):
                y = float(-0.55 + 1.1 * j + 0.1 * np.sin(i))  # curved rows
                lines.append(f"{i}\t{j}\t{k}\t{x!r}\t{y!r}\t{k - 0.5}")
    lines += ["FFD_SURFACE_POINTS= 1", "body\t0\t0.5\t0.5\t0.5", extra]
    return "\n".join(lines) + "\n"


def test_a_2d_bezier_box_is_a_bernstein_lattice_on_its_control_points(tmp_path):
    path = tmp_path / "mesh_ffd.su2"
    path.write_text(section_2d())
    (box,) = read_su2_ffd(path)
    assert box.tag == "MAIN_BOX" and box.dim == 2 and box.degrees == (4, 1, 1)
    lat = box.lattice()
    assert lat.shape == (5, 2) and [b.kind for b in lat.bases] == ["bernstein"] * 2
    assert np.array_equal(lat.control_grid, box.control_grid[:, :, 0, :2])
    # SU2's map: a Bezier volume of the controls; u = v = 0.5 is the Bernstein blend
    from math import comb

    bx = np.array([comb(4, i) * 0.5**4 for i in range(5)])
    expected = np.einsum("i,j,ijc->c", bx, [0.5, 0.5], lat.control_grid)
    assert np.allclose(lat.evaluate([[0.5, 0.5]])[0], expected, atol=1e-15)
    assert np.allclose(lat.to_local([expected]), [[0.5, 0.5]], atol=1e-12)
    assert box.surface == [("body", 0, (0.5, 0.5, 0.5))]


def test_bspline_uniform_boxes_use_the_declared_orders(tmp_path):
    path = tmp_path / "b.su2"
    path.write_text(section_2d(ni=6, blending="BSPLINE_UNIFORM"))
    (box,) = read_su2_ffd(path)
    lat = box.lattice()
    assert box.orders[:2] == (3, 2) and lat.degrees == (2, 1)


def test_write_read_round_trip_is_bit_identical(tmp_path):
    path = tmp_path / "a.su2"
    path.write_text(section_2d())
    boxes = read_su2_ffd(path)
    out = write_su2_ffd(tmp_path / "ffd.txt", boxes)
    again = read_su2_ffd(out)
    assert again[0].control_grid.tobytes() == boxes[0].control_grid.tobytes()
    assert su2_ffd_text(again) == out.read_text()


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (
            lambda t: (
                t[: t.index("FFD_CONTROL_POINTS")] + "FFD_CONTROL_POINTS= 20\n0\t0\t0\t1\t2\t3\n"
            ),
            "truncated: expected box 'MAIN_BOX' control point",
        ),
        (lambda t: t.replace("FFD_DEGREE_I= 4", "FFD_DEGREE_I= 3"), r"FFD_CONTROL_POINTS= 20, but"),
        (lambda t: t.replace("FFD_BLENDING= BEZIER", "FFD_BLENDING= NURBS"), "must be one of"),
        (lambda t: t.replace("4\t1\t1\t", "4\t1\t0\t", 1), r"control \(4, 1, 1\) is not given"),
        (lambda t: t.replace("FFD_LEVEL= 0\n", ""), r"expected 'FFD_LEVEL='"),
        (lambda t: t.replace("FFD_BLENDING= BEZIER\n", ""), r"written by SU2 <= 4.3"),
        (lambda t: t.replace("FFD_NBOX= 1", "NBOX= 1"), "no FFD section"),
    ],
)
def test_bad_ffd_sections_are_named(tmp_path, edit, match):
    path = tmp_path / "bad.su2"
    path.write_text(edit(section_2d()))
    with pytest.raises(FileFormatError, match=match):
        read_su2_ffd(path)


def test_config_keywords_define_boxes_from_corners(tmp_path):
    cfg = tmp_path / "ffd.cfg"
    cfg.write_text(
        "% FFD settings\nDV_KIND= FFD_SETTING\n"
        "FFD_DEFINITION= (WING, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.5, 4.0, 0.0, 0.5, 4.0, 0.0, "
        "0.0, 0.0, 0.3, 2.0, 0.0, 0.3, 2.5, 4.0, 0.3, 0.5, 4.0, 0.3)\n"
        "FFD_DEGREE= (4, 3, 1)\nFFD_BLENDING= BEZIER\n"
    )
    (box,) = read_su2_config_ffd(cfg)
    G = box.control_grid
    assert G.shape == (5, 4, 2, 3)
    assert np.allclose(G[-1, -1, -1], [2.5, 4.0, 0.3]) and np.allclose(G[0, -1, 0], [0.5, 4.0, 0.0])
    lat = box.lattice()  # a swept box, embedded by inversion
    pts = lat.evaluate(np.random.default_rng(0).random((20, 3)))
    assert np.abs(lat.evaluate(lat.to_local(pts)) - pts).max() < 1e-12 * lat.size
    cfg.write_text("FFD_DEFINITION= (WING, 0, 0, 0)\nFFD_DEGREE= (4, 3, 1)\n")
    with pytest.raises(FileFormatError, match="expected a tag and 24 coordinates"):
        read_su2_config_ffd(cfg)
    cfg.write_text("FFD_DEGREE= (4, 3, 1)\n")
    with pytest.raises(FileFormatError, match="missing config key FFD_DEFINITION"):
        read_su2_config_ffd(cfg)


def test_nested_su2_boxes_become_a_nested_lattice(tmp_path):
    from shapeparam.io.su2_ffd import su2_deformers
    from shapeparam.lattice.nested import NestedLattice

    parent = read_su2_config_ffd_text(tmp_path, "MAIN", (-1.0, -1.0, 2.0, 2.0), (3, 2))
    child = read_su2_config_ffd_text(tmp_path, "LE", (-0.5, -0.5, 0.5, 1.0), (4, 3))
    parent.children, child.parents, child.level = ["LE"], ["MAIN"], 1
    path = write_su2_ffd(tmp_path / "nested.su2", [parent, child])
    boxes = read_su2_ffd(path)
    assert boxes[0].children == ["LE"] and boxes[1].parents == ["MAIN"]
    (deformer,) = su2_deformers(boxes)
    assert isinstance(deformer, NestedLattice)
    pts = np.array([[-0.4, -0.3], [0.9, 0.5]])  # one in the child, one only in the parent
    D = np.zeros((deformer.n_control, 2))
    D[:, 1] = 0.1  # every control of both boxes up by 0.1
    moved = deformer.deform(pts, D)
    assert np.allclose(moved[:, 1] - pts[:, 1], [0.2, 0.1])  # carried + own inside the child
    boxes[1].children = ["NOPE"]
    with pytest.raises(Exception, match="'NOPE', which is not in the file"):
        su2_deformers(boxes)


def read_su2_config_ffd_text(tmp_path, tag, box, degrees):
    x0, y0, w, h = box
    cfg = tmp_path / f"{tag}.cfg"
    corners = [(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)]
    flat = ", ".join(f"{x}, {y}, 0.0" for x, y in corners)
    cfg.write_text(
        f"FFD_DEFINITION= ({tag}, {flat})\nFFD_DEGREE= ({degrees[0]}, {degrees[1]}, 0)\n"
    )
    (b,) = read_su2_config_ffd(cfg, dim=2)
    return b


def test_su2_boxes_nest_three_levels_deep(tmp_path):
    from shapeparam.io.su2_ffd import su2_deformers
    from shapeparam.lattice.nested import NestedLattice

    main = read_su2_config_ffd_text(tmp_path, "MAIN", (-1.0, -1.0, 2.0, 2.0), (3, 2))
    mid = read_su2_config_ffd_text(tmp_path, "MID", (-0.6, -0.6, 1.0, 1.2), (3, 3))
    le = read_su2_config_ffd_text(tmp_path, "LE", (-0.5, -0.5, 0.4, 0.6), (2, 2))
    main.children, mid.parents, mid.children, mid.level = ["MID"], ["MAIN"], ["LE"], 1
    le.parents, le.level = ["MID"], 2
    (deformer,) = su2_deformers(read_su2_ffd(write_su2_ffd(tmp_path / "n.su2", [main, mid, le])))
    assert isinstance(deformer, NestedLattice) and isinstance(deformer.children[0], NestedLattice)
    pts = np.array([[-0.3, -0.2], [0.3, 0.5], [0.9, 0.9]])  # in LE, in MID only, in MAIN only
    D = np.zeros((deformer.n_control, 2))
    D[:, 1] = 0.1  # every control of every box up by 0.1
    moved = deformer.deform(pts, D)
    assert np.allclose(moved[:, 1] - pts[:, 1], [0.3, 0.2, 0.1])  # one 0.1 per enclosing box
    mid.parents, main.children, main.parents = ["LE"], ["MID"], ["LE"]
    le.children = ["MAIN"]
    with pytest.raises(Exception, match="not reached from a box without parents"):
        su2_deformers([main, mid, le])
    main.parents, le.children = [], ["MID"]  # MAIN -> MID -> LE -> MID
    mid.parents = ["MAIN"]
    with pytest.raises(Exception, match="own ancestor: MAIN -> MID -> LE -> MID"):
        su2_deformers([main, mid, le])


def test_cylindrical_and_spherical_boxes_are_refused_by_name(tmp_path):
    from shapeparam.errors import InputError

    cfg = tmp_path / "cyl.cfg"
    box = "(CYL, " + ", ".join(["0.0"] * 24) + ")"
    for system in ("CYLINDRICAL", "SPHERICAL", "POLAR"):
        cfg.write_text(
            f"FFD_DEFINITION= {box}\nFFD_DEGREE= (1, 9, 4)\nFFD_COORD_SYSTEM= {system}\n"
        )
        with pytest.raises(InputError, match=f"cyl.cfg:3: FFD_COORD_SYSTEM= {system} is not"):
            read_su2_config_ffd(cfg)
    corners = "0,0,0, 1,0,0, 1,1,0, 0,1,0, 0,0,1, 1,0,1, 1,1,1, 0,1,1"
    cfg.write_text(
        f"FFD_DEFINITION= (BOX, {corners})\nFFD_DEGREE= (1, 2, 3)\nFFD_COORD_SYSTEM= CARTESIAN\n"
    )
    (b,) = read_su2_config_ffd(cfg)
    assert b.control_grid.shape == (2, 3, 4, 3)

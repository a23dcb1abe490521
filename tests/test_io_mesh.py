"""Suffix dispatch, trimesh formats and VTK output: round trips, what survives, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from shapeparam.airfoil import naca4
from shapeparam.errors import FileFormatError, InputError
from shapeparam.geometry import Geometry
from shapeparam.io import SUFFIXES, read_geometry, read_vtk, write_geometry, write_vtk


def octahedron(seed: int = 0) -> Geometry:
    """A closed surface whose vertices are numbered in order of first appearance in the faces."""
    rng = np.random.default_rng(seed)
    pts = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, -1.0]])
    pts = (
        pts * rng.uniform(0.5, 2.0, 3)
        + rng.normal(size=3) * 1e-3
        + rng.normal(size=pts.shape) * 1e-7
    )
    faces = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [5, 2, 1], [5, 3, 2], [5, 4, 3], [5, 1, 4]]
    return Geometry(
        pts,
        faces=faces,
        components=[1, 1, 1, 1, 2, 2, 2, 3],
        sections={"equator": [1, 2, 3, 4, 1], "pole": [0]},
        name="octa",
    )


def f32(a):
    return np.asarray(a).astype(np.float32).astype(np.float64)


# suffix, writer options, coordinates read back, components kept, sections kept
CASES = [
    (".tri", {}, "exact", True, False),
    (".tri", {"binary": True}, "exact", True, False),
    (".tri", {"binary": True, "precision": "single", "endian": "big"}, "f32", True, False),
    (".stl", {}, "f32", False, False),
    (".stl", {"ascii": True}, "exact", False, False),
    (".obj", {}, "17 decimals", False, False),
    (".off", {}, "17 decimals", False, False),
    (".ply", {}, "f32", True, False),
    (".ply", {"ascii": True}, "f32 printed", True, False),
    (".glb", {}, "f32", True, True),
    (".vtu", {}, "exact", True, False),
    (".vtk", {}, "exact", True, False),
    (".vtk", {"binary": False}, "exact", True, False),
]


@pytest.mark.parametrize(("suffix", "options", "precision", "comps", "sections"), CASES)
def test_round_trip(tmp_path, suffix, options, precision, comps, sections):
    g = octahedron()
    path = tmp_path / f"g{suffix}"
    write_geometry(path, g, **options)
    r = read_geometry(path)
    assert r.faces.tolist() == g.faces.tolist()  # order and count of vertices kept
    want = {"exact": g.points, "f32": f32(g.points)}.get(precision)
    if want is not None:
        assert r.points.tobytes() == want.tobytes()
    elif precision == "17 decimals":
        assert np.abs(r.points - g.points).max() <= 1e-17
    else:  # float32 printed with 8 decimals
        assert np.abs(r.points - g.points).max() <= 1e-7
    if comps:
        assert r.components.tolist() == g.components.tolist()
    if sections:
        assert {k: v.tolist() for k, v in r.sections.items()} == {
            k: v.tolist() for k, v in g.sections.items()
        }
    if suffix == ".glb":
        assert r.name == "octa"


@settings(max_examples=25, deadline=None)
@given(
    tris=arrays(
        np.float64,
        st.tuples(st.integers(1, 6), st.just(3), st.just(3)),
        elements=st.sampled_from([0.0, 1.0, -1.5, 2.25, 1e-3]),
    ),
    ascii=st.booleans(),
)
def test_stl_corners_are_merged_into_shared_vertices(tmp_path_factory, tris, ascii):
    """STL stores triangle corners separately: coincident ones become one vertex, the triangles
    themselves are unchanged."""
    soup = Geometry(tris.reshape(-1, 3), faces=np.arange(tris.shape[0] * 3).reshape(-1, 3))
    path = tmp_path_factory.mktemp("stl") / "soup.stl"
    write_geometry(path, soup, ascii=ascii)
    r = read_geometry(path)
    stored = tris if ascii else f32(tris)  # binary STL is single precision
    assert np.array_equal(r.points[r.faces], stored)
    assert r.n_points == len(np.unique(stored.reshape(-1, 3), axis=0))
    # numbered in order of first appearance: each new vertex index is one more than the max so far
    seen = np.maximum.accumulate(r.faces.ravel())
    assert np.all(np.diff(np.concatenate([[-1], seen])) <= 1)


def test_airfoil_through_the_dispatcher(tmp_path):
    foil = naca4("0012", n=41)
    write_geometry(tmp_path / "f.dat", foil, layout="lednicer")
    r = read_geometry(tmp_path / "f.dat")
    assert r.points.tobytes() == foil.points.tobytes() and r.closed


def test_unknown_suffix_lists_the_supported(tmp_path):
    with pytest.raises(InputError, match=r"unknown suffix '\.foo'.*\.stl.*\.tri"):
        read_geometry(tmp_path / "wing.foo")
    with pytest.raises(InputError, match="unknown suffix"):
        write_geometry(tmp_path / "wing", octahedron())
    assert set(SUFFIXES) >= {".tri", ".dat", ".stl", ".obj", ".ply", ".off", ".glb", ".vtu"}


def test_unknown_option(tmp_path):
    with pytest.raises(InputError, match="`layout`.*valid options: binary, precision"):
        write_geometry(tmp_path / "g.tri", octahedron(), layout="selig")


def test_surface_formats_need_a_surface(tmp_path):
    for suffix in (".stl", ".obj", ".ply", ".off", ".glb", ".tri"):
        with pytest.raises(InputError, match="3D triangulation"):
            write_geometry(tmp_path / f"f{suffix}", naca4("0012", n=11))
    assert list(tmp_path.iterdir()) == []


def test_obj_polygons_are_triangulated(tmp_path):
    path = tmp_path / "quad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    g = read_geometry(path)
    assert g.n_points == 4 and g.faces.shape == (2, 3)
    area = 0.5 * np.linalg.norm(
        np.cross(*(g.points[g.faces[:, 1:]] - g.points[g.faces[:, :1]]).transpose(1, 0, 2)), axis=-1
    )
    assert np.isclose(area.sum(), 1.0)


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        ("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "vertex 2 has a non-finite"),
        ("range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n", "cannot read OFF"),
        ("nothing.obj", "# just a comment\n", "no vertices"),
        ("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no (vertices|triangles)"),
        (
            "cut.stl",
            "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\n",
            "STL|no ",
        ),
        ("empty.ply", "", "empty"),
        ("bad.glb", "glTF\x02\x00\x00\x00", "cannot read GLB"),
    ],
)
def test_malformed_trimesh_files(tmp_path, name, text, match):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(FileFormatError, match=match) as info:
        read_geometry(path)
    assert name in str(info.value)


# ------------------------------------------------------------------------------------- VTK
@pytest.mark.parametrize("suffix", [".vtu", ".vtk"])
def test_vtk_point_data_round_trip(tmp_path, suffix):
    g = octahedron(1)
    rng = np.random.default_rng(4)
    fields = {"displacement": rng.normal(size=(6, 3)), "dT_dthickness": rng.normal(size=6)}
    path = tmp_path / f"s{suffix}"
    write_vtk(path, g, fields)
    r = read_vtk(path)
    assert r.points.tobytes() == g.points.tobytes()
    for name, values in fields.items():
        assert r.metadata["point_data"][name].tobytes() == values.tobytes()
    assert r.components.tolist() == g.components.tolist()


def test_vtk_of_a_2d_polyline(tmp_path):
    foil = naca4("2412", n=21)
    disp = np.random.default_rng(5).normal(size=(21, 2))
    path = tmp_path / "foil.vtu"
    write_geometry(path, foil, point_data={"displacement": disp})
    r = read_geometry(path)
    assert r.dim == 2 and r.closed
    assert r.points.tobytes() == foil.points.tobytes()
    assert r.metadata["point_data"]["displacement"].tobytes() == disp.tobytes()
    assert r.edges.tolist() == foil.edges.tolist()


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"bad name": np.zeros(6)}, "without spaces"),
        ({"short": np.zeros(5)}, "n = 6"),
        ({"nan": np.r_[0, 0, np.nan, 0, 0, 0]}, "non-finite value at vertex 2"),
    ],
)
def test_vtk_field_errors(tmp_path, fields, match):
    with pytest.raises(InputError, match=match):
        write_vtk(tmp_path / "a.vtu", octahedron(), fields)
    assert not (tmp_path / "a.vtu").exists()


def test_vtk_needs_a_vtk_suffix(tmp_path):
    with pytest.raises(InputError, match=r"\.vtu"):
        write_vtk(tmp_path / "a.vtp", octahedron())


def test_writers_do_not_print(tmp_path, capfd):
    g = octahedron()
    for suffix, options in [(".vtk", {"binary": False}), (".vtu", {"binary": False}), (".glb", {})]:
        write_geometry(tmp_path / f"a{suffix}", g, **options)
        read_geometry(tmp_path / f"a{suffix}")
    out, err = capfd.readouterr()
    assert out == "" and err == ""

"""Selig and Lednicer airfoil files: layout detection, ordering, round trips, malformed files."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from shapeparam.airfoil import naca4
from shapeparam.errors import FileFormatError, InputError
from shapeparam.geometry import Geometry
from shapeparam.io import read_airfoil, write_airfoil
from shapeparam.io.airfoil_dat import _first_crossing

SELIG = """NACA 0010 (crude)
1.0  0.001
0.5  0.05
0.0  0.0
0.5 -0.05
1.0 -0.001
"""

LEDNICER = """NACA 0010 (crude, Lednicer)
       3.       3.

 0.0  0.0
 0.5  0.05
 1.0  0.001

 0.0  0.0
 0.5 -0.05
 1.0 -0.001
"""

EXPECTED = [[1.0, 0.001], [0.5, 0.05], [0.0, 0.0], [0.5, -0.05], [1.0, -0.001]]


@pytest.mark.parametrize(("text", "layout"), [(SELIG, "selig"), (LEDNICER, "lednicer")])
def test_both_layouts_give_selig_order(tmp_path, text, layout):
    path = tmp_path / "foil.dat"
    path.write_text(text)
    g = read_airfoil(path)
    assert g.points.tolist() == EXPECTED  # the shared Lednicer leading edge appears once
    assert g.closed and g.dim == 2
    assert g.name.startswith("NACA 0010 (crude")
    assert g.metadata["format"] == layout


def test_lednicer_with_distinct_leading_edge_points_keeps_both(tmp_path):
    path = tmp_path / "foil.dat"
    path.write_text("x\n2. 2.\n\n0.0 0.001\n1.0 0.0\n\n0.0 -0.001\n1.0 0.0\n")
    assert read_airfoil(path).points.tolist() == [[1, 0], [0, 0.001], [0, -0.001], [1, 0]]


def test_headerless_selig_and_unnormalised_chord(tmp_path):
    path = tmp_path / "e387.dat"
    path.write_text("100 0\n50 5\n0 0\n50 -5\n100 0\n")  # chord in mm: not a counts line
    g = read_airfoil(path)
    assert g.name == "e387" and g.n_points == 5 and g.metadata["format"] == "selig"


@pytest.mark.parametrize("layout", ["selig", "lednicer"])
def test_naca_round_trip_is_bit_exact(tmp_path, layout):
    g = naca4("2412", n=61)
    path = tmp_path / "foil.dat"
    write_airfoil(path, g, layout=layout)
    if _first_crossing(g.points) is not None:  # random points: an outline that crosses itself
        with pytest.raises(FileFormatError, match="crosses itself"):
            read_airfoil(path)
        return
    r = read_airfoil(path)
    assert r.points.tobytes() == g.points.tobytes()
    assert r.metadata["format"] == layout and r.name == g.name


def test_written_lednicer_blocks_run_from_the_leading_edge(tmp_path):
    g = Geometry(EXPECTED, closed=True, name="crude")
    path = tmp_path / "foil.dat"
    write_airfoil(path, g, layout="lednicer")
    lines = path.read_text().splitlines()
    assert [float(v) for v in lines[1].split(".") if v.strip()] == [3, 3]
    blocks = "\n".join(lines[2:]).strip().split("\n\n")
    upper = np.loadtxt(blocks[0].splitlines())
    lower = np.loadtxt(blocks[1].splitlines())
    assert upper.tolist() == [[0, 0], [0.5, 0.05], [1, 0.001]]
    assert lower.tolist() == [[0, 0], [0.5, -0.05], [1, -0.001]]


coords = st.floats(-1.0, 1.0, allow_nan=False, width=64)


@settings(max_examples=40, deadline=None)
@given(
    pts=arrays(np.float64, st.tuples(st.integers(3, 20), st.just(2)), elements=coords),
    layout=st.sampled_from(["selig", "lednicer"]),
    name=st.text(st.characters(blacklist_categories=("Cs",)), max_size=20) | st.just("a\x00b\n"),
)
def test_random_round_trip(tmp_path_factory, pts, layout, name):
    g = Geometry(pts, closed=True, name=name)
    path = tmp_path_factory.mktemp("dat") / "foil.dat"
    ile = int(np.argmin(pts[:, 0]))
    if layout == "lednicer" and ile in (0, len(pts) - 1):
        with pytest.raises(InputError, match="leading edge"):
            write_airfoil(path, g, layout=layout)
        return
    write_airfoil(path, g, layout=layout)
    if _first_crossing(g.points) is not None:  # random points: an outline that crosses itself
        with pytest.raises(FileFormatError, match="crosses itself"):
            read_airfoil(path)
        return
    r = read_airfoil(path)
    assert r.points.tobytes() == g.points.tobytes()
    assert "\n" not in r.name and "\x00" not in r.name


@pytest.mark.parametrize(
    ("text", "match", "line"),
    [
        ("", "empty", None),
        ("NACA 0012\n", "no coordinates", 1),
        ("NACA 0012\n1.0 0.0\n0.0 0.0\n", "at least 3 points", 2),
        ("NACA 0012\n1.0 0.0\n0.5\n0.0 0.0\n", "point 1 has 1 values", 3),
        ("NACA 0012\n1.0 0.0\n0.5 0.1 0.2\n0.0 0.0\n", "point 1 has 3 values", 3),
        ("NACA 0012\n1.0 0.0\n0.5 abc\n0.0 0.0\n", "'abc' is not a valid number", 3),
        ("NACA 0012\n1.0 0.0\n0.5 nan\n0.0 0.0\n", "non-finite", 3),
        ("x\n61. 61.\n\n0 0\n1 0\n\n0 0\n1 0\n", "declares 61 upper and 61 lower", 2),
    ],
)
def test_malformed(tmp_path, text, match, line):
    path = tmp_path / "bad.dat"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=match) as info:
        read_airfoil(path)
    assert info.value.line == line


def test_writer_needs_a_2d_geometry(tmp_path):
    with pytest.raises(InputError, match="2D"):
        write_airfoil(tmp_path / "a.dat", Geometry(np.eye(3), faces=[[0, 1, 2]]))
    with pytest.raises(InputError, match="layout"):
        write_airfoil(tmp_path / "a.dat", naca4("0012", 11), layout="xfoil")


def test_numeric_name_does_not_become_a_coordinate(tmp_path):
    g = Geometry(EXPECTED, closed=True, name="1 2")
    path = tmp_path / "a.dat"
    write_airfoil(path, g)
    assert read_airfoil(path).points.tolist() == EXPECTED

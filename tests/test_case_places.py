"""Vertex selection by place: chord stations, sides, sections by plane, vertices along a line.

References are computed independently here (brute-force searches over the vertices), never
taken from the implementation.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.case import places
from shapeparam.errors import InputError
from shapeparam.geometry import Geometry
from shapeparam.io import read_airfoil, write_airfoil
from shapeparam.wing.baseline import straight_wing


@pytest.fixture(scope="module")
def wing():
    return straight_wing(n_span=6, n_chord=16, semispan=2.5)


def test_sides_of_a_file_airfoil_match_the_generated_sections(tmp_path):
    foil = sp.airfoil.naca4("2412", n=81)
    write_airfoil(tmp_path / "f.dat", foil)
    read = read_airfoil(tmp_path / "f.dat")
    assert not read.sections  # a .dat file carries no sections
    up, lo = places.airfoil_sides(read)
    assert np.array_equal(up, foil.sections["upper"])
    assert np.array_equal(lo, foil.sections["lower"])


@given(st.floats(0.0, 1.0))
def test_chord_station_is_the_nearest_vertex_on_each_side(x):
    foil = sp.airfoil.naca4("0012", n=61)
    plain = Geometry(foil.points, closed=True)  # no sections: the split is found
    iu, il = places.chord_station(plain, x)
    assert (iu, il) == sp.airfoil.station(foil, x)
    pts = foil.points
    for i, side in ((iu, foil.sections["upper"]), (il, foil.sections["lower"])):
        best = np.abs(pts[side, 0] - x).min()
        assert abs(pts[i, 0] - x) == best


def test_chord_station_is_a_fraction_of_the_chord():
    foil = sp.airfoil.naca4("0012", n=61)
    big = Geometry(2.0 * foil.points + [3.0, 1.0], closed=True)
    assert places.chord_station(big, 0.3) == sp.airfoil.station(foil, 0.3)


def test_a_loop_starting_at_the_leading_edge_is_refused():
    foil = sp.airfoil.naca4("0012", n=31)
    le = foil.metadata["leading_edge"]
    rolled = Geometry(np.roll(foil.points, -le, axis=0), closed=True)
    with pytest.raises(InputError, match="Selig"):
        places.airfoil_sides(rolled)


def test_section_station_picks_the_same_fraction_on_both_sides(wing):
    sec = places.wing_section(wing, plane=([0.3, 1.0, 0.0], [0.0, 1.0, 0.0]))
    pts = wing.points
    assert np.allclose(pts[sec.loop, 1], pts[sec.loop[0], 1])  # one station
    for f in (0.1, 0.3, 0.6, 0.9):
        up, lo = places.section_station(wing, sec, f)
        assert pts[up, 2] > 0 > pts[lo, 2]
        le, te = pts[sec.le_vertex], pts[sec.te_vertex]
        for v in (up, lo):
            u = (pts[v] - le) @ (te - le) / ((te - le) @ (te - le))
            # brute force: no vertex of the loop on the same side is closer to the fraction
            same = [w for w in sec.loop if np.sign(pts[w, 2]) == np.sign(pts[v, 2])]
            others = [(pts[w] - le) @ (te - le) / ((te - le) @ (te - le)) for w in same]
            assert abs(u - f) <= min(abs(o - f) for o in others) + 1e-12


def test_vertices_along_the_leading_edge(wing):
    idx = places.vertices_along(wing, [0, 0, 0], [0, 2.5, 0])
    P = wing.points[idx]
    assert len(idx) == 6  # one leading-edge vertex per station
    assert np.allclose(P[:, [0, 2]], 0.0)
    assert np.all(np.diff(P[:, 1]) > 0)
    brute = [i for i, p in enumerate(wing.points) if abs(p[0]) < 1e-9 and abs(p[2]) < 1e-9]
    assert sorted(idx.tolist()) == sorted(brute)


def test_named_and_sliced_sections_agree(wing):
    by_name = places.wing_section(wing, section="station-2")
    y = wing.metadata["span_stations"][2]
    by_plane = places.wing_section(wing, plane=([0.3, y, 0.0], [0.0, 1.0, 0.0]))
    assert set(by_name.loop.tolist()) == set(by_plane.loop.tolist())
    assert by_name.le_vertex == by_plane.le_vertex and by_name.te_vertex == by_plane.te_vertex
    with pytest.raises(InputError, match="no section"):
        places.wing_section(wing, section="station-99")

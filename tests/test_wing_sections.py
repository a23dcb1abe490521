"""Section loops: by station, by slicing with a plane; representative subsets."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from shapeparam.errors import InputError
from shapeparam.geometry import Geometry
from shapeparam.wing.baseline import straight_wing
from shapeparam.wing.sections import section_from_loop, slice_section, station_section

WING = straight_wing("2412", n_span=11, n_chord=40, semispan=2.0)
Y = WING.metadata["span_stations"]


def test_station_by_index_position_and_name_agree():
    a = station_section(WING, 4)
    b = station_section(WING, float(Y[4]) + 0.3 * (Y[5] - Y[4]))
    c = station_section(WING, "station-4")
    for s in (b, c):
        np.testing.assert_array_equal(s.loop, a.loop)
    assert WING.points[a.le_vertex].tolist() == [0.0, Y[4], 0.0]
    assert WING.points[a.te_vertex].tolist() == [1.0, Y[4], 0.0]
    assert a.chord(WING.points) == pytest.approx(1.0)
    np.testing.assert_allclose(a.chord_point(WING.points), [0.25, Y[4], 0.0])


@given(k=st.integers(1, 9), offset=st.floats(-0.4, 0.4))
def test_slicing_near_a_station_returns_that_loop(k, offset):
    y = float(Y[k] + offset * (Y[1] - Y[0]))
    sec = slice_section(WING, (0.3, y, 0.0), (0, 1, 0))
    ring = WING.sections[f"station-{k}"]
    assert set(sec.loop.tolist()) == set(ring.tolist())
    # the loop is ordered: consecutive vertices are mesh neighbours
    edges = {tuple(e) for e in WING.edges.tolist()}
    nxt = np.roll(sec.loop, -1)
    assert all((min(a, b), max(a, b)) in edges for a, b in zip(sec.loop, nxt))
    assert sec.le_vertex == ring[WING.metadata["leading_edge"]]
    assert sec.te_vertex == ring[WING.metadata["trailing_edge"]]


def test_slicing_exactly_through_a_station():
    sec = slice_section(WING, (0.5, float(Y[6]), 0.0), (0, 1, 0))
    assert set(sec.loop.tolist()) == set(WING.sections["station-6"].tolist())


def test_slicing_a_rotated_copy():
    """Slicing works on any triangulation: a rotated, shifted wing and a rotated plane."""
    th = 0.4
    R = np.array([[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]])
    moved = Geometry(WING.points @ R.T + [1.0, 0.0, 2.0], faces=WING.faces)
    sec = slice_section(
        moved, (1.2, float(Y[3]) + 0.01, 2.0), (0, 1, 0), chord_axis=R @ [1.0, 0, 0]
    )
    ring = WING.sections["station-3"]
    assert set(sec.loop.tolist()) == set(ring.tolist())
    assert sec.le_vertex == ring[WING.metadata["leading_edge"]]


def test_slice_that_misses_raises():
    with pytest.raises(InputError, match="misses"):
        slice_section(WING, (0.0, 10.0, 0.0), (0, 1, 0))


@given(n=st.integers(4, 30))
def test_representative_subset(n):
    sec = station_section(WING, 5)
    sub = sec.representative(WING.points, n)
    assert sub.size == n
    assert np.unique(sub).size == n
    assert sec.le_vertex in sub and sec.te_vertex in sub
    assert set(sub.tolist()) <= set(sec.loop.tolist())
    z = WING.points[sub, 2]
    n_side = n - 2
    assert sorted([(z > 0).sum(), (z < 0).sum()]) == [n_side // 2, (n_side + 1) // 2]


def test_default_subset_is_ten_at_fixed_fractions():
    sec = station_section(WING, 2)
    sub = sec.representative(WING.points)
    assert sub.size == 10
    x = np.sort(WING.points[sub, 0])
    np.testing.assert_allclose(x[[0, -1]], [0.0, 1.0])
    assert sec.representative(WING.points, "all").size == 40


def test_section_from_loop_validation():
    with pytest.raises(InputError, match="repeated"):
        section_from_loop(WING, [0, 1, 2, 2])
    with pytest.raises(InputError, match="at least 4"):
        section_from_loop(WING, [0, 1, 2])
    with pytest.raises(InputError, match="station-99"):
        station_section(WING, 99)

"""How far each free section moved: the measurement, and the deform report that lists it."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.case.case import Case
from shapeparam.case.motion import free_sections, section_motions
from shapeparam.cli import main
from shapeparam.core.design import Design
from shapeparam.io import read_geometry
from shapeparam.wing import add_section_group, station_section
from shapeparam.wing.baseline import straight_wing, write_surface
from shapeparam.wing.motion import section_motion
from shapeparam.wing.section_group import rotation

WING = straight_wing(n_span=9, n_chord=24, semispan=3.0)
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "cases"


@given(
    st.floats(-0.6, 0.6),
    st.floats(-1.0, 1.0),
    st.floats(0.5, 1.5),
    st.lists(st.floats(-2, 2), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
)
def test_a_known_rigid_motion_is_measured_back(twist, roll, scale, shift, pivot):
    sec = station_section(WING, 4)
    P = WING.points
    R = rotation(roll, twist, 0.0)  # the twist about y first, then the roll about x
    c = np.asarray(pivot)
    Q = P.copy()
    Q[sec.loop] = c + np.asarray(shift) + scale * (P[sec.loop] - c) @ R.T
    m = section_motion(sec, P, Q, axis=R @ [0.0, 1.0, 0.0])  # the rolled span axis
    assert m.twist_deg == pytest.approx(np.degrees(twist), abs=1e-9)
    # an affine map moves the centroid like any point
    centroid = P[sec.loop].mean(axis=0)
    moved = c + np.asarray(shift) + scale * R @ (centroid - c)
    np.testing.assert_allclose(m.translation, moved - centroid, atol=1e-12)
    assert m.translation_chords == pytest.approx(np.linalg.norm(moved - centroid), abs=1e-12)
    angle = np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
    assert m.rotation_deg == pytest.approx(angle, abs=1e-5)  # arccos: ~1e-8 rad near 0
    assert m.chord_ratio == pytest.approx(scale, rel=1e-12)
    assert m.distortion_pct < 1e-9


def test_a_roll_alone_is_no_twist_and_a_distortion_is_seen():
    sec = station_section(WING, 4)
    P = WING.points
    Q = P.copy()
    Q[sec.loop] = P[sec.loop] @ rotation(0.3, 0.0, 0.0).T
    m = section_motion(sec, P, Q)  # the axis of the baseline loop: +y
    assert m.twist_deg == pytest.approx(0.0, abs=1e-9)
    assert m.rotation_deg == pytest.approx(np.degrees(0.3), abs=1e-6)
    np.testing.assert_allclose(m.axis, [0.0, 1.0, 0.0], atol=1e-12)
    # thicken the section by 10 %: not a similarity, seen as a distortion of the airfoil
    Q = P.copy()
    Q[sec.loop, 2] *= 1.1
    assert section_motion(sec, P, Q).distortion_pct > 0.2


def test_free_sections_of_a_python_case_leave_the_grouped_ones_out():
    model = sp.ShapeModel(WING, sp.Lattice.around(WING, shape=(4, 6, 3)), energy="laplacian")
    design = Design(model)
    groups = {}
    for k in (0, 8):
        g = add_section_group(design, station_section(WING, k))
        groups[g.name] = g
    case = Case(model, groups=groups, design=design)
    names = [sec.name for sec, _ in free_sections(case)]
    assert names == [f"station-{k}" for k in range(1, 8)]
    design.solve({"station-8.ry": 0.1, "station-8.tz": 0.2})
    motions = {m["name"]: m for m in section_motions(case, model.points)}
    for k in range(1, 8):
        sec = station_section(WING, k)
        expected = section_motion(sec, WING.points, model.points)
        assert motions[f"station-{k}"]["twist_deg"] == pytest.approx(expected.twist_deg)
    # the twist grows from root to tip (the tip group is twisted 0.1 rad, the root held)
    twists = [motions[f"station-{k}"]["twist_deg"] for k in range(1, 8)]
    assert all(b > a for a, b in itertools.pairwise(twists))
    assert 0 < twists[0] and twists[-1] < np.degrees(0.1) + 0.5


CASE = """\
geometry = "wing.stl"

[deformer]
name = "lattice"
shape = [4, 8, 4]
padding = 0.1

[energy]
name = "elastic"

[[parameter]]
name = "root"
kind = "section-group"
plane = { origin = [0.25, 0.0, 0.0], normal = [0.0, 1.0, 0.0] }

[[parameter]]
name = "tip"
kind = "section-group"
plane = { origin = [0.25, 2.99, 0.0], normal = [0.0, 1.0, 0.0] }
role = "design-variable"

[[parameter]]
name = "leading-edge"
kind = "straight-edge"
along = { from = [0.0, 0.0, 0.0], to = [0.0, 3.0, 0.0] }

[[parameter]]
name = "mid-top"
kind = "pilot-point"
components = "z"
station = 0.3
side = "upper"
plane = { origin = [0.25, 1.5, 0.0], normal = [0.0, 1.0, 0.0] }
"""


def _station_motion(rest, deformed, y):
    """Twist (deg, nose up) and centroid shift of the vertices at span ``y``, measured here."""
    loop = np.flatnonzero(np.abs(rest[:, 1] - y) < 1e-9)
    le, te = loop[np.argmin(rest[loop, 0])], loop[np.argmax(rest[loop, 0])]
    c0, c1 = rest[te] - rest[le], deformed[te] - deformed[le]
    twist = np.degrees(np.arctan2(-c1[2], c1[0]) - np.arctan2(-c0[2], c0[0]))
    shift = deformed[loop].mean(axis=0) - rest[loop].mean(axis=0)
    return twist, shift


def test_deform_reports_the_free_mid_section_twisting(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    write_surface(WING, "wing.stl")
    Path("wing.toml").write_text(CASE)
    args = ["deform", "wing.toml", "--set", "tip.tz=0.3", "--set", "tip.ry=0.05"]
    assert main([*args, "-o", "out.stl", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    (mid,) = doc["free_sections"]  # root and tip are section groups: not listed
    assert mid["name"] == "mid-top"
    rest, deformed = read_geometry("wing.stl").points, read_geometry("out.stl").points
    twist, shift = _station_motion(rest, deformed, 1.5)
    assert twist > 15.0  # the pinned height and the straight edge twist it hard
    # the STL file holds float32 coordinates: agreement to their rounding
    assert mid["twist_deg"] == pytest.approx(twist, abs=1e-4)
    np.testing.assert_allclose(mid["translation"], shift, atol=1e-6)
    assert mid["translation_chords"] == pytest.approx(np.linalg.norm(shift), abs=1e-6)
    # the tip's own twist, 0.05 rad, measured the same way, for comparison
    tip_twist, _ = _station_motion(rest, deformed, 3.0)
    assert tip_twist == pytest.approx(np.degrees(0.05), abs=1e-4)
    # the table says it too
    assert main([*args, "-o", "out2.stl"]) == 0
    text = capsys.readouterr().out
    assert "free sections" in text and "mid-top" in text
    assert f"{mid['twist_deg']:+.2f}" in text


def test_a_2d_case_has_no_sections(tmp_path, capsys):
    out = tmp_path / "foil.dat"
    assert main(["deform", str(EXAMPLES / "naca0012.toml"), "-o", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["free_sections"] == []

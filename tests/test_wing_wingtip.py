"""The wingtip generator: path geometry, exact derivatives, exact sections, metrics."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from shapeparam.errors import InputError
from shapeparam.wing.metrics import (
    constrained_preservation,
    similarity_fit,
    unconstrained_preservation,
)
from shapeparam.wing.section_group import rotation
from shapeparam.wing.sections import station_section
from shapeparam.wing.wingtip import DEFAULTS, WingtipGenerator, WingtipPath, wingtip_baseline

cwing_params = st.fixed_dictionaries(
    {
        "span": st.floats(2.8, 4.0),
        "height": st.floats(0.8, 1.5),
        "cant": st.floats(60.0, 110.0),
        "radius": st.floats(0.15, 0.35),
        "tip_twist": st.floats(-8.0, 8.0),
        "tip_taper": st.floats(0.4, 1.2),
        "extension": st.floats(0.3, 1.3),
    }
)
winglet_params = st.fixed_dictionaries(
    {
        "span": st.floats(3.0, 4.5),
        "height": st.floats(0.6, 1.4),
        "cant": st.floats(20.0, 100.0),
        "radius": st.floats(0.15, 0.5),
        "tip_twist": st.floats(-8.0, 8.0),
        "tip_taper": st.floats(0.3, 1.2),
    }
)


@cache
def _generator(kind: str) -> WingtipGenerator:
    wing = wingtip_baseline(kind, n_span=40, n_chord=24)
    return WingtipGenerator(wing, kind).setup()


def _end(path, p, seg):
    return [float(c) for c in path.point(p, seg, 1.0)]


@given(winglet_params)
def test_winglet_path_geometry(p):
    path = WingtipPath("winglet")
    g = np.radians(p["cant"])
    S, H, R = p["span"], p["height"], p["radius"]
    y, z, phi = _end(path, p, 0)
    assert (y, z, phi) == pytest.approx((S - R * np.sin(g), 0.0, 0.0))
    y, z, phi = _end(path, p, 1)
    assert (y, z, phi) == pytest.approx((S, R * (1 - np.cos(g)), g))
    y, z, phi = _end(path, p, 2)
    L1 = (H - R * (1 - np.cos(g))) / np.sin(g)
    assert (y, z, phi) == pytest.approx((S + L1 * np.cos(g), H, g))
    # mid-juncture points are at distance R from the arc centre
    centre = np.array([S - R * np.sin(g), R])
    for u in (0.25, 0.5, 0.75):
        y, z, phi = [float(c) for c in path.point(p, 1, u)]
        assert np.hypot(y - centre[0], z - centre[1]) == pytest.approx(R)
        assert phi == pytest.approx(u * g)


@given(cwing_params)
def test_cwing_path_geometry(p):
    path = WingtipPath("cwing")
    g = np.radians(p["cant"])
    S, H, R, E = p["span"], p["height"], p["radius"], p["extension"]
    if H <= 2 * R:
        return
    L1 = (H - 2 * R) / np.sin(g)
    y2, z2 = S + L1 * np.cos(g), R * (1 - np.cos(g)) + L1 * np.sin(g)
    assert _end(path, p, 2) == pytest.approx([y2, z2, g])
    assert _end(path, p, 3) == pytest.approx([y2 - R * np.sin(g), H, np.pi])
    assert _end(path, p, 4) == pytest.approx([y2 - R * np.sin(g) - E, H, np.pi])
    lengths = [float(x) for x in path.lengths(p)]
    assert lengths == pytest.approx([S - R * np.sin(g), R * g, L1, R * (np.pi - g), E])


@pytest.mark.parametrize("kind,strategy", [("cwing", cwing_params), ("winglet", winglet_params)])
def test_map_jacobian_matches_finite_differences(kind, strategy):
    gen = _generator(kind)

    @given(strategy)
    def check(p):
        if kind == "cwing" and p["height"] <= 2 * p["radius"]:
            return
        x = np.array([p[n] for n in gen.map.inputs])
        J = gen.map.jacobian(x)
        h = 1e-6
        for i in range(x.size):
            e = np.zeros(x.size)
            e[i] = h
            fd = (gen.map.evaluate(x + e) - gen.map.evaluate(x - e)) / (2 * h)
            np.testing.assert_allclose(J[:, i], fd, atol=1e-7)

    check()


@pytest.mark.parametrize("kind,strategy", [("cwing", cwing_params), ("winglet", winglet_params)])
def test_constrained_section_vertices_are_matched_to_1e_9(kind, strategy):
    gen = _generator(kind)

    @given(strategy)
    def check(p):
        if kind == "cwing" and p["height"] <= 2 * p["radius"]:
            return
        res = gen.generate(**p)
        q = gen.design.quantities()
        for g in gen.groups:
            x = np.array([q[n][0] for n in g.inputs])
            np.testing.assert_allclose(res.points[g.vertices], g.positions(x), atol=1e-9)
        assert res.max_residual < 1e-9

    check()


def test_tip_section_sits_on_the_path_end_rolled_over():
    gen = _generator("cwing")
    p = dict(DEFAULTS["cwing"], tip_twist=0.0, tip_taper=1.0, height=1.2, extension=0.9)
    res = gen.generate(**p)
    tip = gen.groups[-1]
    y, z, phi = [float(c) for c in WingtipPath("cwing").point(p, 4, 1.0)]
    assert phi == pytest.approx(np.pi)
    sec = tip.section
    le, te = res.points[sec.le_vertex], res.points[sec.te_vertex]
    np.testing.assert_allclose(le + 0.25 * (te - le), [0.25, y, z], atol=1e-9)
    # rolled by 180 degrees about x: the upper surface now faces down
    up = tip.vertices[tip.rest[:, 2] > 0]
    assert (res.points[up, 2] < z).all()
    np.testing.assert_allclose(
        res.points[tip.vertices],
        tip.pivot + [0, y - tip.pivot[1], z] + (tip.rest - tip.pivot) @ rotation(np.pi, 0, 0).T,
        atol=1e-9,
    )


def test_reference_instance_leaves_the_root_in_place():
    gen = _generator("winglet")
    res = gen.generate()
    root = gen.groups[0]
    np.testing.assert_allclose(res.points[root.vertices], root.rest, atol=1e-12)


@pytest.mark.parametrize("kind", ["winglet", "cwing"])
def test_named_parameter_sensitivities_equal_finite_differences(kind):
    gen = _generator(kind)
    p = gen.parameters()
    gen.generate(**p)
    names = list(gen.parameter_names)
    S = gen.design.sensitivities(names)
    h = 1e-6
    for i, name in enumerate(names):
        pp, pm = dict(p), dict(p)
        pp[name] += h
        pm[name] -= h
        fd = (gen.generate(**pp).points - gen.generate(**pm).points).reshape(-1) / (2 * h)
        np.testing.assert_allclose(S[:, i], fd, atol=1e-6, err_msg=name)
    gen.generate(**p)


def test_preservation_at_the_reference_instance():
    gen = _generator("cwing")
    gen.generate()
    pres = gen.preservation()
    for c in pres["constrained"]:
        assert c.pinned_max_pct < 1e-7
    assert pres["tip"].max_pct < pres["tip_midway"].max_pct < 2.0
    assert all(u.rms_pct <= u.max_pct for u in pres["unconstrained"])


def test_pilot_vertex_is_on_the_inboard_face_of_the_vertical_surface():
    gen = _generator("cwing")
    res = gen.generate()
    group, v = gen.pilot_vertex()
    assert gen.wing.points[v, 2] > 0  # upper surface of the baseline section...
    tip = next(g for g in gen.groups if gen.station_of[g.name] == (2, 0.5))
    assert group is tip
    pts = res.points[tip.vertices]
    assert res.points[v, 1] < pts[:, 1].mean()  # ...which faces inboard (-y) once rolled up
    S = gen.pilot_sensitivity(group, v)
    np.testing.assert_allclose(S[v], np.eye(3), atol=1e-9)  # a pinned vertex follows its target


def test_crowded_stations_are_dropped_on_coarse_lattices():
    wing = wingtip_baseline("cwing", n_span=30, n_chord=16)
    coarse = WingtipGenerator(wing, "cwing", lattice_shape=(4, 12, 3))
    coarse.select_sections()
    assert coarse.dropped
    keep_all = WingtipGenerator(wing, "cwing", lattice_shape=(4, 12, 3), min_spacing=0.0)
    secs = keep_all.select_sections()
    assert not keep_all.dropped and len(secs) == len(keep_all.station_spec)
    ys = [y for _, y in coarse.select_sections()]
    assert min(np.diff(ys)) >= 0.7 * coarse.knot_spacing()


def test_parameter_validation_names_the_parameter():
    gen = WingtipGenerator(wingtip_baseline("cwing", n_span=20, n_chord=16), "cwing")
    with pytest.raises(InputError, match="height"):
        gen.parameters(height=0.5, radius=0.3)
    with pytest.raises(InputError, match="cant"):
        gen.parameters(cant=180.0)
    with pytest.raises(InputError, match="span"):
        gen.parameters(span=0.1)
    with pytest.raises(InputError, match="unknown wingtip parameter"):
        gen.parameters(sweep=3.0)
    winglet = WingtipGenerator(wingtip_baseline("winglet", n_span=20, n_chord=16), "winglet")
    with pytest.raises(InputError, match="extension"):
        winglet.parameters(extension=1.0)


angles = st.floats(-np.pi, np.pi)


@given(
    st.floats(0.3, 3.0), angles, angles, angles, st.lists(st.floats(-1, 1), min_size=3, max_size=3)
)
def test_similarity_fit_recovers_a_similarity(s, a, b, c, t):
    sec = station_section(_generator("cwing").wing, 5)
    P = _generator("cwing").wing.points[sec.loop]
    R = rotation(a, b, c)
    Q = s * P @ R.T + t
    s2, R2, t2 = similarity_fit(P, Q)
    np.testing.assert_allclose(t2, t, atol=1e-9)
    assert s2 == pytest.approx(s)
    np.testing.assert_allclose(R2, R, atol=1e-9)
    rest = _generator("cwing").wing.points
    moved = rest.copy()
    moved[sec.loop] = Q
    u = unconstrained_preservation(sec, rest, moved)
    assert u.max_pct < 1e-9 and u.chord == pytest.approx(s)


def test_constrained_metric_is_zero_for_the_exact_transform_and_sees_a_bump():
    gen = _generator("winglet")
    g = gen.groups[3]
    x = np.array([0.1, 0.2, 0.3, 0.4, 0.1, 0.0, 0.8])
    rest = gen.wing.points
    moved = rest.copy()
    moved[g.section.loop] = g.apply(x, rest[g.section.loop])
    c = constrained_preservation(g, x, rest, moved)
    assert c.max_pct < 1e-12 and c.pinned_max_pct < 1e-12
    other = np.setdiff1d(g.section.loop, g.vertices)[0]
    moved[other, 2] += 0.008  # 1 % of the 0.8 chord
    c = constrained_preservation(g, x, rest, moved)
    assert c.max_pct == pytest.approx(1.0) and c.pinned_max_pct < 1e-12

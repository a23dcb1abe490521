"""Standard wing parameters: exact derivatives, and values that come back when measured."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.core.design import Design
from shapeparam.errors import InputError
from shapeparam.wing.baseline import straight_wing
from shapeparam.wing.parameters import WingParameters, measure_planform, straight_edge
from shapeparam.wing.section_group import SectionGroup, add_section_group
from shapeparam.wing.sections import station_section

WING = straight_wing(n_span=21, n_chord=24, semispan=4.0)
STATIONS = (0, 5, 10, 15, 20)
LE = WING.metadata["leading_edge"]
TE = WING.metadata["trailing_edge"]

planforms = st.fixed_dictionaries(
    {
        "span": st.floats(3.0, 5.0),
        "sweep": st.floats(-10.0, 35.0),
        "taper": st.floats(0.3, 1.2),
        "chord": st.floats(0.7, 1.3),
        "twist_root": st.floats(-3.0, 3.0),
        "twist_tip": st.floats(-8.0, 4.0),
        "dihedral": st.floats(-5.0, 10.0),
    }
)


@cache
def _design() -> tuple[Design, list[SectionGroup], WingParameters]:
    lo, hi = WING.bounds
    pad = np.array([0.1, 0.05, 0.1])
    model = sp.ShapeModel(
        WING, sp.Lattice(lo - pad, hi - lo + 2 * pad, (4, 10, 3)), energy="laplacian"
    )
    design = Design(model)
    groups = [add_section_group(design, station_section(WING, k), thickness=True) for k in STATIONS]
    wp = design.add(WingParameters(groups))
    return design, groups, wp


def test_inputs_and_baseline_defaults():
    design, groups, wp = _design()
    d = wp.defaults()
    assert d["span"] == pytest.approx(4.0) and d["chord"] == pytest.approx(1.0)
    assert d["taper"] == 1.0 and d["sweep"] == 0.0
    assert "twist@station-10" in wp.inputs and "thickness@station-10" in wp.inputs
    # the baseline values reproduce the identity transform of every group
    X = design.targets(d)
    for g in groups:
        np.testing.assert_allclose(X[g.name], g.rest.reshape(-1), atol=1e-14)


@given(planforms, st.floats(-5, 5), st.floats(0.6, 1.4), st.floats(0.7, 1.3))
def test_map_jacobian_matches_finite_differences(p, twist_mid, chord_mid, thick_tip):
    _, _, wp = _design()
    base = wp.defaults()
    base.update(p)
    base["twist@station-10"] = twist_mid
    base["chord@station-10"] = chord_mid
    base["thickness_tip"] = thick_tip
    x = np.array([base[n] for n in wp.inputs])
    J = wp.jacobian(x)
    h = 1e-6
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        fd = (wp.evaluate(x + e) - wp.evaluate(x - e)) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, atol=1e-7)


@given(planforms)
def test_planform_comes_back_when_measured_on_the_deformed_surface(p):
    design, groups, wp = _design()
    res = design.solve({**wp.defaults(), **p})
    assert res.max_residual < 1e-9
    m = measure_planform(res.points, groups[0], groups[-1])
    for key in ("span", "sweep", "dihedral", "twist_root", "twist_tip"):
        assert m[key] == pytest.approx(p[key], abs=1e-8), key
    assert m["taper"] == pytest.approx(p["taper"], rel=1e-9)
    assert m["chord_root"] == pytest.approx(p["chord"], rel=1e-9)


def test_intermediate_constrained_sections_follow_the_linear_laws():
    design, groups, wp = _design()
    p = {
        **wp.defaults(),
        "span": 4.5,
        "sweep": 25.0,
        "taper": 0.4,
        "chord": 1.2,
        "twist_root": 2.0,
        "twist_tip": -6.0,
        "dihedral": 0.0,
        "twist@station-10": 1.5,
    }
    res = design.solve(p)
    P = res.points
    for k, _g in zip(STATIONS, groups):
        eta = k / 20
        loop = WING.sections[f"station-{k}"]
        le, te = P[loop[LE]], P[loop[TE]]
        chord = te - le
        twist = np.degrees(np.arctan2(-chord[2], chord[0]))
        expect = 2.0 + (-6.0 - 2.0) * eta + (1.5 if k == 10 else 0.0)
        assert twist == pytest.approx(expect, abs=1e-8)
        assert np.linalg.norm(chord) == pytest.approx(1.2 * (1 + (0.4 - 1) * eta), rel=1e-9)
        qc = le + 0.25 * chord
        assert qc[1] == pytest.approx(4.5 * eta, abs=1e-9)
        assert qc[0] - 0.25 == pytest.approx(4.5 * eta * np.tan(np.radians(25.0)), abs=1e-9)


def test_thickness_scale_changes_thickness_not_chord():
    design, groups, wp = _design()
    res = design.solve({**wp.defaults(), "thickness_tip": 1.5})
    tip = groups[-1]
    z0 = tip.rest[:, 2]
    z1 = res.points[tip.vertices, 2]
    np.testing.assert_allclose(z1, 1.5 * z0, atol=1e-9)
    np.testing.assert_allclose(res.points[tip.vertices, 0], tip.rest[:, 0], atol=1e-9)
    mid = groups[2]
    np.testing.assert_allclose(res.points[mid.vertices, 2], 1.25 * mid.rest[:, 2], atol=1e-9)


def test_named_parameter_surface_derivatives_equal_finite_differences():
    design, _, wp = _design()
    p = {
        **wp.defaults(),
        "span": 4.4,
        "sweep": 15.0,
        "taper": 0.6,
        "chord": 1.0,
        "twist_root": 1.0,
        "twist_tip": -3.0,
        "dihedral": 4.0,
    }
    design.solve(p)
    names = ["span", "sweep", "taper", "twist_tip", "dihedral", "thickness_tip", "chord@station-15"]
    S = design.sensitivities(names)
    h = 1e-6
    for i, name in enumerate(names):
        xp, xm = dict(p), dict(p)
        xp[name] = design.values[name] + h
        xm[name] = design.values[name] - h
        fd = (design.solve(xp).points - design.solve(xm).points).reshape(-1) / (2 * h)
        np.testing.assert_allclose(S[:, i], fd, atol=2e-7, err_msg=name)
    design.solve(p)


def test_straight_edge_is_linear_and_zero_on_a_straight_line():
    loops = [WING.sections[f"station-{k}"] for k in range(0, 21, 2)]
    verts = [loop[LE] for loop in loops]
    c = straight_edge(WING, verts, name="le")
    assert c.linear
    c.bind(WING)
    P = WING.points[verts]
    np.testing.assert_allclose(c.value(P), 0.0, atol=1e-15)
    bent = P.copy()
    bent[3, 2] += 0.1
    assert np.abs(c.value(bent)).max() == pytest.approx(0.1)
    # any affine image of the straight line also satisfies it
    A = np.array([[1.0, 0.2, 0.1], [0.0, 0.9, -0.3], [0.4, 0.1, 1.1]])
    np.testing.assert_allclose(c.value(P @ A.T + [1, 2, 3]), 0.0, atol=1e-13)


@pytest.mark.parametrize("slide", [False, True], ids=["fixed-fractions", "collinearity"])
def test_planform_with_root_and_tip_only_and_straight_edges(slide):
    """Fig. 8a: root pinned, tip scaled/translated, straight LE and TE in between."""
    lo, hi = WING.bounds
    pad = np.array([0.1, 0.05, 0.1])
    model = sp.ShapeModel(
        WING, sp.Lattice(lo - pad, hi - lo + 2 * pad, (4, 8, 3)), energy="laplacian"
    )
    design = Design(model)
    groups = [add_section_group(design, station_section(WING, k)) for k in (0, 20)]
    design.add(WingParameters(groups, per_section=False))
    for pos, tag in ((LE, "le"), (TE, "te")):
        verts = [WING.sections[f"station-{k}"][pos] for k in range(0, 21, 4)]
        edge = straight_edge(WING, verts, name=f"straight-{tag}", slide=slide)
        model.add(edge, target=0.0 if slide else None)  # collinearity: offsets 0
    assert model["straight-le"].linear is not slide
    res = design.solve({"sweep": 20.0, "taper": 0.5, "span": 4.5})
    assert res.max_residual < 1e-9
    m = measure_planform(res.points, groups[0], groups[1])
    assert m["sweep"] == pytest.approx(20.0, abs=1e-8)
    assert m["taper"] == pytest.approx(0.5, rel=1e-9)
    for pos in (LE, TE):
        line = res.points[[WING.sections[f"station-{k}"][pos] for k in range(0, 21, 4)]]
        d = line[-1] - line[0]
        off = np.cross(line - line[0], d / np.linalg.norm(d))
        assert np.abs(off).max() < 1e-9


def test_validation():
    g = SectionGroup("a", [0, 1], [[0.0, 0, 0], [1.0, 0, 0]], [0.25, 0, 0])
    with pytest.raises(InputError, match="at least two"):
        WingParameters([g])
    g2 = SectionGroup("b", [2, 3], [[0.0, 0, 0], [1.0, 0, 0]], [0.25, 0, 0])
    with pytest.raises(InputError, match="distinct span"):
        WingParameters([g, g2], chord=1.0)
    with pytest.raises(InputError, match="pass `chord`"):
        WingParameters([g, SectionGroup("c", [4, 5], [[0.0, 1, 0], [1.0, 1, 0]], [0.25, 1, 0])])
    with pytest.raises(InputError, match="at least 3"):
        straight_edge(WING, [0, 1])

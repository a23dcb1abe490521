"""Why the elastic C-wing's free tip section differs from the Laplacian's (docs/wingtip.md).

Linear elasticity is invariant under translations and *infinitesimal* rotations only: a rigid
rotation by ``θ`` about ``x`` has the small-strain tensor ``diag(0, cos θ − 1, cos θ − 1)`` and costs
``4 (λ + μ) (1 − cos θ)² V``.  The C-wing's extension is rolled by 180°, where that is largest; its
free section between two constrained ones loses thickness under the elastic energy, and the two
energies agree once that span is constrained too (the paper: ambiguity is what separates them).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

import shapeparam as sp
from shapeparam.lattice.energies import ElasticEnergy, lame_parameters
from shapeparam.wing.metrics import similarity_fit
from shapeparam.wing.section_group import rotation
from shapeparam.wing.sections import station_section
from shapeparam.wing.wingtip import STATIONS, WingtipGenerator, wingtip_baseline


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.45, -0.4])
@pytest.mark.parametrize("theta", [0.05, 1.0, np.pi / 2, np.pi])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_elastic_energy_of_a_finite_rigid_rotation(nu, theta, axis):
    # a non-uniform rest lattice (clamped cubic knots crowd the controls towards the faces)
    lengths = np.array([1.2, 5.0, 0.3])
    lattice = sp.Lattice([0.3, -1.0, 0.2], lengths, (4, 9, 3))
    X = lattice.control_grid.reshape(-1, 3)
    angles = [0.0, 0.0, 0.0]
    angles[axis] = theta
    R = rotation(*angles)
    Y = X - X.mean(axis=0)
    D = (Y @ R.T - Y).reshape(-1)
    K = ElasticEnergy(youngs_modulus=2.5, poisson_ratio=nu).part_matrix(lattice)
    lam, mu = lame_parameters(2.5, nu)
    expected = 4.0 * (lam + mu) * (1.0 - np.cos(theta)) ** 2 * float(np.prod(lengths))
    assert D @ K @ D == pytest.approx(expected, rel=1e-10, abs=1e-14)


def _thickness_ratio(wing, name, points):
    sec = station_section(wing, name)
    P, Q = wing.points[sec.loop], points[sec.loop]
    s, R, t = similarity_fit(P, Q)
    back = ((Q - t) @ R) / s
    return float(np.ptp(back[:, 2]) / np.ptp(P[:, 2]))


@cache
def _reference(energy: str, extra_station: bool):
    wing = wingtip_baseline("cwing", n_span=85, n_chord=40)
    options = {}
    if extra_station:
        options = {"stations": (*STATIONS["cwing"], (4, 0.75)), "min_spacing": 0.55}
    gen = WingtipGenerator(wing, "cwing", energy=energy, **options).setup()
    result = gen.generate()
    assert result.max_residual < 1e-9
    pres = gen.preservation()
    assert gen.model is not None
    mid = pres["tip_midway"]
    return {
        "mid_section": mid.section,
        "mid": mid.max_pct,
        "thickness": _thickness_ratio(wing, mid.section, gen.model.points),
        "worst_free": max(p.max_pct for p in pres["unconstrained"]),
        "tip_roll": float(np.degrees(gen.group_transform(gen.groups[-1])[3])),
    }


def test_elastic_collapses_the_free_section_between_the_rolled_extension_sections():
    lap, el = _reference("laplacian", False), _reference("elastic", False)
    assert lap["mid_section"] == el["mid_section"]
    assert el["tip_roll"] == pytest.approx(180.0, abs=1e-9)  # the extension is upside down
    # the deviation is a loss of thickness, not of chord or camber: under the elastic energy the
    # free section keeps less than half its thickness, under the Laplacian within 2 %
    assert el["thickness"] < 0.5
    assert abs(lap["thickness"] - 1.0) < 0.02
    # a 12 %-thick section losing (1 - ratio) of its thickness deviates by about half that loss
    assert el["mid"] == pytest.approx(100 * 0.12 * (1 - el["thickness"]) / 2, rel=0.15)
    assert lap["mid"] < 0.5 < 2.0 < el["mid"]


def test_energies_agree_once_the_extension_span_is_constrained():
    lap, el = _reference("laplacian", True), _reference("elastic", True)
    assert lap["mid_section"] == el["mid_section"]
    for r in (lap, el):
        assert abs(r["thickness"] - 1.0) < 0.02
        assert r["worst_free"] < 0.5
    assert abs(lap["mid"] - el["mid"]) < 1e-3
    assert abs(lap["worst_free"] - el["worst_free"]) < 1e-2


def _demo(tmp_path, name, *extra):
    import json

    from shapeparam.cli import main

    out = tmp_path / name
    args = ["demo", "wingtip", "--out", str(out), "--energy", "elastic", "--n-span", "85"]
    args += ["--n-chord", "16", "--no-pictures", "--no-family", "--repeat", "1", *extra]
    assert main(args) == 0
    return json.loads((out / "wingtip-cwing-report.json").read_text())


def test_the_demo_takes_the_extra_station(tmp_path, capsys):
    plain = _demo(tmp_path, "plain")
    extra = _demo(tmp_path, "extra", "--station", "4:0.75", "--min-spacing", "0.55")
    assert len(extra["setup"]["sections"]) == len(plain["setup"]["sections"]) + 2
    assert [4, 0.75] not in extra["setup"]["dropped_stations"]
    assert extra["options"]["min_spacing"] == 0.55
    assert plain["instance"]["tip_midway"]["max_pct"] > 2.0
    assert extra["instance"]["tip_midway"]["max_pct"] < 0.5


@pytest.mark.parametrize("bad", ["4", "x:0.5", "4:half"])
def test_the_demo_rejects_a_bad_station(tmp_path, capsys, bad):
    from shapeparam.cli import main

    code = main(["demo", "wingtip", "--out", str(tmp_path), "--station", bad, "--repeat", "1"])
    assert code == 2
    assert "SEGMENT:FRACTION" in capsys.readouterr().err

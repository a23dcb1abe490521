"""`shapeparam demo wing-parameters` (paper Fig. 8): each parameter comes back when measured.

The measurements here are made in the test, from the deformed leading- and trailing-edge
vertices of the constrained sections, not with the library's own measuring function.
"""

from __future__ import annotations

import json
from functools import cache

import numpy as np
import pytest
from _support import FigureCapture, assert_png_picture

from shapeparam.cli import main
from shapeparam.demos.wing_parameters import SHOWN, run

ASKED = {"twist": -7.0, "sweep": 25.0, "dihedral": 6.0, "taper": 0.45, "span": 3.9}


@cache
def _study():
    return run(ASKED, n_span=21, n_chord=24, semispan=3.0, lattice=(4, 8, 3), n_groups=5)


def _edges(points, group):
    sec = group.section
    return points[sec.le_vertex], points[sec.te_vertex]


def _measure(points, groups):
    """Span, sweep, dihedral, taper and tip twist from the root and tip section edges."""
    (le0, te0), (le1, te1) = _edges(points, groups[0]), _edges(points, groups[-1])
    q0, q1 = le0 + 0.25 * (te0 - le0), le1 + 0.25 * (te1 - le1)
    d = q1 - q0
    dihedral = np.arctan2(d[2], d[1])
    # the tip chord seen in the plane of the section rolled by the dihedral
    c = te1 - le1
    up = np.array([0.0, -np.sin(dihedral), np.cos(dihedral)])
    return {
        "span": d[1],
        "sweep": np.degrees(np.arctan2(d[0], d[1])),
        "dihedral": np.degrees(dihedral),
        "taper": np.linalg.norm(te1 - le1) / np.linalg.norm(te0 - le0),
        "twist": np.degrees(np.arctan2(-(c @ up), c[0])),
        "root_twist": np.degrees(np.arctan2(-(te0 - le0)[2], (te0 - le0)[0])),
    }


@pytest.mark.parametrize("name", list(SHOWN))
def test_each_parameter_alone_is_met_and_the_others_stay_at_baseline(name):
    study = _study()
    groups = study["setup"]["groups"]
    inst = study["instances"][name]
    assert inst["max_residual"] < 1e-10
    m = _measure(inst["points"], groups)
    baseline = {"span": 3.0, "sweep": 0.0, "dihedral": 0.0, "taper": 1.0, "twist": 0.0}
    assert m["root_twist"] == pytest.approx(0.0, abs=1e-9)
    for key, base in baseline.items():
        want = ASKED[name] if key == name else base
        assert m[key] == pytest.approx(want, abs=1e-9), key


def test_all_five_at_once():
    study = _study()
    m = _measure(study["instances"]["all"]["points"], study["setup"]["groups"])
    for key, want in ASKED.items():
        assert m[key] == pytest.approx(want, abs=1e-9), key
    assert m["root_twist"] == pytest.approx(0.0, abs=1e-9)


def test_intermediate_sections_follow_the_linear_laws():
    study = _study()
    groups = study["setup"]["groups"]
    y = np.array([g.pivot[1] for g in groups])
    eta = (y - y[0]) / (y[-1] - y[0])
    twist = study["instances"]["twist"]["points"]
    taper = study["instances"]["taper"]["points"]
    for g, e in zip(groups, eta):
        le, te = _edges(twist, g)
        c = te - le
        assert np.degrees(np.arctan2(-c[2], c[0])) == pytest.approx(e * ASKED["twist"], abs=1e-9)
        le, te = _edges(taper, g)
        assert np.linalg.norm(te - le) == pytest.approx(1 + (ASKED["taper"] - 1) * e, abs=1e-10)


def test_report_matches_the_measurement():
    from shapeparam.demos.wing_parameters import report

    study = _study()
    rep = report(study)
    assert set(rep) == {*SHOWN, "all"}
    for name, r in rep.items():
        assert r["max_error_asked"] < 1e-9 and r["max_drift_others"] < 1e-9
        m = _measure(study["instances"][name]["points"], study["setup"]["groups"])
        assert r["measured"]["sweep"] == pytest.approx(m["sweep"], abs=1e-12)
        assert r["measured"]["twist_tip"] == pytest.approx(m["twist"], abs=1e-12)
        # tip shift of the quarter chord = span * tan(sweep)
        assert r["measured"]["sweep_shift"] == pytest.approx(
            m["span"] * np.tan(np.radians(m["sweep"])), abs=1e-9
        )
    # a planform change between root and tip keeps the edges nearly straight; a free station
    # of the coarse lattice may bow a little, and the report says how much
    assert rep["sweep"]["edge_deviation"] < 0.02
    assert rep["span"]["edge_deviation"] < 1e-9


def test_command_writes_the_figure_and_the_report(tmp_path, monkeypatch, capsys):
    capture = FigureCapture(monkeypatch)
    out = tmp_path / "wp"
    args = ["demo", "wing-parameters", "--out", str(out), "--n-span", "21", "--n-chord", "24"]
    args += ["--semispan", "3", "--lattice", "4x8x3", "--span", "3.9", "--taper", "0.45"]
    args += ["--twist", "-7", "--sweep", "25", "--dihedral", "6", "--dpi", "50"]
    assert main(args) == 0
    assert_png_picture(out / "wing-parameters.png")
    doc = json.loads((out / "wing-parameters-report.json").read_text())
    assert doc["baseline"]["span"] == pytest.approx(3.0)
    for name in SHOWN:
        key = SHOWN[name][0]
        inst = doc["instances"][name]
        assert inst["asked"] == {key: ASKED[name]}
        assert inst["measured"][key] == pytest.approx(ASKED[name], abs=1e-9)
    assert "twist_tip" in (out / "wing-parameters.txt").read_text()
    assert "twist_tip" in capsys.readouterr().out
    # one panel per parameter plus "all", each with the baseline dashed under the instance
    fig = capture.figures["wing-parameters.png"]
    assert len(fig.axes) == 6
    study = _study()
    for ax, name in zip(fig.axes, (*SHOWN, "all")):
        styles = [line.get_linestyle() for line in ax.lines]
        assert styles.count("--") == 1 and styles.count("-") == 1, name
        assert name in ax.get_title()
    # the twist panel draws the tip section: the dashed one is the baseline's x-z loop
    tip = study["setup"]["groups"][-1].section.loop
    wing = study["setup"]["wing"]
    dashed = next(line for line in fig.axes[0].lines if line.get_linestyle() == "--")
    np.testing.assert_allclose(dashed.get_xydata()[:-1], wing.points[tip][:, [0, 2]], atol=1e-12)


@pytest.mark.parametrize(
    "extra, fragment",
    [
        (["--groups", "30"], "--groups"),
        (["--n-chord", "23"], "--n-chord"),
        (["--taper", "0"], "--taper"),
        (["--lattice", "4x8"], "--lattice"),
    ],
)
def test_command_rejects_bad_options(tmp_path, capsys, extra, fragment):
    args = ["demo", "wing-parameters", "--out", str(tmp_path), "--n-span", "21"]
    assert main(args + ["--n-chord", "24", *extra] if "--n-chord" not in extra else args + extra)
    err = capsys.readouterr().err
    assert fragment in err
    assert not (tmp_path / "wing-parameters.png").exists()

"""``shapeparam demo nonlinear``: the demonstrations hold what they claim; the CLI writes them."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from _support import FigureCapture, assert_png_picture, drawn

from shapeparam.demos.nonlinear_cases import airfoil_case, lofted_wing, volume_case, wing_case


def test_volume_case_holds_the_volume_the_free_solve_changes():
    case = volume_case(subdivisions=2, lattice=(4, 4, 4))
    num = case.numbers
    assert num["volume_relative_error"] <= 1e-10
    assert abs(num["unconstrained_volume_change"]) > 0.02
    assert num["pull_fraction_of_length"] > 0.3  # "a long way"
    g = case.model.geometry
    rest = trimesh.Trimesh(g.points, g.faces, process=False).volume
    moved = trimesh.Trimesh(case.model.points, g.faces, process=False).volume
    assert abs(moved - rest) <= 1e-10 * rest
    assert np.abs(case.model.points - g.points).max() > 0.5


def test_airfoil_case_holds_area_and_angle_and_checks_its_sensitivities():
    case = airfoil_case(n=81, lattice=(10, 5))
    num = case.numbers
    assert num["area_relative_error"] <= 1e-10 and num["te_angle_relative_error"] <= 1e-10
    assert abs(num["unconstrained_area_change"]) > 0.02
    assert abs(num["unconstrained_te_angle_deg"] - num["rest_te_angle_deg"]) > 0.5
    assert num["sensitivity_fd_max_relative_error"] <= 1e-5


def shoelace(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def wedge(points: np.ndarray, k: int) -> float:
    """Angle between the last ``k`` segments' chords of the upper and lower surfaces."""
    n = len(points)
    a, b = points[k] - points[0], points[n - 1 - k] - points[n - 1]
    return float(np.arccos(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))))


def test_airfoil_case_checked_with_independent_formulas():
    """Area by the shoelace formula, the wedge angle from the vertices, the camber from the
    solved surface — not from the demo's own constraint code or its inputs."""
    import shapeparam as sp

    case = airfoil_case(n=81, lattice=(10, 5))
    num = case.numbers
    rest, solved, free = case.model.geometry.points, case.model.points, case.free.points
    k = num["wedge_vertices"]
    assert abs(shoelace(solved) - shoelace(rest)) <= 1e-10 * shoelace(rest)
    assert abs(wedge(solved, k) - wedge(rest, k)) <= 1e-10 * wedge(rest, k)
    assert abs(shoelace(free) - shoelace(rest)) > 0.02 * shoelace(rest)  # it would change
    assert abs(np.degrees(wedge(free, k) - wedge(rest, k))) > 0.5
    assert num["area"] == pytest.approx(shoelace(solved), rel=1e-12)
    assert np.radians(num["te_angle_deg"]) == pytest.approx(wedge(solved, k), rel=1e-12)
    for x, du, dl in num["moves"]:  # the mean line at each station rose as asked
        iu, il = sp.airfoil.station(case.model.geometry, x)
        camber = (solved[iu, 1] + solved[il, 1] - rest[iu, 1] - rest[il, 1]) / 2
        assert camber == pytest.approx((du + dl) / 2, abs=1e-12)
        assert solved[iu, 1] - solved[il, 1] == pytest.approx(
            rest[iu, 1] - rest[il, 1] + du - dl, abs=1e-12
        )


def test_lofted_wing_is_closed_and_outward():
    wing = lofted_wing(n_section=21, n_span=5)
    m = trimesh.Trimesh(wing.points, wing.faces, process=False)
    assert m.is_watertight and m.is_winding_consistent and m.volume > 0
    le = wing.points[wing.metadata["leading_edge"]]
    assert np.allclose(le[:, 2], 0.0) and np.all(np.diff(le[:, 1]) > 0)


def test_wing_case_keeps_the_leading_edge_straight():
    num = wing_case().numbers
    assert num["le_max_offset"] <= 1e-10
    assert num["unconstrained_le_max_offset"] > 1e-2


def test_cli_writes_figures_and_reports(tmp_path, monkeypatch):
    from click.testing import CliRunner

    import shapeparam.demos.nonlinear as demo
    from shapeparam.cli import cli

    capture = FigureCapture(monkeypatch)
    solved = []
    run_all = demo.run_all
    monkeypatch.setattr(demo, "run_all", lambda quick: solved.extend(run_all(quick)) or solved)
    out = tmp_path / "nl"
    result = CliRunner().invoke(cli, ["demo", "nonlinear", "--quick", "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("volume", "airfoil", "wing", "convergence"):
        assert_png_picture(out / f"nonlinear-{name}.png")
    # the airfoil picture draws the baseline, the free and the constrained solutions computed
    airfoil = next(c for c in solved if c.name == "airfoil")
    lines = capture.lines("nonlinear-airfoil.png")
    for pts in (airfoil.model.geometry.points, airfoil.free.points, airfoil.model.points):
        assert drawn(lines, pts)
    report = json.loads((out / "report.json").read_text())
    assert set(report["cases"]) == {"volume", "airfoil", "wing"}
    assert report["cases"]["volume"]["volume_relative_error"] <= 1e-10
    assert "| (a) ellipsoid" in (out / "report.md").read_text()

"""``shapeparam demo nonlinear``: the demonstrations hold what they claim; the CLI writes them."""

from __future__ import annotations

import json

import numpy as np
import trimesh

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
    assert num["mean_camber_change"] > 0.03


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


def test_cli_writes_figures_and_reports(tmp_path):
    from click.testing import CliRunner

    from shapeparam.cli import cli

    out = tmp_path / "nl"
    result = CliRunner().invoke(cli, ["demo", "nonlinear", "--quick", "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("volume", "airfoil", "wing", "convergence"):
        png = out / f"nonlinear-{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = json.loads((out / "report.json").read_text())
    assert set(report["cases"]) == {"volume", "airfoil", "wing"}
    assert report["cases"]["volume"]["volume_relative_error"] <= 1e-10
    assert "| (a) ellipsoid" in (out / "report.md").read_text()

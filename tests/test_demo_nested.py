"""``shapeparam demo nested-lattice`` (paper Fig. 1b): it runs, meets its targets, stays smooth."""

from __future__ import annotations

import json

from click.testing import CliRunner

from shapeparam.cli import cli


def test_the_demo_writes_its_figure_and_meets_its_targets(tmp_path):
    out = tmp_path / "fig1b"
    result = CliRunner().invoke(
        cli, ["demo", "nested-lattice", "--out", str(out), "--points", "81"]
    )
    assert result.exit_code == 0, result.output
    report = json.loads((out / "report.json").read_text())
    assert report["max_residual"] < 1e-12
    assert report["energy"] > 0
    assert report["child_own_max_move"] > 0 and report["parent_max_move"] > 0
    # the local lattice's own detail vanishes on its boundary: no visible jump there
    assert report["max_jump_at_child_boundary"] < 0.1 * report["child_own_max_move"]
    png = (out / "fig1b-nested-lattice.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000

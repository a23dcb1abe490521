"""``shapeparam bench`` runs end to end on a scaled-down problem set."""

from __future__ import annotations

import json

from _support import assert_png_picture

from shapeparam.cli import main


def test_bench_smoke(tmp_path):
    png = tmp_path / "bench.png"
    report = tmp_path / "bench.json"
    code = main(
        [
            "bench",
            "--scale",
            "0.02",
            "--repeat",
            "2",
            "-p",
            "airfoil",
            "--plot",
            str(png),
            "--json",
            str(report),
        ]
    )
    assert code == 0
    assert_png_picture(png)
    results = json.loads(report.read_text())["results"]
    assert {r["config"] for r in results} >= {"lattice-elastic"}
    for r in results:
        assert r["error"] is None, r
        assert r["residual"] < 1e-6, r

"""``shapeparam demo airfoil`` end to end on a small airfoil."""

from __future__ import annotations

import json

from _support import assert_png_picture

from shapeparam.cli import main


def test_demo_airfoil_writes_every_promised_file(tmp_path):
    out = tmp_path / "airfoil"
    code = main(
        [
            "demo",
            "airfoil",
            "--out",
            str(out),
            "--points",
            "61",
            "--coarse",
            "5x4",
            "--fine",
            "10x6",
        ]
    )
    assert code == 0
    expected = {
        "fig3-least-squares.png",
        "fig5-laplacian.png",
        "fig6-elastic.png",
        "fig7-ambiguity.png",
        "sensitivity.png",
        "report.md",
        "report.json",
    }
    assert expected <= {p.name for p in out.iterdir()}
    for name in expected:
        if name.endswith(".png"):
            assert_png_picture(out / name)
    report = json.loads((out / "report.json").read_text())
    assert len(report["cases"]) == 6
    assert all(c["max_residual"] < 1e-12 for c in report["cases"])
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_demo_airfoil_rejects_a_3d_lattice(tmp_path):
    assert main(["demo", "airfoil", "--out", str(tmp_path), "--coarse", "4x4x4"]) != 0

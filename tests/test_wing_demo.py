"""`shapeparam demo wingtip` end to end on a small wing: every promised file is written."""

from __future__ import annotations

import json

import meshio
import numpy as np
import pytest
import trimesh
from _support import assert_png_picture

from shapeparam.cli import main


@pytest.mark.parametrize("kind", ["cwing", "winglet"])
def test_demo_writes_every_file(tmp_path, kind, capsys):
    out = tmp_path / "out"
    args = [
        "demo",
        "wingtip",
        "--kind",
        kind,
        "--out",
        str(out),
        "--n-span",
        "24",
        "--n-chord",
        "16",
        "--lattice",
        "4x12x3",
        "--repeat",
        "3",
    ]
    if kind == "cwing":
        args += ["--extension", "0.9", "--tip-twist", "-2"]
    assert main(args) == 0
    stem = f"wingtip-{kind}"
    report = json.loads((out / f"{stem}-report.json").read_text())
    promised = {
        f"{stem}.stl",
        f"{stem}.obj",
        f"{stem}-sensitivity.vtu",
        f"{stem}-instance.png",
        f"{stem}-family.png",
        f"{stem}-preservation.png",
        f"{stem}-sensitivity.png",
        f"{stem}-report.json",
    }
    assert set(report["files"]) == promised
    for name in promised:
        assert (out / name).stat().st_size > 0, name
    for name in promised:
        if name.endswith(".png"):
            assert_png_picture(out / name)
    # the surface files are the deformed wing, vertex for vertex
    obj = trimesh.load(out / f"{stem}.obj", process=False)
    assert obj.vertices.shape == (24 * 16, 3)
    vtu = meshio.read(out / f"{stem}-sensitivity.vtu")
    np.testing.assert_allclose(vtu.points, obj.vertices, atol=1e-12)
    sens = vtu.point_data["sensitivity"]
    v = report["sensitivity"]["vertex"]
    assert sens[v] == pytest.approx(1.0, abs=1e-8)  # the pilot point moves with its target
    # the report holds what the terminal table shows
    assert report["instance"]["max_residual"] < 1e-9
    assert report["deformation_ms"]["n"] == 3
    assert len(report["family"]) == 6
    if kind == "cwing":
        assert report["parameters"]["extension"] == 0.9
    text = capsys.readouterr().out
    assert "set-up" in text and "preservation" in text


def test_demo_rejects_bad_options(tmp_path):
    assert (
        main(["demo", "wingtip", "--kind", "winglet", "--out", str(tmp_path), "--extension", "1.0"])
        != 0
    )
    assert (
        main(
            [
                "demo",
                "wingtip",
                "--out",
                str(tmp_path),
                "--n-span",
                "20",
                "--n-chord",
                "16",
                "--height",
                "0.2",
                "--pictures",
                "--repeat",
                "1",
            ]
        )
        != 0
    )

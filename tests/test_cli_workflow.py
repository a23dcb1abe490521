"""``shapeparam inspect / deform / sensitivities / plot`` end to end on small files.

Each command runs through :func:`shapeparam.cli.main` (the console script) and its outputs are
read back with the io readers and checked against what they must satisfy: the targets met on
the written surface, sensitivities equal to finite differences of two ``deform`` runs, inputs
left untouched, JSON that parses, exit codes 0 / 1 / 2.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import meshio
import numpy as np
import pytest
from _support import assert_png_picture

from shapeparam.cli import main
from shapeparam.io import read_geometry, read_plot3d, write_trimesh
from shapeparam.wing.baseline import straight_wing

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "cases"

WING = """\
geometry = "wing.stl"
energy = "elastic"
[deformer]
shape = [4, 5, 4]
[[parameter]]
name = "root"
kind = "section-group"
plane = { origin = [0.25, 0.0, 0.0], normal = [0.0, 1.0, 0.0] }
n = 6
[[parameter]]
name = "tip"
kind = "section-group"
plane = { origin = [0.25, 1.99, 0.0], normal = [0.0, 1.0, 0.0] }
n = 6
role = "design-variable"
bounds = { tz = [-0.5, 0.5] }
[[parameter]]
name = "le"
kind = "straight-edge"
along = { from = [0.0, 0.0, 0.0], to = [0.0, 2.0, 0.0] }
"""


@pytest.fixture
def foil(tmp_path):
    for name in ("naca0012.toml", "naca0012.dat"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    return tmp_path / "naca0012.toml"


@pytest.fixture
def wing(tmp_path):
    write_trimesh(tmp_path / "wing.stl", straight_wing(n_span=5, n_chord=12, semispan=2.0))
    (tmp_path / "wing.toml").write_text(WING)
    return tmp_path / "wing.toml"


def run(capsys, *args) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------------------------- inspect
def test_inspect_json(capsys, wing):
    code, out, _ = run(capsys, "inspect", wing.with_name("wing.stl"), "--json")
    assert code == 0
    info = json.loads(out)
    assert info["ok"] and info["vertices"] == 60 and info["watertight"]
    assert info["lattice"]["shape"][1] == 8  # the span axis is the longest
    assert info["volume"] > 0


def test_inspect_table_of_an_airfoil(capsys, foil):
    code, out, _ = run(capsys, "inspect", foil.with_name("naca0012.dat"))
    assert code == 0
    assert "vertices" in out and "201" in out and "[deformer]" in out


def test_inspect_a_broken_file_is_a_shapeparam_error(capsys, tmp_path):
    bad = tmp_path / "bad.dat"
    bad.write_text("name\n0 0\n1 nan\n")
    code, out, err = run(capsys, "inspect", bad, "--json")
    assert code == 1
    assert json.loads(out)["ok"] is False
    assert "bad.dat" in err


def test_inspect_missing_file_is_a_usage_error(capsys, tmp_path):
    code, _, err = run(capsys, "inspect", tmp_path / "nope.stl")
    assert code == 2 and "does not exist" in err


# ---------------------------------------------------------------------------------- deform
def test_deform_meets_the_set_targets_on_the_written_file(capsys, foil):
    out = foil.with_name("out.dat")
    code, text, _ = run(
        capsys, "deform", foil, "--set", "top-fwd.y=0.07", "--set", "t30=0.13", "-o", out, "--json"
    )
    assert code == 0
    report = json.loads(text)
    assert report["ok"] and report["max_residual"] < 1e-12 and report["written"] == [str(out)]
    rows = {r["name"]: r for r in report["parameters"]}
    assert rows["t30"]["target"] == [0.13] and rows["t30"]["in_bounds"]
    assert rows["t30"]["bounds"] == {"t30.dy": [0.12, None]}  # strict JSON: no Infinity
    from shapeparam.case import load_case

    case = load_case(foil)
    P = read_geometry(out).points  # .dat is repr-exact
    i = case.model["top-fwd"].vertex
    up, lo = case.model["t30"].vertices
    assert abs(P[i, 1] - 0.07) < 1e-12
    assert abs(P[up, 1] - P[lo, 1] - 0.13) < 1e-12
    le = case.model["le"].vertex
    assert np.abs(P[le]).max() < 1e-12  # the pinned leading edge stayed


def test_deform_table_and_lattice_export(capsys, wing):
    out, lat = wing.with_name("up.stl"), wing.with_name("lattice.xyz")
    code, text, _ = run(
        capsys, "deform", wing, "--set", "tip.tz=0.3", "-o", out, "--lattice-out", lat
    )
    assert code == 0
    assert "residual" in text and "tip" in text and "tz=0.3" in text
    from shapeparam.case import load_case

    pinned = load_case(wing).groups["tip"].vertices
    moved = read_geometry(out).points - read_geometry(wing.with_name("wing.stl")).points
    assert np.allclose(moved[pinned], [0.0, 0.0, 0.3], atol=1e-6)  # float32 STL
    (block,) = read_plot3d(lat)
    assert block.shape == (4, 5, 4, 3)


def test_an_output_equal_to_an_input_is_refused(capsys, foil):
    dat = foil.with_name("naca0012.dat")
    before, case_before = dat.read_bytes(), foil.read_bytes()
    for target in (dat, foil):
        code, _, err = run(capsys, "deform", foil, "-o", target)
        assert code == 1 and "refusing to overwrite" in err
    assert dat.read_bytes() == before and foil.read_bytes() == case_before
    code, _, _ = run(capsys, "deform", foil, "--set", "t30=0.14", "-o", dat, "--force")
    assert code == 0 and dat.read_bytes() != before


def test_usage_errors_exit_2(capsys, foil):
    out = foil.with_name("x.dat")
    for args in (["--set", "t30"], ["--set", "t30=thick"], ["--set", "t31=0.1"]):
        code, _, err = run(capsys, "deform", foil, *args, "-o", out)
        assert code == 2, args
    assert "did you mean 't30'" in err
    assert not out.exists()
    code, _, _ = run(capsys, "deform", foil)  # no -o
    assert code == 2


def test_a_bad_case_file_names_file_and_line(capsys, foil):
    text = foil.read_text().replace('side = "lower"', 'side = "lowr"', 1)
    foil.write_text(text)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if "lowr" in s)
    code, out, err = run(capsys, "deform", foil, "-o", foil.with_name("x.dat"), "--json")
    assert code == 1
    assert f"naca0012.toml:{line}:" in err and "did you mean 'lower'" in err
    assert json.loads(out) == {
        "ok": False,
        "error": json.loads(out)["error"],
        "type": "FileFormatError",
        "exit_code": 1,
    }
    assert not foil.with_name("x.dat").exists()


def test_a_write_that_fails_leaves_no_file(capsys, foil, tmp_path):
    code, _, err = run(capsys, "deform", foil, "-o", tmp_path / "missing" / "x.dat")
    assert code == 1 and "does not exist" in err
    assert not (tmp_path / "missing").exists()


# ---------------------------------------------------------------------------------- sensitivities
def test_sensitivity_fields_equal_finite_differences_of_deform_runs(capsys, foil):
    vtu = foil.with_name("s.vtu")
    code, text, _ = run(
        capsys, "sensitivities", foil, "--param", "t30", "--param", "top-aft.y", "-o", vtu, "--json"
    )
    assert code == 0
    report = json.loads(text)
    assert report["fields"] == ["dT_dt30.dy", "dT_dtop-aft.y"]
    mesh = meshio.read(vtu)
    h = 1e-4
    base = {"t30": 0.1200333942932891, "top-aft.y": 0.031131062483448418}
    for name, field in (("t30", "dT_dt30.dy"), ("top-aft.y", "dT_dtop-aft.y")):
        pts = []
        for sign in (1, -1):
            out = foil.with_name(f"fd{sign}.dat")
            code, _, _ = run(
                capsys,
                "deform",
                foil,
                "--set",
                f"{name}={base[name] + sign * h}",
                "-o",
                out,
                "--ignore-bounds",
            )  # t30 - h is below its bound
            assert code == 0
            pts.append(read_geometry(out).points)
        fd = (pts[0] - pts[1]) / (2 * h)
        assert np.allclose(mesh.point_data[field][:, :2], fd, atol=1e-8), name
        assert np.all(mesh.point_data[field][:, 2] == 0)
    assert np.abs(mesh.point_data["displacement"]).max() == 0  # targets kept: no deformation


def test_sensitivities_default_to_the_design_variables(capsys, wing):
    vtu = wing.with_name("w.vtu")
    code, text, _ = run(capsys, "sensitivities", wing, "-o", vtu)
    assert code == 0 and "dT_dtip.tz" in text
    fields = meshio.read(vtu).point_data
    assert sorted(fields) == sorted(
        ["displacement"] + [f"dT_dtip.{k}" for k in ("tx", "ty", "tz", "rx", "ry", "rz", "scale")]
    )
    from shapeparam.case import load_case

    pinned = load_case(wing).groups["tip"].vertices
    assert np.allclose(fields["dT_dtip.tz"][pinned], [0, 0, 1], atol=1e-9)  # rigid: unit move
    root = load_case(wing).groups["root"].vertices
    assert np.allclose(fields["dT_dtip.tz"][root], 0, atol=1e-9)


def test_sensitivities_usage_errors(capsys, wing):
    code, _, err = run(capsys, "sensitivities", wing, "-o", wing.with_name("w.stl"))
    assert code == 2 and ".vtu" in err
    code, _, err = run(
        capsys, "sensitivities", wing, "--param", "tipp", "-o", wing.with_name("w.vtu")
    )
    assert code == 2 and "did you mean 'tip'" in err


# ---------------------------------------------------------------------------------- plot
def _is_png(path: Path) -> bool:
    assert_png_picture(path)
    return True


def test_plot_2d_and_3d(capsys, foil, wing):
    png = foil.with_name("foil.png")
    code, text, _ = run(capsys, "plot", foil, "--set", "t30=0.14", "-o", png, "--json")
    assert code == 0 and _is_png(png)
    assert json.loads(text)["parameters"][0] == "le"
    png3 = wing.with_name("wing.png")
    code, _, _ = run(
        capsys, "plot", wing, "--set", "tip.tz=0.2", "--sensitivity", "tip.tz", "-o", png3
    )
    assert code == 0 and _is_png(png3)


def test_plot_usage_errors(capsys, foil):
    code, _, err = run(capsys, "plot", foil, "-o", foil.with_name("foil.jpg"))
    assert code == 2
    code, _, err = run(
        capsys, "plot", foil, "--sensitivity", "top-fwd", "-o", foil.with_name("foil.png")
    )
    assert code == 2 and "top-fwd.x" in err  # two values: name one


def test_the_shipped_wing_example_runs(capsys, tmp_path):
    for name in ("wing.toml", "wing.stl"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    code, text, _ = run(
        capsys,
        "deform",
        tmp_path / "wing.toml",
        "--set",
        "tip.ry=0.05",
        "-o",
        tmp_path / "out.tri",
        "--json",
    )
    assert code == 0
    report = json.loads(text)
    assert report["max_residual"] < 1e-9
    rows = {r["name"]: r for r in report["parameters"]}
    assert abs(rows["volume"]["value"][0] - rows["volume"]["target"][0]) < 1e-9


def test_plot_3d_draws_the_baseline_dashed(capsys, wing, monkeypatch):
    from _support import FigureCapture

    from shapeparam.io import read_geometry

    capture = FigureCapture(monkeypatch)
    png = wing.with_name("wing.png")
    code, _, _ = run(capsys, "plot", wing, "--set", "tip.tz=0.3", "-o", png)
    assert code == 0
    base = read_geometry(wing.with_name("wing.stl")).points
    fig = capture.figures["wing.png"]
    dashed = [ln for ax in fig.axes for ln in ax.lines if ln.get_linestyle() == "--"]
    assert dashed, "no dashed baseline"
    for ln in dashed:  # every dashed line runs through baseline vertices
        xyz = np.column_stack(ln.get_data_3d())
        assert np.abs(base[None] - xyz[:, None]).sum(axis=2).min(axis=1).max() < 1e-12


def test_plot_signed_normal_sensitivity(capsys, foil, monkeypatch):
    """--normal colours by n·dT/dX: positive where a thickness increase pushes outwards."""
    from _support import FigureCapture

    capture = FigureCapture(monkeypatch)
    png = foil.with_name("normal.png")
    code, text, _ = run(
        capsys, "plot", foil, "--sensitivity", "t30.dy", "--normal", "-o", png, "--json"
    )
    assert code == 0, text
    fig = capture.figures["normal.png"]
    colors = [c for c in fig.axes[0].collections if c.get_array() is not None]
    field = np.asarray(colors[0].get_array())
    # thickening at 30 % chord moves the upper vertex up and the lower down: both outward
    from shapeparam.case import load_case

    upper, lower = load_case(foil).model["t30"].vertices
    assert field[upper] > 0.45 and field[lower] > 0.45
    vmin, vmax = colors[0].norm.vmin, colors[0].norm.vmax
    assert vmin == -vmax and vmax == pytest.approx(np.abs(field).max())  # symmetric colours
    assert fig.axes[-1].get_ylabel().startswith("n · dT/d t30.dy")
    code, _, err = run(capsys, "plot", foil, "--normal", "-o", png)
    assert code == 2 and "--normal needs --sensitivity" in err

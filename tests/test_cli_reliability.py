"""What the command line promises when things go wrong (issue 11, items 3-5 and 7).

No non-finite or absurd result is written; targets that are not met give exit code 3 and a
per-target report unless ``--best-fit``; with ``--json`` stdout holds one JSON document, errors
included, also when run as a real process; no traceback and no package paths in messages.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from shapeparam.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "cases"

CONFLICT = """
[[parameter]]
name = "le2"
kind = "pilot-point"
at = [0.0, 0.0]               # the same vertex as "le": a second, conflicting target
"""


@pytest.fixture
def foil(tmp_path):
    for name in ("naca0012.toml", "naca0012.dat"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    return tmp_path / "naca0012.toml"


@pytest.fixture
def conflict(foil):
    foil.write_text(foil.read_text() + CONFLICT)
    return foil


def run(capsys, *args) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def only_json(text: str) -> dict:
    """The whole of ``text`` is one JSON document."""
    return json.loads(text)


def test_absurd_target_is_an_error_and_nothing_is_written(capsys, foil):
    out = foil.with_name("o.dat")
    code, text, err = run(
        capsys, "deform", foil, "--set", "top-fwd.y=1e300", "--ignore-bounds", "-o", out, "--json"
    )
    assert code == 1
    doc = only_json(text)
    assert doc["ok"] is False and doc["type"] == "SolveError"
    assert "not finite" in doc["error"] or "geometry's size" in doc["error"]
    assert "Traceback" not in err
    assert not out.exists()


def test_targets_not_met_exit_3_with_a_per_target_report(capsys, conflict):
    out = conflict.with_name("o.dat")
    code, text, err = run(capsys, "deform", conflict, "--set", "le2.y=0.01", "-o", out, "--json")
    assert code == 3
    doc = only_json(text)
    assert doc["type"] == "TargetsNotMetError" and doc["exit_code"] == 3
    missed = {m["name"]: m for m in doc["missed"]}
    assert set(missed) == {"le", "le2"}
    # the least-squares fit of two targets on one vertex is their mean: each missed by 0.005
    assert missed["le2"]["max_residual"] == pytest.approx(0.005, rel=1e-9)
    assert missed["le"]["max_residual"] == pytest.approx(0.005, rel=1e-9)
    assert "--best-fit" in err and not out.exists()


def test_best_fit_accepts_and_reports(capsys, conflict):
    out = conflict.with_name("o.dat")
    code, text, _ = run(
        capsys, "deform", conflict, "--set", "le2.y=0.01", "-o", out, "--best-fit", "--json"
    )
    assert code == 0
    doc = only_json(text)
    assert doc["targets_met"] is False and sorted(doc["missed"]) == ["le", "le2"]
    assert out.exists()


def test_met_targets_are_not_reported(capsys, foil):
    code, text, _ = run(
        capsys, "deform", foil, "--set", "top-fwd.y=0.07", "-o", foil.with_name("o.dat"), "--json"
    )
    assert code == 0 and only_json(text)["targets_met"] is True


def test_out_of_bounds_set_is_a_usage_error(capsys, foil):
    out = foil.with_name("o.dat")
    code, _, err = run(capsys, "deform", foil, "--set", "t30=0.1", "-o", out)
    assert code == 2 and "t30" in err and "outside its bounds [0.12, inf]" in err
    assert not out.exists()
    code, _, _ = run(capsys, "deform", foil, "--set", "t30=0.1", "-o", out, "--ignore-bounds")
    assert code == 0 and out.exists()


def test_usage_error_with_json_is_json(capsys, foil):
    code, text, _ = run(capsys, "deform", foil, "--bogus", "--json")
    assert code == 2
    doc = only_json(text)
    assert doc == {"ok": False, "type": "UsageError", "exit_code": 2, "error": doc["error"]}
    assert "--bogus" in doc["error"]


def test_misspelt_set_name_suggests_the_closest_only(capsys, foil):
    code, _, err = run(
        capsys, "deform", foil, "--set", "top-fwd.z=0.1", "-o", foil.with_name("o.dat")
    )
    assert code == 2 and "did you mean 'top-fwd.y' or 'top-fwd.x'" in err
    assert "bottom-aft" not in err  # not the list of every name


def test_internal_error_is_one_line_without_paths(capsys, foil, monkeypatch):
    import shapeparam.cli._workflow_support as support

    def broken(case, what="solving"):
        raise RuntimeError(f"boom in {Path(support.__file__).resolve()}")

    monkeypatch.setattr(support, "solve", broken)
    code, text, err = run(capsys, "deform", foil, "-o", foil.with_name("o.dat"), "--json")
    assert code == 70
    doc = only_json(text)
    assert doc["type"] == "InternalError" and "boom" in doc["error"]
    assert str(Path(support.__file__).resolve().parents[1]) not in doc["error"] + err
    assert "Traceback" not in err


def test_inspect_of_huge_coordinates_is_a_clear_error(capsys, tmp_path):
    bad = tmp_path / "huge.dat"
    x = np.linspace(0, 1, 20)
    pts = np.vstack([np.c_[x[::-1], 0.05 * x[::-1]], np.c_[x[1:], -0.05 * x[1:]]]) * 1e300
    bad.write_text("huge\n" + "\n".join(f"{a:.6e} {b:.6e}" for a, b in pts) + "\n")
    code, text, err = run(capsys, "inspect", bad, "--json")
    assert code == 1
    doc = only_json(text)
    assert "beyond" in doc["error"] and "rescale" in doc["error"]
    assert "Warning" not in err and "nan" not in err.lower()


def shapeparam(*args, cwd) -> subprocess.CompletedProcess:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    return subprocess.run(
        [sys.executable, "-m", "shapeparam.cli", *map(str, args)],
        check=False,
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=300,
    )


def test_json_stdout_is_json_only_in_a_real_process(foil):
    """File descriptor 1 is stderr while the command runs: only the document reaches stdout."""
    ok = shapeparam("deform", foil, "-o", "o.dat", "--json", cwd=foil.parent)
    assert ok.returncode == 0, ok.stderr
    assert only_json(ok.stdout)["ok"] is True
    bad = shapeparam("deform", foil, "--set", "nope=1", "-o", "p.dat", "--json", cwd=foil.parent)
    assert bad.returncode == 2
    assert only_json(bad.stdout)["ok"] is False
    assert not (foil.parent / "p.dat").exists()


def test_other_json_commands_still_print_json_in_a_real_process(tmp_path):
    out = shapeparam("backends", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "entries" in only_json(out.stdout)


FOLD = """version = 1
geometry = "naca0012.dat"

[deformer]
name = "lattice"
shape = [40, 8]
padding = 0.1

[[parameter]]
name = "p"
kind = "pilot-point"
at = [0.5, 0.053]             # vertex 50 on the upper surface
role = "design-variable"

[[parameter]]
name = "q"
kind = "pilot-point"
at = [0.4843, 0.0539]         # its neighbour 51, held where it is
"""


@pytest.fixture
def fold(foil):
    case = foil.with_name("fold.toml")
    case.write_text(FOLD)
    return case


def _turned_over(points: np.ndarray, baseline: np.ndarray) -> list[int]:
    """Segments i -> i+1 of a closed outline whose direction reversed (an independent check)."""
    a = np.roll(points, -1, axis=0) - points
    b = np.roll(baseline, -1, axis=0) - baseline
    return np.flatnonzero(np.einsum("ij,ij->i", a, b) < 0).tolist()


def test_a_folded_shape_is_refused_naming_the_segments(capsys, fold):
    out = fold.with_name("o.dat")
    # p dragged past its held neighbour q: the upper surface folds back on itself
    code, text, err = run(capsys, "deform", fold, "--set", "p.x=0.44", "-o", out)
    assert code == 3
    assert "folds onto itself" in err and "segments turned over" in err
    assert "(segments 48, 49, 51, 52)" in err and "--allow-folds" in err
    assert not out.exists()
    code, text, _ = run(capsys, "deform", fold, "--set", "p.x=0.44", "-o", out, "--json")
    doc = only_json(text)
    assert code == 3 and doc["ok"] is False and doc["type"] == "FoldedSurfaceError"
    assert doc["exit_code"] == 3 and not out.exists()
    # --best-fit does not accept a fold: the targets are met, the shape is what is wrong
    assert run(capsys, "deform", fold, "--set", "p.x=0.44", "-o", out, "--best-fit")[0] == 3
    # a small move does not fold: written, exit 0
    assert run(capsys, "deform", fold, "--set", "p.x=0.498", "-o", out)[0] == 0
    assert out.exists()


def test_allow_folds_writes_the_shape_and_reports_the_folds(capsys, fold):
    from shapeparam.io import read_geometry

    out = fold.with_name("o.dat")
    code, text, err = run(
        capsys, "deform", fold, "--set", "p.x=0.44", "-o", out, "--allow-folds", "--json"
    )
    doc = only_json(text)
    assert code == 0 and doc["ok"] is True
    assert doc["flipped"] == [48, 49, 51, 52]
    assert "folds accepted" in err and "4 of 201 segments" in err
    base = read_geometry(fold.with_name("naca0012.dat")).points
    # the file holds the folded shape: an independent orientation test on its numbers
    points = np.loadtxt(out, skiprows=1)
    assert points.shape == base.shape
    assert set(_turned_over(points, base)) >= {49, 51}


def test_sensitivities_and_plot_refuse_a_fold_too(capsys, fold, tmp_path):
    for args in (
        ("sensitivities", fold, "--set", "p.x=0.44", "-o", tmp_path / "s.vtk"),
        ("plot", fold, "--set", "p.x=0.44", "-o", tmp_path / "p.png"),
    ):
        code, _, err = run(capsys, *args)
        assert code == 3 and "folds onto itself" in err, args
        assert not Path(args[-1]).exists()


def test_the_library_warns_of_folds_by_default(fold):
    import warnings

    from shapeparam.case import load_case
    from shapeparam.errors import FoldWarning

    case = load_case(fold)
    case.set({"p.x": 0.44})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = case.solve()
    folds = [w for w in caught if issubclass(w.category, FoldWarning)]
    assert len(folds) == 1 and "4 of 201 segments over (segments 48, 49, 51, 52)" in str(
        folds[0].message
    )
    assert result.flipped.tolist() == [48, 49, 51, 52]
    base = case.model.geometry.points
    assert set(_turned_over(result.points, base)) >= {49, 51}  # the fold is real


def test_an_outline_that_now_crosses_itself_is_refused(capsys, foil):
    """A thickness below zero swaps the sides: no segment turns over, but the outline crosses."""
    from shapeparam.io.airfoil_dat import first_crossing

    case = foil.with_name("thin.toml")
    case.write_text(
        'version = 1\ngeometry = "naca0012.dat"\n[deformer]\nname = "lattice"\nshape = [18, 7]\n'
        '[[parameter]]\nname = "t30"\nkind = "thickness"\nstation = 0.3\n'
    )
    out = foil.with_name("o.dat")
    code, _, err = run(capsys, "deform", case, "--set", "t30=-0.05", "-o", out)
    assert code == 3 and "the solved outline crosses itself (segment" in err
    assert "--allow-folds" in err and not out.exists()
    code, _, err = run(capsys, "deform", case, "--set", "t30=-0.05", "-o", out, "--allow-folds")
    assert code == 0 and "folds accepted" in err
    points = np.loadtxt(out, skiprows=1)
    assert first_crossing(points) is not None  # what was written does cross
    assert run(capsys, "deform", case, "--set", "t30=0.05", "-o", out, "--force")[0] == 0
    assert first_crossing(np.loadtxt(out, skiprows=1)) is None


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--mesh", "M", "--cad", "M"], "--mesh and --cad cannot be combined"),
        (["--points", "M"], "--points and --points-out go together: add --points-out"),
        (["--points-out", "p.npy"], "--points and --points-out go together: add --points"),
        (["--allow-inverted"], "--allow-inverted applies only with --mesh"),
        (["--freeze-layers", "1"], "--freeze-layers applies only with --mesh"),
        (["--chunk", "10"], "--chunk applies only with --points or --mesh"),
        (["--cad-method", "transfer"], "--cad-method applies only with --cad"),
        (["--cad-tolerance", "1e-3"], "--cad-tolerance applies only with --cad"),
    ],
)
def test_deform_option_rules_are_checked_first_in_one_usage_error(capsys, foil, extra, message):
    """Checked before the case is read: a broken case file still gets the usage error."""
    foil.write_text("this is not TOML [")
    mesh = foil.with_name("naca0012.dat")
    args = [str(mesh) if a == "M" else a for a in extra]
    code, text, err = run(capsys, "deform", foil, "-o", foil.with_name("o.dat"), *args, "--json")
    doc = only_json(text)
    assert code == 2 and doc["type"] == "UsageError" and message in doc["error"]
    assert not foil.with_name("o.dat").exists()


def test_every_broken_option_rule_is_listed_at_once(capsys, foil):
    code, _, err = run(
        capsys, "deform", foil, "-o", "o.dat", "--allow-inverted", "--points", foil, "--chunk", "5"
    )
    assert code == 2
    assert "--points and --points-out go together" in err
    assert "--allow-inverted applies only with --mesh" in err
    assert "--chunk" not in err.split("go together")[0]  # --chunk has --points: allowed


def test_a_batch_naming_an_unknown_quantity_runs_nothing(capsys, foil, tmp_path):
    samples = tmp_path / "s.csv"
    samples.write_text("top-fwd.y,nope.y\n0.07,0.1\n0.08,0.1\n")
    out = tmp_path / "runs"
    code, _, err = run(capsys, "batch", foil, "--samples", samples, "--out", out)
    assert code == 1 and "unknown parameter or quantity 'nope.y'" in err
    assert "every design sets 'nope.y'" in err
    assert not out.exists()  # checked before anything ran or was written

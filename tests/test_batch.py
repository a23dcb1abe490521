"""Batches of designs: results streamed whole, resumable, failures per design; the CLI."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from shapeparam.batch import read_samples, run_batch
from shapeparam.case import load_case
from shapeparam.cli import main
from shapeparam.errors import FileFormatError, InputError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "cases"


@pytest.fixture
def foil(tmp_path):
    for name in ("naca0012.toml", "naca0012.dat"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    return tmp_path / "naca0012.toml"


SAMPLES = [{"top-fwd.y": 0.07}, {"top-fwd.y": 0.08, "t30": 0.13}, {"top-aft.y": 0.05}]


def _reference(case_path, sample):
    case = load_case(case_path)
    case.set(sample)
    return case.solve().points


def test_batch_results_equal_single_solves_and_resume(foil, tmp_path):
    out = tmp_path / "runs"
    report = run_batch(foil, SAMPLES, out, executor="serial")
    assert report.done == [0, 1, 2] and not report.failed
    for i, s in enumerate(SAMPLES):
        with np.load(out / f"design-{i:05d}.npz") as z:
            np.testing.assert_allclose(z["points"], _reference(foil, s), atol=1e-14)
            assert json.loads(str(z["sample"])) == s
    summary = json.loads((out / "summary.json").read_text())
    assert [r["status"] for r in summary["designs"]] == ["done"] * 3
    # resumable: a lost result is the only one redone
    (out / "design-00001.npz").unlink()
    again = run_batch(foil, SAMPLES, out, executor="serial")
    assert again.done == [1] and again.skipped == [0, 2]


def test_a_failing_design_is_reported_and_the_others_are_kept(foil, tmp_path):
    samples = [SAMPLES[0], {"nope.y": 1.0}, {"t30": float("nan")}, SAMPLES[2]]
    report = run_batch(foil, samples, tmp_path / "o", executor="serial")
    assert report.done == [0, 3]
    assert set(report.failed) == {1, 2} and "nope" in report.failed[1]
    err = json.loads((tmp_path / "o" / "design-00001.error.json").read_text())
    assert err["design"] == 1 and "unknown parameter" in err["error"]
    assert not (tmp_path / "o" / "design-00001.npz").exists()


def test_batch_on_a_dask_local_cluster(foil, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        report = run_batch(foil, SAMPLES, tmp_path / "d", executor=client)
    assert sorted(report.done) == [0, 1, 2]
    with np.load(tmp_path / "d" / "design-00002.npz") as z:
        np.testing.assert_allclose(z["points"], _reference(foil, SAMPLES[2]), atol=1e-14)


def test_samples_files(tmp_path):
    (tmp_path / "s.csv").write_text("top-fwd.y,t30\n0.07,0.13\n0.08,0.14\n")
    assert read_samples(tmp_path / "s.csv") == [
        {"top-fwd.y": 0.07, "t30": 0.13},
        {"top-fwd.y": 0.08, "t30": 0.14},
    ]
    (tmp_path / "s.json").write_text(json.dumps(SAMPLES))
    assert read_samples(tmp_path / "s.json") == SAMPLES
    (tmp_path / "bad.csv").write_text("a,b\n1,x\n")
    with pytest.raises(FileFormatError, match="line 2, column 'b'"):
        read_samples(tmp_path / "bad.csv")
    (tmp_path / "ragged.csv").write_text("a,b\n1\n")
    with pytest.raises(FileFormatError, match="line 2: 1 values for 2 names"):
        read_samples(tmp_path / "ragged.csv")
    with pytest.raises(InputError, match="no designs"):
        run_batch(tmp_path / "s.csv", [], tmp_path / "o")


def test_batch_command(foil, tmp_path, capsys):
    (tmp_path / "s.csv").write_text("top-fwd.y\n0.07\n0.5\n")
    code = main(
        [
            "batch",
            str(foil),
            "--samples",
            str(tmp_path / "s.csv"),
            "--out",
            str(tmp_path / "o"),
            "--serial",
            "--json",
        ]
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["done"] == 2 and doc["failed"] == {}
    assert code == 0
    assert (tmp_path / "o" / "design-00001.npz").exists()


def test_deform_streams_a_point_file(foil, tmp_path, capsys):
    case = load_case(foil)
    rng = np.random.default_rng(0)
    pts = case.model.geometry.points[rng.integers(0, 201, 5000)] * 0.98 + 0.001
    np.save(tmp_path / "cloud.npy", pts)
    code = main(
        [
            "deform",
            str(foil),
            "--set",
            "top-fwd.y=0.075",
            "-o",
            str(tmp_path / "o.dat"),
            "--points",
            str(tmp_path / "cloud.npy"),
            "--points-out",
            str(tmp_path / "cloud-out.npy"),
            "--chunk",
            "777",
            "--json",
        ]
    )
    assert code == 0, capsys.readouterr()
    case.set({"top-fwd.y": 0.075})
    res = case.solve()
    expected = case.model.deformer.deform(pts, res.D)
    assert np.array_equal(np.load(tmp_path / "cloud-out.npy"), expected)
    code = main(
        [
            "deform",
            str(foil),
            "-o",
            str(tmp_path / "o2.dat"),
            "--points",
            str(tmp_path / "cloud.npy"),
            "--json",
        ]
    )
    assert code != 0 and not (tmp_path / "o2.dat").exists()

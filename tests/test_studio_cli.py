"""``shapeparam studio`` as a user starts it: prints the URL, serves the case, stops on a signal."""

from __future__ import annotations

import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from shapeparam.case import load_case

pytest.importorskip("starlette", reason="the studio extra is not installed")
httpx = pytest.importorskip("httpx")

EXAMPLES = Path(__file__).parents[1] / "examples" / "cases"
URL = re.compile(r"http://127\.0\.0\.1:(\d+)/\?token=([A-Za-z0-9_-]+)")


def start(args: list[str], cwd: Path) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "shapeparam.cli", "studio", "--no-browser", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.monotonic() + 120
    line = ""
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if URL.search(line) or proc.poll() is not None:
            break
    match = URL.search(line)
    if not match:
        proc.kill()
        pytest.fail(f"no URL printed: {line!r} {proc.stdout.read()}")
    return proc, match.group(0)


def stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.mark.parametrize("what", ["case", "geometry", "nothing"])
def test_studio_command_serves_what_it_was_given(tmp_path, what):
    for f in EXAMPLES.glob("wing.*"):
        shutil.copy(f, tmp_path / f.name)
    args = {
        "case": ["wing.toml"],
        "geometry": ["wing.stl", "--shape", "4", "--shape", "5", "--shape", "3"],
        "nothing": [],
    }[what]
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    proc, url = start(args, tmp_path)
    try:
        port, token = URL.search(url).groups()
        base = f"http://127.0.0.1:{port}"
        assert httpx.get(f"{base}/api/state").status_code == 403
        state = httpx.get(f"{base}/api/state", params={"token": token}).json()
        if what == "case":
            names = load_case(tmp_path / "wing.toml").model.names
            assert state["name"] == "wing"
            assert [p["name"] for p in state["parameters"]] == names
        elif what == "geometry":
            assert state["dim"] == 3 and state["parameters"] == []
            assert state["lattice_rest"]["shape"] == [4, 5, 3]
        else:
            assert state["dim"] == 2 and state["n_points"] == 201
        page = httpx.get(url)
        assert page.status_code == 200 and "three.module.js" in page.text
    finally:
        stop(proc)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before  # nothing written


def test_studio_command_refuses_a_missing_file(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "shapeparam.cli", "studio", "--no-browser", "nope.toml"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 1 and "nope.toml" in proc.stderr

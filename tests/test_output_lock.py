"""Two real processes writing the same outputs: mutual exclusion, whole files, named holders.

The writers are separate processes (multiprocessing, fork), not mocks: the lock under test is
the operating system's ``flock`` through :mod:`filelock`.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import time
from pathlib import Path

import pytest

from shapeparam.errors import FileLockedError, InputError
from shapeparam.io.atomic import atomic_write
from shapeparam.io.locking import lock_path, lock_timeout, output_lock, output_locks

pytestmark = pytest.mark.skipif(os.name != "posix", reason="fork start method")

_CTX = mp.get_context("fork")


def _payload(writer: int, version: int) -> bytes:
    body = f"{writer}:{version}:".encode() * 20_000  # ~200 kB: several write() calls
    return body + hashlib.sha256(body).hexdigest().encode()


def _whole(data: bytes) -> bool:
    body, digest = data[:-64], data[-64:]
    return hashlib.sha256(body).hexdigest().encode() == digest


def _writer(out: str, busy: str, writer: int, versions: int, overlaps) -> None:
    """Write ``versions`` versions of ``out``; count the times another writer was inside."""
    for version in range(versions):
        with atomic_write(out, mode="wb", lock_timeout=60) as fh:
            try:  # a marker only one writer at a time may hold
                fd = os.open(busy, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
                os.close(fd)
            except FileExistsError:
                with overlaps.get_lock():
                    overlaps.value += 1
                continue
            data = _payload(writer, version)
            for k in range(0, len(data), 16_384):  # slow, chunked: a wide window for a race
                fh.write(data[k : k + 16_384])
                time.sleep(0.0005)
            os.unlink(busy)


def test_two_processes_never_write_one_file_at_once(tmp_path):
    out, busy = tmp_path / "shape.stl", tmp_path / "busy"
    overlaps = _CTX.Value("i", 0)
    procs = [
        _CTX.Process(target=_writer, args=(str(out), str(busy), w, 12, overlaps))
        for w in (1, 2, 3)  # three: a waiter often holds an old, removed lock file
    ]
    for p in procs:
        p.start()
    seen = set()
    while any(p.is_alive() for p in procs):  # a reader: every version it sees is whole
        if out.exists():
            data = out.read_bytes()
            assert _whole(data), "a reader saw a partial or mixed file"
            seen.add(data[:8])
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    assert overlaps.value == 0, f"{overlaps.value} writes overlapped another process's write"
    assert _whole(out.read_bytes())
    assert not busy.exists()
    assert [f.name for f in tmp_path.iterdir() if f.name.endswith(".tmp")] == []
    assert len(seen) >= 1


def _hold(out: str, ready, release, timeout: float = 30) -> None:
    with output_lock(out):
        ready.set()
        release.wait(timeout)


def test_second_writer_fails_naming_the_file_and_the_holder(tmp_path):
    out = tmp_path / "wing.stl"
    out.write_bytes(b"old version")
    ready, release = _CTX.Event(), _CTX.Event()
    holder = _CTX.Process(target=_hold, args=(str(out), ready, release))
    holder.start()
    try:
        assert ready.wait(30)
        with pytest.raises(FileLockedError) as err, atomic_write(out, lock_timeout=0.3) as fh:
            fh.write("new version")
        msg = str(err.value)
        assert str(out.resolve()) in msg
        assert f"process {holder.pid}" in msg
        assert "waited 0.3 s" in msg and "SHAPEPARAM_LOCK_TIMEOUT" in msg
        assert err.value.holder is not None and str(holder.pid) in err.value.holder
        assert out.read_bytes() == b"old version"  # untouched, no temporary left
        assert sorted(f.name for f in tmp_path.iterdir()) == [".wing.stl.lock", "wing.stl"]
    finally:
        release.set()
        holder.join(30)
    with atomic_write(out, lock_timeout=0) as fh:  # released: the next writer goes at once
        fh.write("new version")
    assert out.read_text() == "new version"


def test_a_waiting_writer_goes_once_the_holder_finishes(tmp_path):
    out = tmp_path / "case.toml"
    ready, release = _CTX.Event(), _CTX.Event()
    holder = _CTX.Process(target=_hold, args=(str(out), ready, release))
    holder.start()
    assert ready.wait(30)
    releaser = _CTX.Process(target=_release_later, args=(release,))
    releaser.start()
    with atomic_write(out, lock_timeout=60) as fh:
        fh.write("after the holder\n")
        assert release.is_set()  # we got the lock only after the holder was told to let go
    holder.join(30)
    releaser.join(30)
    assert out.read_text() == "after the holder\n"


def _release_later(release) -> None:
    time.sleep(0.3)
    release.set()


def _write_set(paths: list[str], writer: int, start) -> None:
    from shapeparam.cli._workflow_support import write_all

    def writer_of(path: str):
        def write() -> None:
            with atomic_write(path, lock_timeout=60) as fh:
                fh.write(f"writer {writer}\n")
            time.sleep(0.05)  # between the outputs of one set: where another run could slip in

        return write

    start.wait(30)
    for _ in range(5):
        write_all([(Path(p), writer_of(p)) for p in paths])


def test_a_set_of_outputs_is_never_mixed_from_two_processes(tmp_path):
    a, b, c = (str(tmp_path / n) for n in ("o.dat", "l.xyz", "r.json"))
    start = _CTX.Event()
    procs = [
        _CTX.Process(target=_write_set, args=([a, b, c], 1, start)),
        _CTX.Process(target=_write_set, args=([c, b, a], 2, start)),  # another order: no deadlock
    ]
    for p in procs:
        p.start()
    start.set()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    texts = {Path(p).read_text() for p in (a, b, c)}
    assert len(texts) == 1, f"the outputs come from different runs: {texts}"


def test_locks_are_reentrant_in_a_thread_and_released(tmp_path):
    out = tmp_path / "x.dat"
    with output_locks([out, tmp_path / "y.dat"]):
        with atomic_write(out, lock_timeout=0) as fh:  # the same thread: no self-deadlock
            fh.write("1")
        record = json.loads(lock_path(out).read_text())
        assert record["pid"] == os.getpid()
    assert not lock_path(out).exists()  # removed on release
    ready, release = _CTX.Event(), _CTX.Event()
    other = _CTX.Process(target=_hold, args=(str(out), ready, release, 0))
    other.start()
    other.join(30)
    assert other.exitcode == 0 and ready.is_set()  # another process got it at once


def test_a_long_name_gets_a_lock_file_that_fits(tmp_path):
    out = tmp_path / ("n" * 250 + ".dat")
    with atomic_write(out) as fh:
        fh.write("x")
    assert out.read_text() == "x"
    assert len(lock_path(out).name) < 255


@pytest.mark.parametrize("bad", ["-1", "soon", "nan", "inf"])
def test_a_bad_lock_timeout_is_named(monkeypatch, bad):
    monkeypatch.setenv("SHAPEPARAM_LOCK_TIMEOUT", bad)
    with pytest.raises(InputError, match="SHAPEPARAM_LOCK_TIMEOUT"):
        lock_timeout()
    with pytest.raises(InputError, match="lock_timeout"):
        lock_timeout(float(bad) if bad != "soon" else bad)


def test_lock_timeout_from_the_environment(monkeypatch):
    monkeypatch.delenv("SHAPEPARAM_LOCK_TIMEOUT", raising=False)
    assert lock_timeout() == 10.0
    monkeypatch.setenv("SHAPEPARAM_LOCK_TIMEOUT", "0")
    assert lock_timeout() == 0.0
    assert lock_timeout(2.5) == 2.5


EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "cases"


@pytest.fixture
def foil(tmp_path):
    import shutil

    for name in ("naca0012.toml", "naca0012.dat"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    return tmp_path / "naca0012.toml"


def test_a_second_batch_into_the_same_directory_fails_at_once(foil, tmp_path):
    from shapeparam.batch import run_batch

    out = tmp_path / "runs"
    out.mkdir()
    ready, release = _CTX.Event(), _CTX.Event()
    other = _CTX.Process(target=_hold, args=(str(out / "summary.json"), ready, release))
    other.start()
    try:
        assert ready.wait(30)
        with pytest.raises(FileLockedError, match="batch already running") as err:
            run_batch(foil, [{"top-fwd.y": 0.07}], out, executor="serial")
        assert f"process {other.pid}" in str(err.value) and str(out.resolve()) in str(err.value)
        assert sorted(f.name for f in out.iterdir()) == [".summary.json.lock"]  # nothing written
    finally:
        release.set()
        other.join(30)
    report = run_batch(foil, [{"top-fwd.y": 0.07}], out, executor="serial")
    assert report.done == [0]


def test_deform_names_the_process_holding_its_output(foil, tmp_path, monkeypatch, capsys):
    from shapeparam.cli import main

    out = tmp_path / "out.dat"
    monkeypatch.setenv("SHAPEPARAM_LOCK_TIMEOUT", "0.2")
    ready, release = _CTX.Event(), _CTX.Event()
    other = _CTX.Process(target=_hold, args=(str(out), ready, release))
    other.start()
    try:
        assert ready.wait(30)
        code = main(["deform", str(foil), "--set", "top-fwd.y=0.07", "-o", str(out)])
        err = capsys.readouterr().err
        assert code == 1
        assert "out.dat" in err and f"process {other.pid}" in err and "waited 0.2 s" in err
        assert not out.exists()
    finally:
        release.set()
        other.join(30)


def test_a_removed_lock_file_is_never_taken_for_the_lock(tmp_path):
    """A waiter that opened the lock file before its holder removed it must start over."""
    import fcntl

    from shapeparam.io import locking

    out = tmp_path / "a.dat"
    lock_file = lock_path(out)
    ready, release = _CTX.Event(), _CTX.Event()
    holder = _CTX.Process(target=_hold, args=(str(out), ready, release))
    holder.start()
    assert ready.wait(30)
    stale = os.open(lock_file, os.O_RDWR)
    try:
        assert locking._still_linked(stale, lock_file)
        release.set()
        holder.join(30)
        assert not lock_file.exists()  # the holder removed it, then unlocked
        fcntl.flock(stale, fcntl.LOCK_EX | fcntl.LOCK_NB)  # the old file can be locked now ...
        assert not locking._still_linked(stale, lock_file)  # ... but it is no longer the lock
        with output_lock(out, timeout=0) as fresh:  # the real lock is free
            assert fresh.exists()
            assert not locking._still_linked(stale, fresh)
    finally:
        os.close(stale)


def test_two_threads_of_one_process_exclude_each_other(tmp_path):
    import threading

    out = tmp_path / "t.dat"
    inside, leave = threading.Event(), threading.Event()

    def hold():
        with output_lock(out):
            inside.set()
            leave.wait(30)

    t = threading.Thread(target=hold)
    t.start()
    try:
        assert inside.wait(30)
        with pytest.raises(FileLockedError, match=f"process {os.getpid()}"):
            with atomic_write(out, lock_timeout=0.2) as fh:
                fh.write("x")
        assert not out.exists()
    finally:
        leave.set()
        t.join(30)
    with atomic_write(out, lock_timeout=0) as fh:
        fh.write("x")
    assert out.read_text() == "x"

"""Atomic output files and the refusal to overwrite an input."""

from __future__ import annotations

import os

import numpy as np
import pytest

from shapeparam.errors import FileFormatError, InputError
from shapeparam.geometry import Geometry
from shapeparam.io import atomic_write, cart3d, refuse_overwrite, write_tri


def _leftovers(directory) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.endswith(".tmp"))


def test_success_replaces_the_file(tmp_path):
    out = tmp_path / "a.txt"
    out.write_text("old\n")
    with atomic_write(out) as fh:
        fh.write("new\n")
    assert out.read_text() == "new\n"
    assert _leftovers(tmp_path) == []


def test_nothing_is_visible_before_the_block_ends(tmp_path):
    out = tmp_path / "a.bin"
    with atomic_write(out, mode="wb") as fh:
        fh.write(b"\x00\x01")
        fh.flush()
        assert not out.exists()
    assert out.read_bytes() == b"\x00\x01"


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt()])
def test_failure_mid_write_keeps_the_old_file(tmp_path, exc):
    out = tmp_path / "a.txt"
    out.write_text("precious\n")
    with pytest.raises(type(exc)), atomic_write(out) as fh:
        fh.write("half of the new con")
        raise exc
    assert out.read_text() == "precious\n"
    assert _leftovers(tmp_path) == []


def test_failure_leaves_no_new_file(tmp_path):
    out = tmp_path / "new.txt"
    with pytest.raises(ValueError), atomic_write(out) as fh:
        fh.write("x")
        raise ValueError
    assert list(tmp_path.iterdir()) == []


def test_writer_failing_mid_way_keeps_existing_tri(tmp_path, monkeypatch):
    """A real writer that raises after writing part of its output leaves the old file intact."""
    out = tmp_path / "wing.tri"
    out.write_bytes(b"old contents")
    g = Geometry(np.eye(3), faces=[[0, 1, 2]])

    def exploding(fh, points, *args):
        fh.write(f"{len(points)} 1\n")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cart3d, "_write_ascii", exploding)
    with pytest.raises(FileFormatError, match="No space left"):
        write_tri(out, g)
    assert out.read_bytes() == b"old contents"
    assert _leftovers(tmp_path) == []


def test_symlink_is_written_through(tmp_path):
    target = tmp_path / "real.txt"
    target.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    with atomic_write(link) as fh:
        fh.write("new")
    assert link.is_symlink() and target.read_text() == "new"


def test_no_overwrite(tmp_path):
    out = tmp_path / "a.txt"
    out.write_text("keep")
    with pytest.raises(InputError, match="exists"), atomic_write(out, overwrite=False) as fh:
        fh.write("x")
    assert out.read_text() == "keep"
    fresh = tmp_path / "b.txt"
    with atomic_write(fresh, overwrite=False) as fh:
        fh.write("y")
    assert fresh.read_text() == "y"


def test_no_overwrite_race(tmp_path):
    """A file appearing while writing is not clobbered when overwrite=False."""
    out = tmp_path / "a.txt"
    with pytest.raises(InputError, match="exists"), atomic_write(out, overwrite=False) as fh:
        fh.write("mine")
        out.write_text("theirs")
    assert out.read_text() == "theirs"
    assert _leftovers(tmp_path) == []


def test_bad_mode_and_missing_directory(tmp_path):
    with pytest.raises(InputError, match="mode"), atomic_write(tmp_path / "a", mode="a"):
        pass
    with pytest.raises(FileFormatError, match="does not exist"), atomic_write(tmp_path / "x" / "a"):
        pass
    with pytest.raises(FileFormatError, match="directory"), atomic_write(tmp_path):
        pass


def test_permissions_follow_the_umask(tmp_path):
    out = tmp_path / "a.txt"
    old = os.umask(0o022)
    try:
        with atomic_write(out) as fh:
            fh.write("x")
    finally:
        os.umask(old)
    assert out.stat().st_mode & 0o777 == 0o644


def test_refuse_overwrite(tmp_path, monkeypatch):
    src = tmp_path / "wing.stl"
    src.write_text("solid")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError, match="wing.stl"):
        refuse_overwrite("wing.stl", [src])
    with pytest.raises(InputError):
        refuse_overwrite(tmp_path / "sub" / ".." / "wing.stl", src)  # same file, other spelling
    link = tmp_path / "hard.stl"
    os.link(src, link)
    with pytest.raises(InputError):
        refuse_overwrite(link, [src])  # hard link to the input
    assert refuse_overwrite("wing.stl", [src], force=True).name == "wing.stl"
    assert refuse_overwrite("out.stl", [src, "case.toml"]).name == "out.stl"
    assert refuse_overwrite("out.stl", None).name == "out.stl"

"""What the advisory lock adds to an output write (:mod:`shapeparam.io.locking`).

Groups ``write-<size>``: the same write through :func:`~shapeparam.io.atomic.atomic_write`
(temporary file, fsync, rename, under the destination's lock) and through its unlocked core,
for a small and a 5 MB file.  Compare as ratios within one run::

    python -m pytest benchmarks/bench_output_lock.py --benchmark-only -q
"""

from __future__ import annotations

import pytest

from shapeparam.io.atomic import _write_unlocked, atomic_write

SIZES = {"1kB": 1_000, "5MB": 5_000_000}


@pytest.mark.parametrize("locked", [True, False], ids=["locked", "unlocked"])
@pytest.mark.parametrize("size", list(SIZES))
def test_write(benchmark, tmp_path, size, locked):
    out = tmp_path / "o.bin"
    data = b"x" * SIZES[size]
    benchmark.group = f"write-{size}"

    def locked_write():
        with atomic_write(out, mode="wb") as fh:
            fh.write(data)

    def unlocked_write():
        with _write_unlocked(out, "wb", True, "utf-8") as fh:
            fh.write(data)

    benchmark(locked_write if locked else unlocked_write)
    assert out.stat().st_size == SIZES[size]

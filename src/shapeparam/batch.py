"""Batches of designs: many target sets of one case, evaluated in parallel, streamed to disk.

Design-of-experiments sweeps, finite-difference flow gradients and population optimizers all
evaluate one parameterization at many target sets.  :func:`run_batch` sends each design to an
executor from :func:`shapeparam.executors.get_executor` — a process pool by default, a Dask
``Client`` to run on a cluster — and writes every result *as it finishes*:

* ``OUT/design-00042.npz`` — the deformed points ``(n, d)``, the control displacements, the
  targets, values and residuals of that design, and the elements it turned over (``flipped``,
  empty for a sound shape); written atomically (whole or absent);
* ``OUT/design-00042.error.json`` — instead, for a design that failed, its error; the others go on;
* ``OUT/summary.json`` — one record per design (status, max residual, energy, the number of
  elements turned over, seconds).

One batch at a time writes into a directory: a second one started on the same ``OUT`` fails at
once with :class:`~shapeparam.errors.FileLockedError` naming the running one.

A batch is resumable: designs whose ``.npz`` already exists are skipped, so an interrupted run
started again does only the rest.  A worker loads the case file once per thread and reuses it.

Samples are a list of ``{name: value}`` mappings (names as ``--set`` takes them, e.g. ``top.y``)
or a file: CSV with one column per name and one row per design, or JSON (a list of mappings).
"""

from __future__ import annotations

import csv
import io
import json
import math
import threading
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import (
    FileFormatError,
    FileLockedError,
    FoldWarning,
    InputError,
    ShapeParamError,
)
from .executors import get_executor
from .io.atomic import atomic_write
from .io.locking import output_lock

__all__ = ["BatchReport", "evaluate_design", "read_samples", "run_batch"]

Sample = Mapping[str, float | Sequence[float]]


@dataclass
class BatchReport:
    """What a batch did.

    Attributes
    ----------
    done : list of int
        Designs evaluated in this run.
    skipped : list of int
        Designs already on disk (resumed).
    failed : dict of int to str
        Designs that failed, with their error message.
    records : list of dict
        One record per design, in design order (also written to ``summary.json``).
    """

    done: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    failed: dict[int, str] = field(default_factory=dict)
    records: list[dict[str, Any]] = field(default_factory=list)


def read_samples(path: str | Path) -> list[dict[str, float]]:
    """Designs from a CSV (header of names, one row per design) or JSON (list of mappings) file.

    Raises
    ------
    FileFormatError
        Unreadable file, a non-number (named by line and column), a ragged row, no design.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise FileFormatError(p, f"cannot read: {exc.strerror or exc}") from exc
    if p.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise FileFormatError(p, f"line {exc.lineno}: not JSON ({exc.msg})") from exc
        if not isinstance(data, list) or not all(isinstance(d, dict) for d in data):
            raise FileFormatError(p, "expected a JSON list of {name: value} objects")
        samples = [dict(d) for d in data]
    else:
        rows = list(csv.reader(io.StringIO(text)))
        rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
        if not rows:
            raise FileFormatError(p, "no header row")
        names = [h.strip() for h in rows[0]]
        samples = []
        for line, row in enumerate(rows[1:], start=2):
            if len(row) != len(names):
                raise FileFormatError(p, f"line {line}: {len(row)} values for {len(names)} names")
            design = {}
            for name, cell in zip(names, row):
                try:
                    design[name] = float(cell)
                except ValueError:
                    raise FileFormatError(
                        p, f"line {line}, column {name!r}: {cell!r} is not a number"
                    ) from None
            samples.append(design)
    if not samples:
        raise FileFormatError(p, "no design")
    return samples


_LOCAL = threading.local()


def _case(path: str) -> Any:
    """The case of ``path``, loaded once per worker *thread* (a case is stateful: threads of
    one worker process must not share it)."""
    cache = getattr(_LOCAL, "cases", None)
    if cache is None:
        cache = _LOCAL.cases = {}
    if path not in cache:
        from .case import load_case

        if len(cache) >= 4:
            cache.pop(next(iter(cache)))
        cache[path] = load_case(path)
    return cache[path]


def evaluate_design(case_path: str, sample: Sample) -> dict[str, Any]:
    """Solve one design of a case file (in a worker); the case is loaded once per thread.

    Returns
    -------
    dict
        ``points`` ``(n, d)``, ``D`` ``(n_control, d)``, per-parameter ``targets``, ``values``,
        ``residuals``, and ``max_residual``, ``energy``, ``converged``, ``flipped`` (the
        elements the design turned over, ``(k,)`` int), ``seconds``.
    """
    t0 = time.perf_counter()
    case = _case(str(case_path))
    model = case.model
    saved = {n: t.copy() for n, t in model.targets.items()}
    try:
        case.set(dict(sample))
        with warnings.catch_warnings():  # folds are recorded with the design instead
            warnings.simplefilter("ignore", FoldWarning)
            result = case.solve()
    finally:
        model.set_targets(saved)  # the next design starts from the file's targets
    return {
        "points": result.points,
        "D": result.D,
        "targets": result.targets,
        "values": result.values,
        "residuals": result.residuals,
        "max_residual": float(result.max_residual),
        "energy": float(result.energy),
        "converged": bool(result.converged),
        "flipped": np.asarray(result.flipped, dtype=np.int64),
        "seconds": time.perf_counter() - t0,
    }


def _result_path(out: Path, i: int) -> Path:
    return out / f"design-{i:05d}.npz"


def _error_path(out: Path, i: int) -> Path:
    return out / f"design-{i:05d}.error.json"


def _write_result(out: Path, i: int, sample: Sample, res: Mapping[str, Any]) -> None:
    arrays = {"points": res["points"], "D": res["D"], "flipped": res["flipped"]}
    for what in ("targets", "values", "residuals"):
        for name, val in res[what].items():
            arrays[f"{what}/{name}"] = np.asarray(val)
    arrays["sample"] = np.array(json.dumps({k: _jsonable(v) for k, v in sample.items()}))
    with atomic_write(_result_path(out, i), mode="wb") as fh:
        np.savez(fh, **arrays)


def _jsonable(v: Any) -> Any:
    arr = np.asarray(v, dtype=np.float64)
    return float(arr) if arr.ndim == 0 else arr.tolist()


def run_batch(
    case_path: str | Path,
    samples: Iterable[Sample],
    out_dir: str | Path,
    *,
    executor: Any = None,
    max_workers: int | None = None,
    max_in_flight: int | None = None,
    on_result: Callable[[int, dict[str, Any]], None] | None = None,
) -> BatchReport:
    """Evaluate many designs of one case file and write each result as it finishes.

    Parameters
    ----------
    case_path : path
        The parameterization (TOML case file); workers load it themselves.
    samples : iterable of mapping
        One ``{name: value}`` per design (see :func:`read_samples`).
    out_dir : path
        Output directory (created); see the module docstring for its files.
    executor : None, "serial", Executor or dask.distributed.Client
        Through :func:`~shapeparam.executors.get_executor`.
    max_workers : int, optional
        Workers of the default process pool.
    max_in_flight : int, optional
        Designs submitted at once (default: 4 per worker, at least 8); bounds memory.
    on_result : callable, optional
        ``on_result(i, record)`` after each design (progress reporting).

    Returns
    -------
    BatchReport

    Raises
    ------
    InputError
        No samples, a sample that is not a mapping (named by index), or a name that every
        design sets and that is no parameter or quantity of the case (checked before any design
        runs: each would fail the same way).
    FileLockedError
        Another batch is writing into ``out_dir`` (it holds the lock of its ``summary.json``);
        two batches never mix their results in one directory.
    """
    case_path = Path(case_path).resolve()
    if not case_path.is_file():
        raise InputError(f"case file `{case_path}` does not exist")
    designs = list(samples)
    if not designs:
        raise InputError("no designs to evaluate (`samples` is empty)")
    for i, s in enumerate(designs):
        if not isinstance(s, Mapping):
            raise InputError(f"design {i} is not a mapping of names to values: {s!r}")
    _check_names(case_path, designs)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    try:  # one batch per directory: its summary's lock, held for the whole run
        with output_lock(out / "summary.json", timeout=0):
            return _run_locked(
                case_path, designs, out, executor, max_workers, max_in_flight, on_result
            )
    except FileLockedError as exc:
        if Path(exc.path).resolve() != (out / "summary.json").resolve() or exc.holder is None:
            raise
        raise FileLockedError(
            out.resolve(),
            f"is the output directory of a batch already running: {exc.holder}; "
            "give this batch another directory, or wait for that one to finish",
            holder=exc.holder,
        ) from None


def _check_names(case_path: Path, designs: list[Sample]) -> None:
    """Refuse a name that every design gives and the case does not have (a misspelt CSV column):
    each design would fail the same way.  A bad name in some designs only fails those."""
    from .case import load_case

    common = set(designs[0]).intersection(*designs[1:])
    if not common:
        return
    case = load_case(case_path)
    for key in sorted(common):
        try:
            case.expand([key])
        except InputError as exc:
            raise InputError(f"every design sets {key!r}: {exc}; nothing was run") from None


def _run_locked(
    case_path: Path,
    designs: list[Sample],
    out: Path,
    executor: Any,
    max_workers: int | None,
    max_in_flight: int | None,
    on_result: Callable[[int, dict[str, Any]], None] | None,
) -> BatchReport:
    report = BatchReport()
    records: dict[int, dict[str, Any]] = {}
    todo = []
    for i in range(len(designs)):
        if _result_path(out, i).exists():
            report.skipped.append(i)
            records[i] = {"design": i, "status": "done earlier"}
        else:
            todo.append(i)
    limit = max_in_flight or max(8, 4 * (max_workers or 2))
    with get_executor(executor, max_workers=max_workers) as pool:
        pending: dict[Any, int] = {}
        queue = iter(todo)

        def fill() -> None:
            for i in queue:
                pending[pool.submit(evaluate_design, str(case_path), dict(designs[i]))] = i
                if len(pending) >= limit:
                    return

        fill()
        while pending:
            finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for fut in finished:
                i = pending.pop(fut)
                rec = _finish_one(out, i, designs[i], fut, report)
                records[i] = rec
                if on_result is not None:
                    on_result(i, rec)
            fill()
    report.done.sort()
    report.records = [records[i] for i in sorted(records)]
    with atomic_write(out / "summary.json") as fh:
        json.dump({"case": str(case_path), "designs": report.records}, fh, indent=1)
    return report


def _finish_one(out: Path, i: int, sample: Sample, fut: Any, report: BatchReport) -> dict:
    try:
        res = fut.result()
    except (ShapeParamError, ArithmeticError, ValueError) as exc:
        msg = f"{type(exc).__name__}: {exc}"
        with atomic_write(_error_path(out, i)) as fh:
            json.dump(
                {"design": i, "sample": {k: _jsonable(v) for k, v in sample.items()}, "error": msg},
                fh,
                indent=1,
            )
        report.failed[i] = msg
        return {"design": i, "status": "failed", "error": msg}
    _write_result(out, i, sample, res)
    _error_path(out, i).unlink(missing_ok=True)
    report.done.append(i)
    return {
        "design": i,
        "status": "done",
        "max_residual": res["max_residual"] if math.isfinite(res["max_residual"]) else None,
        "energy": res["energy"] if math.isfinite(res["energy"]) else None,
        "converged": res["converged"],
        "flipped": len(res["flipped"]),
        "seconds": res["seconds"],
    }

"""Shared pieces of the workflow commands: progress, loading, output checks, tables, JSON.

Progress bars, spinners and warnings go to stderr; tables or the single ``--json`` document go
to stdout, so ``shapeparam deform ... --json | jq`` sees only JSON.  A failure in ``--json``
mode also prints ``{"ok": false, "error": ...}`` on stdout before the error propagates to
:func:`shapeparam.cli.main` (exit code 1).
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import click
import numpy as np

__all__ = [
    "apply_assignments",
    "check_bounds",
    "check_folds",
    "check_outputs",
    "check_targets_met",
    "emit_json",
    "finite_or_none",
    "json_errors",
    "load",
    "met_tolerance",
    "parameter_rows",
    "residual_table",
    "solve",
    "status",
    "stderr_console",
    "stdout_console",
    "warn_out_of_bounds",
    "write_all",
]


def stderr_console() -> Any:
    from rich.console import Console

    return Console(stderr=True)


def stdout_console() -> Any:
    from rich.console import Console

    return Console()


def finite_or_none(x: float) -> float | None:
    """``x``, or None when it is infinite (strict JSON has no Infinity)."""
    return float(x) if math.isfinite(x) else None


def emit_json(document: dict[str, Any]) -> None:
    """Print one JSON document on stdout (non-finite numbers are an error, never written)."""
    from ._guard import json_stream

    text = json.dumps({"ok": True, **document}, indent=2, allow_nan=False)
    stream = json_stream()
    stream.write(text + "\n")
    stream.flush()


@contextlib.contextmanager
def json_errors(as_json: bool) -> Iterator[None]:
    """Kept for the commands' structure: errors are reported by :func:`shapeparam.cli.main`
    (as JSON on stdout in ``--json`` mode, see :mod:`shapeparam.cli._guard`)."""
    yield


def write_all(writers: Sequence[tuple[Path, Any]]) -> None:
    """Run ``(path, write)`` pairs so that either every output is written or none changes.

    Each write is atomic on its own; when a later one fails, the files written before it are
    removed again, or restored from a hard-link (or copy) backup when they existed before.  The
    locks of all the outputs are held from the first write to the last, so another process
    writing some of the same files cannot leave a set mixed from two runs.
    """
    from ..io.locking import output_locks

    writers = [(Path(path), write) for path, write in writers]
    with output_locks(path for path, _ in writers):
        _write_all_locked(writers)


def _write_all_locked(writers: Sequence[tuple[Path, Any]]) -> None:
    import os
    import secrets
    import shutil

    done: list[tuple[Path, Path | None]] = []
    try:
        for path, write in writers:
            path = Path(path)
            backup = None
            if path.is_file():
                backup = path.with_name(f".{path.name[:200]}.{secrets.token_hex(6)}.bak")
                try:
                    os.link(path, backup)
                except OSError:
                    shutil.copy2(path, backup)
            done.append((path, backup))
            write()
    except BaseException:
        for path, backup in reversed(done):
            if backup is not None:
                os.replace(backup, path)
            else:
                path.unlink(missing_ok=True)
        raise
    for _, backup in done:
        if backup is not None:
            backup.unlink(missing_ok=True)


def met_tolerance(case: Any) -> float:
    """Largest residual that counts as met: ``1e-8`` times the geometry's size."""
    b = case.model.geometry.bounds
    return 1e-8 * max(float(np.max(b[1] - b[0])), 1.0)


def check_targets_met(case: Any, rows: list[dict[str, Any]], best_fit: bool) -> list[dict]:
    """The parameters whose targets are missed; an error unless ``best_fit``.

    Raises
    ------
    TargetsNotMetError
        Some target is missed by more than :func:`met_tolerance` and ``best_fit`` is false;
        the message says which and by how much.
    """
    from ..errors import TargetsNotMetError

    tol = met_tolerance(case)
    missed = [
        {
            "name": r["name"],
            "max_residual": r["max_residual"],
            **{k: r[k] for k in ("target", "value", "residual") if k in r},
        }
        for r in rows
        if not r["max_residual"] <= tol
    ]
    if missed and not best_fit:
        worst = ", ".join(f"{m['name']} by {m['max_residual']:.3g}" for m in missed[:8])
        more = f" and {len(missed) - 8} more" if len(missed) > 8 else ""
        raise TargetsNotMetError(
            f"{len(missed)} of {len(rows)} targets not met (best least-squares fit): missed "
            f"{worst}{more}; nothing written. Pass --best-fit to accept the best fit",
            missed=missed,
        )
    return missed


def check_bounds(case: Any, ignore_bounds: bool) -> None:
    """A usage error for a target outside its bounds, unless ``ignore_bounds``."""
    if ignore_bounds:
        return
    for q in case.quantities():
        if not q.in_bounds:
            raise click.BadParameter(
                f"{q.label} = {q.value:.6g} is outside its bounds [{q.lower:g}, {q.upper:g}]; "
                "pass --ignore-bounds to go ahead",
                param_hint="'--set'",
            )


def load(path: Path) -> Any:
    """Load a case file with a progress bar on stderr."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn

    from ..case import load_case

    console = stderr_console()
    with Progress(
        SpinnerColumn(),
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    ) as bar:
        task = bar.add_task(f"loading {path.name}", total=None)

        def progress(stage: str, done: int, total: int) -> None:
            bar.update(task, description=f"{path.name}: {stage}", completed=done, total=total)

        return load_case(path, progress=progress)


def apply_assignments(case: Any, assignments: Sequence[tuple[str, Any]]) -> None:
    """``--set`` values into the case; an unknown name is a usage error (exit code 2)."""
    from ..errors import InputError

    if not assignments:
        return
    try:
        case.set(dict(assignments))
    except InputError as exc:
        raise click.BadParameter(str(exc), param_hint="'--set'") from None


def check_outputs(outputs: Sequence[Path | None], case: Any, force: bool) -> None:
    """Refuse an output equal to an input (unless ``force``) or to another output."""
    import os

    from ..errors import InputError
    from ..io import refuse_overwrite

    given = [Path(o) for o in outputs if o is not None]
    for out in given:
        refuse_overwrite(out, case.sources, force)
        if (
            not force
            and out.is_file()
            and not (out.stat().st_mode & 0o222 and os.access(out, os.W_OK))
        ):
            raise InputError(
                f"refusing to replace the read-only file `{out}`; choose another "
                "output path or force it (--force)"
            )
    resolved = [o.resolve() for o in given]
    if len(set(resolved)) != len(resolved):
        raise InputError("two outputs name the same file")


def status(what: str) -> Any:
    """A spinner on stderr while the block runs (nothing when stderr is not a terminal)."""
    console = stderr_console()
    if not console.is_terminal:
        return contextlib.nullcontext()
    return console.status(what)


def solve(case: Any, what: str = "solving") -> Any:
    """Set up the parameter system (energy matrix, factorization), then solve, each under a
    spinner on stderr."""
    prepare = getattr(case.model, "prepare", None)
    if prepare is not None:
        with status("building the energy and factorizing the constraint system"):
            prepare()
    import warnings

    from ..errors import FoldWarning

    with status(what), warnings.catch_warnings():
        warnings.simplefilter("ignore", FoldWarning)  # check_folds reports them
        return case.solve()


def _check_outline(points: Any, geometry: Any, allow_folds: bool) -> None:
    """A closed 2D outline that was simple and now crosses itself is a fold too."""
    from ..errors import FoldedSurfaceError
    from ..io.airfoil_dat import first_crossing

    crossing = first_crossing(points)
    if crossing is None or first_crossing(geometry.points) is not None:
        return
    i, j = crossing
    n = len(points)
    what = (
        f"the solved outline crosses itself (segment {i}-{i + 1} crosses segment {j}-{(j + 1) % n})"
    )
    if not allow_folds:
        raise FoldedSurfaceError(
            f"{what}; nothing written. Change the targets (a thickness or an area below zero?), "
            "or pass --allow-folds to accept the shape",
            flipped=[i, j],
        )
    stderr_console().print(f"[yellow]folds accepted[/yellow]: {what}", highlight=False)


def check_folds(case: Any, result: Any, allow_folds: bool) -> list[int]:
    """The elements the solve turned over; an error unless ``allow_folds``.

    Returns
    -------
    list of int
        The flipped faces (3D) or segments (2D), ``result.flipped``.

    Raises
    ------
    FoldedSurfaceError
        Some element turned over, or a closed 2D outline now crosses itself, and
        ``allow_folds`` is false; the message names the elements (the crossing segments).
    """
    from ..errors import FoldedSurfaceError

    flipped = [int(i) for i in getattr(result, "flipped", [])]
    geometry = case.model.geometry
    if not flipped and geometry.dim == 2 and geometry.closed:
        _check_outline(result.points, geometry, allow_folds)
    if not flipped:
        return []
    if geometry.faces is not None and geometry.dim == 3:
        word, total = "face", len(geometry.faces)
    else:
        word = "segment"
        total = geometry.n_points if geometry.closed else geometry.n_points - 1
    shown = ", ".join(map(str, flipped[:8])) + (", ..." if len(flipped) > 8 else "")
    what = f"{len(flipped)} of {total} {word}s turned over ({word}s {shown})"
    if not allow_folds:
        raise FoldedSurfaceError(
            f"the solved surface folds onto itself: {what}; nothing written. Change the "
            "targets, or pass --allow-folds to accept the shape",
            flipped=flipped,
        )
    stderr_console().print(f"[yellow]folds accepted[/yellow]: {what}", markup=True, highlight=False)
    return flipped


def _fmt(values: Sequence[float]) -> str:
    vals = list(values)
    if len(vals) > 3:
        return f"{len(vals)} values"
    return ", ".join(f"{v:.4g}" for v in vals)


def parameter_rows(case: Any, result: Any) -> list[dict[str, Any]]:
    """One JSON-able row per parameter (section groups with their inputs)."""
    model = case.model
    values = case.design.values if case.design is not None else {}
    rows = []
    for p in model.parameters:
        res = np.asarray(result.residuals[p.name])
        spec = case.specs.get(p.name)
        kind = spec[1].get("kind", p.kind) if spec is not None and spec[0] == id(p) else p.kind
        row: dict[str, Any] = {
            "name": p.name,
            "kind": kind,
            "role": case.role(p.name),
            "max_residual": float(np.abs(res).max(initial=0.0)),
        }
        if p.name in case.groups:
            group = case.groups[p.name]
            labels = list(group.inputs)
            row["inputs"] = {k: values[f"{p.name}.{k}"] for k in group.keys}
            targets = [values[lab] for lab in labels]
        else:
            labels = [f"{p.name}.{c}" for c in p.labels()]
            targets = np.asarray(result.targets[p.name]).tolist()
            row["labels"] = labels
            row["target"] = targets
            row["value"] = np.asarray(result.values[p.name]).tolist()
            row["residual"] = res.tolist()
        bounds = [case.bounds.get(lab, (-math.inf, math.inf)) for lab in labels]
        if any(math.isfinite(lo) or math.isfinite(hi) for lo, hi in bounds):
            row["bounds"] = {
                lab: [finite_or_none(lo), finite_or_none(hi)]
                for lab, (lo, hi) in zip(labels, bounds)
            }
            row["in_bounds"] = all(lo <= t <= hi for t, (lo, hi) in zip(targets, bounds))
        rows.append(row)
    return rows


def residual_table(rows: list[dict[str, Any]], title: str) -> Any:
    """A rich table of :func:`parameter_rows`."""
    from rich.table import Table

    table = Table(title=title)
    for col in ("parameter", "role", "target", "value", "residual", "bounds"):
        table.add_column(
            col,
            justify="right" if col == "residual" else "left",
            no_wrap=col in ("parameter", "role", "residual"),
        )
    for r in rows:
        if "inputs" in r:
            moved = {
                k: v
                for k, v in r["inputs"].items()
                if v != (1.0 if k in ("scale", "thickness") else 0.0)
            }
            target = " ".join(f"{k}={v:.6g}" for k, v in moved.items()) or "rest"
            value = "rigid"
        else:
            target, value = _fmt(r["target"]), _fmt(r["value"])
        bounds = ""
        if "bounds" in r:
            bounds = "ok" if r["in_bounds"] else "[red]outside[/red]"
        role = "variable" if r["role"] == "design-variable" else "constraint"
        table.add_row(r["name"], role, target, value, f"{r['max_residual']:.1e}", bounds)
    return table


def section_table(motions: list[dict[str, Any]], title: str) -> Any:
    """A rich table of :func:`shapeparam.case.motion.section_motions`: how far each free section
    moved."""
    from rich.table import Table

    table = Table(title=title)
    table.add_column("section", no_wrap=True)
    for col in ("moved/chord", "twist °", "rotation °", "chord ×", "shape % c"):
        table.add_column(col, justify="right", no_wrap=True)
    table.caption = (
        "moved: centroid shift; twist: about the span axis, nose up +; rotation: best-fit, all "
        "axes; shape: max deviation from the moved airfoil"
    )
    for m in motions:
        table.add_row(
            m["name"],
            f"{m['translation_chords']:.3g}",
            f"{m['twist_deg']:+.2f}",
            f"{m['rotation_deg']:.2f}",
            f"{m['chord_ratio']:.4f}",
            f"{m['distortion_pct']:.3g}",
        )
    return table


def warn_out_of_bounds(rows: list[dict[str, Any]]) -> None:
    """A warning on stderr for every parameter set outside its bounds."""
    console = stderr_console()
    for r in rows:
        if r.get("in_bounds") is False:
            console.print(f"[yellow]warning[/yellow]: {r['name']!r} is outside its bounds")

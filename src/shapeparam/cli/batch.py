"""``shapeparam batch``: evaluate many designs of a case, on a process pool or a Dask cluster."""

from __future__ import annotations

from pathlib import Path

import click

from . import _workflow_support as support
from .options import json_option

__all__ = ["batch"]


@click.command()
@click.argument(
    "case_file", metavar="CASE.toml", type=click.Path(exists=True, dir_okay=False, path_type=Path)
)
@click.option(
    "--samples",
    "samples_file",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Designs: CSV (a header of --set names, one row per design) or JSON list.",
)
@click.option(
    "--out",
    "out_dir",
    default="out/batch",
    show_default=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Directory of the results (design-NNNNN.npz, summary.json); resumable.",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Worker processes of the local pool (default: one per core).",
)
@click.option(
    "--scheduler",
    metavar="ADDRESS",
    default=None,
    help="Run on a Dask cluster (tcp://host:8786); needs shapeparam[dask].",
)
@click.option("--serial", is_flag=True, help="Evaluate in this process, in order.")
@json_option()
def batch(
    case_file: Path,
    samples_file: Path,
    out_dir: Path,
    workers: int | None,
    scheduler: str | None,
    serial: bool,
    as_json: bool,
) -> None:
    """Evaluate many designs of CASE.toml and stream each result to --out as it finishes.

    Designs already in --out are skipped (an interrupted batch resumes); a design that fails is
    reported with its error and the others go on.  Exit status 1 if any design failed.
    """
    from ..batch import read_samples, run_batch
    from ..errors import InputError

    with support.json_errors(as_json):
        if serial and scheduler:
            raise InputError("--serial and --scheduler exclude each other")
        samples = read_samples(samples_file)
        client = None
        executor = "serial" if serial else None
        if scheduler:
            try:
                from dask.distributed import Client
            except ImportError as exc:
                raise InputError(
                    "--scheduler needs the `dask` extra: pip install 'shapeparam[dask]'"
                ) from exc
            client = executor = Client(scheduler)
        try:
            report = _run(case_file, samples, out_dir, executor, workers, as_json, run_batch)
        finally:
            if client is not None:
                client.close()
    folded = [r["design"] for r in report.records if r.get("flipped")]
    summary = {
        "case": str(case_file),
        "out": str(out_dir),
        "designs": len(samples),
        "done": len(report.done),
        "skipped": len(report.skipped),
        "failed": {str(k): v for k, v in sorted(report.failed.items())},
        "folded": folded,
    }
    if folded:  # not an error per design (an explorer may pass folds), never silent
        support.stderr_console().print(
            f"[yellow]{len(folded)} design(s) fold the surface[/yellow] (elements turned over; "
            f"`flipped` in their .npz): designs {', '.join(map(str, folded[:20]))}"
            + (", ..." if len(folded) > 20 else ""),
            highlight=False,
        )
    if as_json:
        support.emit_json(summary)
    else:
        console = support.stdout_console()
        console.print(
            f"{len(report.done)} designs evaluated, {len(report.skipped)} already "
            f"done, {len(report.failed)} failed; results in {out_dir}"
        )
        for i, msg in sorted(report.failed.items()):
            console.print(f"  design {i}: {msg}", markup=False, highlight=False)
    if report.failed:
        raise SystemExit(1)


def _run(case_file, samples, out_dir, executor, workers, as_json, run_batch):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    console = support.stderr_console()
    with Progress(
        TextColumn("designs"),
        BarColumn(),
        MofNCompleteColumn(),
        console=console,
        transient=True,
        disable=as_json or not console.is_terminal,
    ) as bar:
        task = bar.add_task("designs", total=len(samples))
        return run_batch(
            case_file,
            samples,
            out_dir,
            executor=executor,
            max_workers=workers,
            on_result=lambda i, rec: bar.advance(task),
        )

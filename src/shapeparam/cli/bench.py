"""``shapeparam bench``: the same problems on every installed deformation backend.

The harness is the library module :mod:`shapeparam.benchmark` (problems, measures, one case,
configurations registered by each backend's plugin); this command runs it, prints a rich table
and writes a PNG (:mod:`shapeparam.plotting.bench`) and optionally JSON.
``benchmarks/bench_backends.py`` times the same cases with pytest-benchmark.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import click

from ..benchmark.problems import PROBLEMS

__all__ = ["bench"]


def _fmt(v: Any, spec: str) -> str:
    return "—" if v is None else format(v, spec)


# ==================================================================================== command
@click.command()
@click.option(
    "-p",
    "--problem",
    "problems",
    multiple=True,
    type=click.Choice(list(PROBLEMS)),
    help="Problems to run (repeatable); default all three.",
)
@click.option(
    "-b",
    "--backend",
    "backends",
    multiple=True,
    help="Backend or configuration labels to run (repeatable); default all installed.",
)
@click.option(
    "--repeat",
    default=5,
    show_default=True,
    type=click.IntRange(1),
    help="Deformations (target sets) timed per case.",
)
@click.option(
    "--scale",
    default=1.0,
    show_default=True,
    type=click.FloatRange(1e-4, 1.0),
    help="Multiply the vertex counts (smoke runs).",
)
@click.option(
    "--plot",
    "plot_path",
    default="bench-backends.png",
    show_default=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Where to write the PNG.",
)
@click.option(
    "--json",
    "json_path",
    default=None,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write the results and the machine description as JSON.",
)
def bench(
    problems: tuple[str, ...],
    backends: tuple[str, ...],
    repeat: int,
    scale: float,
    plot_path: Path,
    json_path: Path | None,
) -> None:
    """Compare the installed backends on the airfoil, wing and large-surface problems."""
    from rich.console import Console
    from rich.progress import Progress
    from rich.table import Table

    from ..benchmark import CaseResult, configs_for, machine, run_case, scaled_problem
    from ..io.atomic import atomic_write
    from ..plotting.bench import plot_results

    console = Console()
    configs = configs_for(None, backends or None)
    if not configs:
        raise click.ClickException(f"no installed backend matches {', '.join(backends)}")
    names = list(problems or PROBLEMS)
    results: list[CaseResult] = []
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("benchmark", total=len(names) * len(configs))
        for name in names:
            progress.update(task, description=f"building {name}")
            problem = scaled_problem(name, scale, repeat)
            for cfg in configs:
                progress.update(task, description=f"{name}: {cfg.label}")
                if cfg.problems is not None and name not in cfg.problems:
                    results.append(
                        CaseResult(
                            name,
                            cfg.label,
                            problem.geometry.n_points,
                            error="skipped (not configured for this problem)",
                        )
                    )
                else:
                    results.append(run_case(problem, cfg))
                progress.advance(task)
    info = machine()
    table = Table(
        title="shapeparam bench",
        caption=(
            f"{info['cpu']}, {info['cores']} cores, {info['memory_gb']} GB; "
            f"Python {info['python']}, "
            f"numpy {info['numpy']}, scipy {info['scipy']}; BLAS threads {info['blas_threads']}; "
            f"load {info['load_1min']}"
        ),
    )
    for col in (
        "problem",
        "backend",
        "vertices",
        "unknowns",
        "set-up s",
        "deform s",
        "peak MB",
        "residual",
        "roughness",
        "spread",
        "iter",
    ):
        table.add_column(col, justify="left" if col in ("problem", "backend") else "right")
    notes = []
    for r in results:
        if r.error:
            notes.append(f"[red]{r.problem} / {r.config}[/red]: {r.error}")
            table.add_row(
                r.problem, r.config, str(r.n_points), "", "[red]—[/red]", "", "", "", "", "", ""
            )
            continue
        table.add_row(
            r.problem,
            r.config,
            str(r.n_points),
            str(r.n_dof + r.n_values),
            _fmt(r.setup_s, ".3g"),
            _fmt(r.deform_s, ".3g"),
            _fmt(r.peak_mb, ".1f"),
            _fmt(r.residual, ".1e"),
            _fmt(r.roughness, ".3f"),
            _fmt(r.spread, ".3f"),
            str(r.iterations),
        )
    console.print(table)
    for note in notes:
        console.print(note)
    ok = [r for r in results if not r.error]
    if ok:
        console.print(f"plot: {plot_results(ok, plot_path)}")
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(json_path) as fh:
            json.dump({"machine": info, "results": [asdict(r) for r in results]}, fh, indent=2)
        console.print(f"json: {json_path}")

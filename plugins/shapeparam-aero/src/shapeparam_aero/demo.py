"""``shapeparam demo airfoil-opt``: the paper's two-phase transonic airfoil optimization (§5.B).

Comes with the aerodynamics plugin (``pip install -e plugins/shapeparam-aero``; pytsfoil needs
gfortran).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import click

from shapeparam.cli.options import out_dir_option


class Mesh(click.ParamType):
    """``200x80x100``: TSFOIL mesh points along x, along y, and on the chord."""

    name = "NXxNYxNC"

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[int, int, int]:
        if isinstance(value, tuple):
            return value
        try:
            mesh = tuple(int(s) for s in str(value).lower().split("x"))
        except ValueError:
            self.fail(f"{value!r} is not a mesh like 200x80x100", param, ctx)
        if len(mesh) != 3:
            self.fail(f"{value!r}: give three numbers n_x x n_y x n_chord", param, ctx)
        return mesh  # type: ignore[return-value]


#: ``--quick``: coarse meshes, 2 + 1 iterations, and the validation at fixed lift only (the
#: validation on the fine mesh took 8 of the 11 minutes); see docs/airfoil-optimization.md for
#: the time measured.
QUICK = {
    "mesh": (120, 60, 60),
    "validation_mesh": (160, 64, 80),
    "phase1_iterations": 2,
    "phase2_iterations": 1,
    "validate_at_alpha": False,
}


@click.command()
@out_dir_option(default="out/airfoil-opt")
@click.option(
    "--phase1-iterations",
    type=click.IntRange(min=0),
    default=None,
    help="SLSQP iterations of phase I  [default: 20; --quick: 2]",
)
@click.option(
    "--phase2-iterations",
    type=click.IntRange(min=0),
    default=None,
    help="SLSQP iterations of phase II  [default: 10; --quick: 1]",
)
@click.option(
    "--mesh",
    type=Mesh(),
    default=None,
    metavar="NXxNYxNC",
    help="TSFOIL mesh of the optimization  [default: 160x64x80; --quick: 120x60x60]",
)
@click.option(
    "--validation-mesh",
    type=Mesh(),
    default=None,
    metavar="NXxNYxNC",
    help="TSFOIL mesh of the final fixed-lift analyses  [default: 200x80x100; --quick: 160x64x80]",
)
@click.option("--no-validate", is_flag=True, help="Skip the fixed-lift re-analysis.")
@click.option(
    "--workers",
    type=click.IntRange(min=0),
    default=2,
    show_default=True,
    help="Flow-analysis worker processes (0: in this process).",
)
@click.option(
    "--points",
    "n_points",
    type=click.IntRange(min=41),
    default=201,
    show_default=True,
    help="Vertices of the NACA 0012 polyline.",
)
@click.option(
    "--checkpoint",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Checkpoint file  [default: OUT/checkpoint.json]",
)
@click.option("--fresh", is_flag=True, help="Ignore an existing checkpoint and start afresh.")
@click.option(
    "--quick",
    is_flag=True,
    help="A run of a few minutes: coarse meshes, 2 + 1 iterations, validation at fixed lift "
    "only (explicit options win).",
)
def airfoil_opt(
    out: Path,
    phase1_iterations: int | None,
    phase2_iterations: int | None,
    mesh: tuple[int, int, int] | None,
    validation_mesh: tuple[int, int, int] | None,
    no_validate: bool,
    workers: int,
    n_points: int,
    checkpoint: Path | None,
    fresh: bool,
    quick: bool,
) -> None:
    """Paper §5.B: two-phase constrained drag minimisation of the NACA 0012 at M 0.75.

    Phase I optimizes 15 geometric design variables (thickness at 30 % and 60 % chord, which may
    grow but not shrink, with freely moving stations; a minimum thickness at 8 % chord; four
    pilot points) plus one angle of attack per design point (C_L 0.63, 0.42, 0.81) with SLSQP;
    the flow is TSFOIL, its derivatives finite differences in worker processes.  Phase II
    rebases on the phase I airfoil, resets the lattice and adds four pilot points near the
    trailing edge (23 variables).  Writes the Table 2 analogue (report.md, report.json), the
    figures and a checkpoint; running again resumes from the checkpoint.
    """
    from rich.console import Console

    from .study import StudyConfig, run_study

    console = Console(width=max(Console().width, 150))
    preset = QUICK if quick else {}
    options: dict[str, Any] = {
        "mesh": mesh or preset.get("mesh", (160, 64, 80)),
        "phase1_iterations": (
            phase1_iterations
            if phase1_iterations is not None
            else preset.get("phase1_iterations", 20)
        ),
        "phase2_iterations": (
            phase2_iterations
            if phase2_iterations is not None
            else preset.get("phase2_iterations", 10)
        ),
    }
    validation_mesh = validation_mesh or preset.get("validation_mesh", (200, 80, 100))
    config = StudyConfig(
        n_points=n_points,
        validation_mesh=validation_mesh,
        workers=workers,
        validate=not no_validate,
        validate_at_alpha=preset.get("validate_at_alpha", True),
        **options,
    )
    out.mkdir(parents=True, exist_ok=True)
    ck = checkpoint or out / "checkpoint.json"
    console.print(
        f"[bold]Two-phase airfoil optimization[/bold]: mesh "
        f"{'x'.join(map(str, config.mesh))}, {config.phase1_iterations} + "
        f"{config.phase2_iterations} iterations, {workers} workers; checkpoint {ck}"
    )
    progress = _Progress(console, config)
    t0 = time.perf_counter()
    result = run_study(config, checkpoint=ck, resume=not fresh, on_event=progress)
    wall = time.perf_counter() - t0

    from shapeparam.io.atomic import atomic_write

    from .report import markdown, summary, write_figures

    with console.status("drawing figures"):
        figures = write_figures(result, out)
    data = summary(result)
    data["figures"] = [p.name for p in figures]
    with atomic_write(out / "report.json") as fh:
        json.dump(data, fh, indent=1)
    with atomic_write(out / "report.md") as fh:
        fh.write(markdown(result, figures=[p.name for p in figures]))
    _print_table(console, result)
    console.print(
        f"wall time {wall:.0f} s; wrote report.md, report.json and {len(figures)} figures to {out}"
    )


class _Progress:
    """Renders the study's events: one line per iteration, dim lines for the rest."""

    def __init__(self, console: Any, config: Any) -> None:
        self.console = console
        self.config = config
        self.t0 = time.perf_counter()

    def __call__(self, kind: str, data: dict[str, Any]) -> None:
        c = self.console
        clock = f"[dim]{time.perf_counter() - self.t0:7.0f}s[/dim]"
        if kind == "stage":
            extra = ", ".join(f"{k} {v}" for k, v in data.items() if k != "stage")
            c.print(f"{clock} [bold cyan]{data['stage']}[/bold cyan] {extra}")
        elif kind == "iteration":

            def row(values: list[float], spec: str) -> str:
                return " ".join(format(v, spec) for v in values)

            margins = " ".join(f"{k}+{1e3 * v:.2f}" for k, v in data["margin"].items())
            c.print(
                f"{clock} [bold]{data['phase']} it {data['iteration']:2d}[/bold] "
                f"J {data['objective']:.6f} | C_D {row(data['cd'], '.5f')} | "
                f"C_L {row(data['cl'], '.4f')} | a {row(data['alpha'], '.2f')} | "
                f"t-bound(e-3) {margins} | res {data['max_residual']:.0e}"
            )
        elif kind == "gradient":
            tag = "replayed" if data["replayed"] else f"{data['seconds']:.0f} s"
            fail = f", [red]failed {data['failed']}[/red]" if data["failed"] else ""
            c.print(f"{clock} [dim]  gradient: {data['n_cases']} analyses ({tag}){fail}[/dim]")
        elif kind == "evaluation":
            if data["failed"]:
                c.print(
                    f"{clock} [yellow]  analysis failed (line search backs off): "
                    f"{data['failed'][:160]}[/yellow]"
                )
            elif not data["replayed"]:
                c.print(
                    f"{clock} [dim]  design: J {data['objective']:.6f} "
                    f"({data['seconds']:.0f} s)[/dim]"
                )
        elif kind == "restart":
            c.print(f"{clock} [yellow]  SLSQP stopped ({data['message']}); restarting[/yellow]")


def _print_table(console: Any, result: Any) -> None:
    from rich.table import Table

    from .report import TITLES, table2

    rows = table2(result)
    cfg = result.config
    table = Table(title="Table 2 analogue (optimization mesh; paper's Euler values in brackets)")
    for col in ("airfoil", "C_L", "C_D", "L/D", "secondary C_L", "drag reduction", "validated C_D"):
        table.add_column(col, justify="left" if col == "airfoil" else "right")
    for r in rows:
        p = r["paper"]
        v = r.get("validation", {})
        table.add_row(
            TITLES[r["airfoil"]],
            f"{r['cl']:.4f}",
            f"{r['cd']:.5f} [{p['cd']:.4f}]",
            f"{r['ld']:.0f} [{p['ld']}]",
            ", ".join(f"{c:.3f}" for c in r["secondary"])
            + " ["
            + ", ".join(f"{c:.2f}" for c in p["secondary"])
            + "]",
            f"{100 * r['drag_reduction']:.0f} %",
            f"{v['cd']:.5f}" if v else "-",
        )
    console.print(table)
    if cfg.validate:
        console.print(
            f"validated: fixed lift on the {'x'.join(map(str, cfg.validation_mesh))} mesh"
        )

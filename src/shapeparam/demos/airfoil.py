"""``shapeparam demo airfoil``: the paper's Fig. 3–7 study, as PNG figures and a report."""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path
from typing import Any

import click
import numpy as np

from ..cli.options import lattice_shape_option, out_dir_option

TITLES = {
    "least-squares": "least-squares (Eq. 3)",
    "laplacian": "lattice Laplacian (Eq. 9-10)",
    "elastic": "elastic (Eq. 11-13)",
}
FIGURES = {
    "least-squares": "fig3-least-squares.png",
    "laplacian": "fig5-laplacian.png",
    "elastic": "fig6-elastic.png",
}


@click.command()
@out_dir_option(default="out/airfoil")
@click.option(
    "--points",
    "n_points",
    default=201,
    show_default=True,
    type=click.IntRange(min=7),
    help="Vertices of the NACA 0012 polyline.",
)
@lattice_shape_option("--coarse", default="6x4", help="Coarse lattice, control points per axis.")
@lattice_shape_option("--fine", default="18x10", help="Fine lattice, control points per axis.")
@click.option(
    "--lift",
    default=0.05,
    show_default=True,
    type=float,
    help="Upward move of the upper pilot point at 40 % chord, in chords.",
)
def airfoil(
    out: Path, n_points: int, coarse: tuple[int, ...], fine: tuple[int, ...], lift: float
) -> None:
    """Paper Fig. 3-7: one constrained NACA 0012 deformation, three energies, two lattices.

    The upper pilot point at 40 % chord moves up by LIFT while the leading edge, the trailing
    edge and the lower point at 40 % chord stay pinned.  Writes fig3/fig5/fig6 (each energy on
    the coarse and fine lattice), fig7 (Laplacian vs elastic: same constraints, different
    deformations), sensitivity.png (surface sensitivity to the moved pilot point) and
    report.md / report.json (timings, residuals, energies, resolution sensitivity, spread).
    """
    from rich.console import Console
    from rich.table import Table

    from .airfoil_study import ENERGIES, run_study

    console = Console()
    if len(coarse) != 2 or len(fine) != 2:
        raise click.BadParameter("the airfoil lattices are 2D: give two numbers like 6x4")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with console.status("solving 3 energies x 2 lattices"):
        study = run_study(n_points=n_points, coarse=coarse, fine=fine, lift=lift)
    elapsed = time.perf_counter() - t0
    with console.status("drawing figures"):
        written = _figures(study, out)
    summary = study.summary()
    summary["wall_s"] = elapsed
    summary["machine"] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
    }
    summary["figures"] = [p.name for p in written]
    from ..io.atomic import atomic_write

    with atomic_write(out / "report.json") as fh:
        json.dump(summary, fh, indent=2)
    with atomic_write(out / "report.md") as fh:
        fh.write(_markdown(summary))

    table = Table(title=f"NACA 0012, {n_points} vertices: Fig. 3-7 study")
    for col in (
        "energy",
        "lattice",
        "set-up ms",
        "solve ms",
        "max residual",
        "DᵀKD",
        "far field",
        "mean |u|",
    ):
        table.add_column(col, justify="right" if col not in ("energy", "lattice") else "left")
    for row in summary["cases"]:
        table.add_row(
            row["energy"],
            "x".join(map(str, row["shape"])),
            f"{1e3 * row['setup_s']:.1f}",
            f"{1e3 * row['solve_s']:.2f}",
            f"{row['max_residual']:.1e}",
            f"{row['energy_value']:.3e}",
            f"{row['far_field']:.3f}",
            f"{row['mean_displacement']:.3f}",
        )
    console.print(table)
    rc = summary["resolution_change"]
    console.print(
        "change of the surface deformation from the coarse to the fine lattice: "
        + ", ".join(f"{e} {100 * rc[e]:.0f} %" for e in ENERGIES)
    )
    console.print(f"wrote {len(written)} figures and report.md/report.json to {out}")


def _figures(study: Any, out: Path) -> list[Path]:
    from ..plotting import draw_lattice, draw_pilots, draw_polyline, new_figure, save_figure

    foil = study.airfoil
    moved, pinned = [study.moved_vertex], study.pinned_vertices
    written = []

    def panel(ax, case, color="tab:blue", label=None, lattice=True):
        model = case.model
        if lattice:
            draw_lattice(ax, model.deformer, model.D, color="0.6")
        draw_polyline(ax, foil.points, color="0.3", lw=1.0, ls="--", label="baseline")
        draw_polyline(ax, model.points, color=color, lw=1.6, label=label or "deformed")
        draw_pilots(ax, model.points, moved, pinned)
        ax.set_aspect("equal")
        ax.set_xlim(-0.2, 1.2)
        ax.set_ylim(-0.25, 0.3)
        ax.set_xticks([])
        ax.set_yticks([])

    for energy, fname in FIGURES.items():
        fig, axes = new_figure(1, 2, width=6.0, height=2.8)
        for ax, res in zip(axes[0], ("coarse", "fine")):
            case = study.case(energy, res)
            panel(ax, case)
            ax.set_title(f"{'x'.join(map(str, case.lattice_shape))} lattice", fontsize=10)
        axes[0, 0].legend(loc="lower left", fontsize=7, ncol=2)
        change = study.resolution_changes()[energy]
        fig.suptitle(
            f"{TITLES[energy]}: coarse -> fine changes the deformation by {100 * change:.0f} %",
            fontsize=11,
        )
        save_figure(fig, out / fname)
        written.append(out / fname)

    fig, axes = new_figure(1, 2, width=6.0, height=2.8)
    for ax, energy, color in zip(axes[0], ("laplacian", "elastic"), ("tab:green", "tab:purple")):
        case = study.case(energy, "fine")
        panel(ax, case, color=color, label=energy)
        ax.set_title(
            f"{TITLES[energy]}: max residual {case.max_residual:.0e}, "
            f"far field {case.far_field:.2f}",
            fontsize=9,
        )
    fig.suptitle("Fig. 7: two lattice deformations satisfying the same constraints", fontsize=11)
    save_figure(fig, out / "fig7-ambiguity.png")
    written.append(out / "fig7-ambiguity.png")

    fig, axes = new_figure(1, 3, width=4.4, height=2.0)
    for ax, energy in zip(axes[0], ENERGIES_ORDER):
        case = study.case(energy, "fine")
        S = case.model.sensitivities(["top"]).reshape(foil.n_points, 2)
        mag = np.linalg.norm(S, axis=1)
        pts = foil.points
        sc = ax.scatter(pts[:, 0], pts[:, 1], c=mag, cmap="Blues", s=9, vmin=0, vmax=1)
        draw_pilots(ax, pts, moved, pinned)
        ax.set_aspect("equal")
        ax.set_xlim(-0.05, 1.05)
        ax.set_ylim(-0.12, 0.12)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"{energy}: |dT/dy_top|", fontsize=9)
    fig.colorbar(sc, ax=axes[0].tolist(), shrink=0.8, label="sensitivity")
    save_figure(fig, out / "sensitivity.png")
    written.append(out / "sensitivity.png")
    return written


ENERGIES_ORDER = ("least-squares", "laplacian", "elastic")


def _markdown(summary: dict[str, Any]) -> str:
    lines = [
        "# NACA 0012: energies and lattice resolution (paper Fig. 3-7)",
        "",
        f"{summary['n_points']} vertices; the upper pilot point at 40 % chord (vertex "
        f"{summary['moved_vertex']}) moves up {summary['lift']} chords; vertices "
        f"{summary['pinned_vertices']} are pinned.  Lattices: coarse "
        f"{'x'.join(map(str, summary['lattices']['coarse']))}, fine "
        f"{'x'.join(map(str, summary['lattices']['fine']))}.",
        "",
        "| energy | lattice | set-up (ms) | solve (ms) | max residual | energy DᵀKD | far field "
        "| mean abs(u) |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in summary["cases"]:
        lines.append(
            f"| {r['energy']} | {'x'.join(map(str, r['shape']))} | {1e3 * r['setup_s']:.1f} | "
            f"{1e3 * r['solve_s']:.2f} | {r['max_residual']:.1e} | {r['energy_value']:.3e} | "
            f"{r['far_field']:.3f} | {r['mean_displacement']:.3f} |"
        )
    rc = summary["resolution_change"]
    lines += [
        "",
        "Far field: the largest surface displacement more than 0.3 chords from the moved pilot "
        "point; mean abs(u): the mean surface displacement; both as fractions of the pilot "
        "point's move (smaller is more local).",
        "",
        "Change of the surface deformation when only the lattice is refined, "
        "‖u_fine − u_coarse‖/‖u_fine‖:",
        "",
        "| energy | change |",
        "|---|---:|",
    ]
    lines += [f"| {e} | {100 * v:.1f} % |" for e, v in rc.items()]
    lines += ["", f"Wall time {summary['wall_s']:.2f} s on {summary['machine']['platform']}.", ""]
    return "\n".join(lines)

"""``shapeparam demo nested-lattice``: paper Fig. 1b, a coarse global and a fine local lattice.

An airfoil sits in a coarse global lattice; a fine local lattice at the leading edge rides on
it (its controls are embedded in the global one) and adds local detail.  One elastic solve
moves a mid-chord pilot point (a global change, carried by the coarse lattice) and droops the
leading edge (a local change, made by the fine lattice), with the trailing edge pinned.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import click
import numpy as np

from ..cli.options import lattice_shape_option, out_dir_option


def run(
    n_points: int = 201,
    coarse: tuple[int, ...] = (6, 4),
    fine: tuple[int, ...] = (7, 6),
    lift: float = 0.02,
    droop: float = 0.012,
) -> dict[str, Any]:
    """Solve the Fig. 1b deformation; returns the model, lattices, result and a summary."""
    import shapeparam as sp
    from shapeparam.lattice.lattice import Lattice
    from shapeparam.lattice.nested import NestedLattice

    foil = sp.airfoil.naca4("0012", n=n_points)
    parent = Lattice.around(foil, shape=coarse, padding=0.15)
    child = Lattice((-0.04, -0.075), (0.24, 0.15), fine, outside="ignore")
    model = sp.ShapeModel(foil, deformer=NestedLattice(parent, [child]), energy="elastic")
    i_le, i_te = foil.nearest((0.0, 0.0)), foil.nearest((1.0, 0.0))
    i_mid = foil.nearest((0.5, 0.06))
    i_up, i_lo = foil.nearest((0.05, 0.03)), foil.nearest((0.05, -0.03))
    model.add(sp.PilotPoint(i_te), name="te")
    mid = model.add(sp.PilotPoint(i_mid, components="y"), name="mid")
    le = model.add(sp.PilotPoint(i_le), name="le")
    up = model.add(sp.PilotPoint(i_up, components="y"), name="le_upper")
    lo = model.add(sp.PilotPoint(i_lo, components="y"), name="le_lower")
    P = foil.points
    t0 = time.perf_counter()
    result = model.solve(
        {
            mid: P[i_mid, 1] + lift,
            le: P[i_le] + [0.0, -droop],
            up: P[i_up, 1] - droop,
            lo: P[i_lo, 1] - droop,
        }
    )
    solve_s = time.perf_counter() - t0
    D = np.asarray(result.D).reshape(-1, 2)
    Dp = D[: parent.n_control]
    carried = model.deformer.carried(0) @ Dp
    (moved_child,) = model.deformer.child_displacements(D)
    Dc = moved_child - carried  # the child's own, acting displacement
    S = model.sensitivities()
    summary = {
        "coarse": list(coarse),
        "fine": list(fine),
        "n_points": n_points,
        "max_residual": float(result.max_residual),
        "energy": float(result.energy),
        "solve_s": solve_s,
        "parent_max_move": float(np.abs(Dp).max()),
        "child_own_max_move": float(np.abs(Dc).max()),
        "child_carried_max_move": float(np.abs(carried).max()),
        "max_jump_at_child_boundary": _boundary_jump(model, result.points, child),
        "sensitivity_columns": model.labels(),
    }
    return {
        "foil": foil,
        "parent": parent,
        "child": child,
        "result": result,
        "Dp": Dp,
        "Dc": Dc,
        "carried": carried,
        "S": S,
        "pilots": {"moved": [i_mid, i_le, i_up, i_lo], "pinned": [i_te]},
        "summary": summary,
    }


def _boundary_jump(model: Any, points: Any, child: Any) -> float:
    """Largest gap of the deformed surface across the child's boundary (between neighbouring
    vertices, one inside the child and one outside, beyond the rest spacing change)."""
    inside = np.asarray(child.basis(model.geometry.points).sum(axis=1)).ravel() > 0
    rest = model.geometry.points
    worst = 0.0
    n = len(inside)
    for i in range(n):
        j = (i + 1) % n
        if inside[i] != inside[j]:
            gap = np.linalg.norm(points[j] - points[i]) - np.linalg.norm(rest[j] - rest[i])
            worst = max(worst, abs(float(gap)))
    return worst


def figure(study: dict[str, Any], path: Path) -> Path:
    """Fig. 1b: both lattices at rest and deformed, the airfoil before and after."""
    from ..plotting import draw_lattice, draw_pilots, draw_polyline, new_figure, save_figure

    fig, axes = new_figure(1, 2, width=6.5, height=3.6)
    foil, parent, child = study["foil"], study["parent"], study["child"]
    new = study["result"].points
    for ax, title, zoom in (
        (axes[0, 0], "global + local lattice", None),
        (axes[0, 1], "leading edge", (-0.08, 0.25, -0.1, 0.09)),
    ):
        draw_lattice(ax, parent, color="0.75", lw=0.6)
        draw_lattice(ax, parent, study["Dp"], color="tab:blue", lw=0.9)
        draw_lattice(ax, child, color="0.8", lw=0.5)
        draw_lattice(ax, child, study["carried"] + study["Dc"], color="tab:orange", lw=0.8)
        draw_polyline(ax, foil.points, color="0.4", lw=1.0, ls="--", label="baseline")
        draw_polyline(ax, new, color="k", lw=1.4, label="deformed")
        draw_pilots(ax, new, study["pilots"]["moved"], study["pilots"]["pinned"])
        ax.set_aspect("equal")
        ax.set_title(title)
        if zoom:
            ax.set_xlim(*zoom[:2])
            ax.set_ylim(*zoom[2:])
    axes[0, 0].plot([], [], color="tab:blue", label="global lattice")
    axes[0, 0].plot([], [], color="tab:orange", label="local lattice (carried + own)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="lower center",
        ncol=6,
        fontsize=8,
        frameon=False,
        bbox_to_anchor=(0.5, -0.06),
    )
    save_figure(fig, path)
    return path


@click.command(name="nested-lattice")
@out_dir_option(default="out/nested-lattice")
@click.option(
    "--points",
    "n_points",
    default=201,
    show_default=True,
    type=click.IntRange(min=21),
    help="Vertices of the NACA 0012 polyline.",
)
@lattice_shape_option("--coarse", default="6x4", help="Global lattice, control points per axis.")
@lattice_shape_option("--fine", default="7x6", help="Local leading-edge lattice.")
@click.option(
    "--lift",
    default=0.02,
    show_default=True,
    type=float,
    help="Upward move of the mid-chord upper pilot point (global change), in chords.",
)
@click.option(
    "--droop",
    default=0.012,
    show_default=True,
    type=float,
    help="Downward move of the leading edge (local change), in chords.",
)
def nested(
    out: Path,
    n_points: int,
    coarse: tuple[int, ...],
    fine: tuple[int, ...],
    lift: float,
    droop: float,
) -> None:
    """Paper Fig. 1b: an airfoil in a coarse global lattice with a fine leading-edge lattice.

    Writes fig1b-nested-lattice.png and report.json (residual, energy, how far each lattice
    moved; sensitivities are exact through both levels).
    """
    if len(coarse) != 2 or len(fine) != 2:
        raise click.BadParameter("the airfoil lattices are 2D: give two numbers like 6x4")
    from ..io.atomic import atomic_write

    out.mkdir(parents=True, exist_ok=True)
    study = run(n_points=n_points, coarse=coarse, fine=fine, lift=lift, droop=droop)
    png = figure(study, out / "fig1b-nested-lattice.png")
    summary = study["summary"] | {"figure": png.name}
    with atomic_write(out / "report.json") as fh:
        json.dump(summary, fh, indent=2)
    click.echo(
        f"global {'x'.join(map(str, coarse))} + local {'x'.join(map(str, fine))} lattice: "
        f"max residual {summary['max_residual']:.2e}, energy {summary['energy']:.3g}; "
        f"global controls moved up to {summary['parent_max_move']:.4f}, local ones carried "
        f"{summary['child_carried_max_move']:.4f} plus their own "
        f"{summary['child_own_max_move']:.4f}"
    )
    click.echo(f"wrote {png} and {out / 'report.json'}")

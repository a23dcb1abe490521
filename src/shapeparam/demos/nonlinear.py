"""``shapeparam demo nonlinear``: nonlinear shape parameters held exactly inside the solve.

Three cases, each solved twice — with and without the nonlinear constraints — so the figures
show what the constraints prevent:

(a) *volume* — a closed ellipsoid whose nose is pulled forward and up by a third of its length
    while its tail is pinned; its enclosed volume stays at the rest value;
(b) *airfoil* — NACA 0012 whose camber changes through pilot points while its cross-section
    area and trailing-edge wedge angle are held; the exact sensitivities are checked against
    finite differences of re-solves;
(c) *wing* — a lofted, swept wing whose root is fixed and whose upper surface is pulled up at
    mid-span while its leading edge stays straight.

The computation is in :mod:`shapeparam.demos.nonlinear_cases`; this module draws the figures
and writes ``nonlinear-*.png``, ``report.json`` and ``report.md`` to ``--out``.
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path
from typing import Any

import click
import numpy as np

from ..cli.options import out_dir_option
from .nonlinear_cases import Case, airfoil_case, lofted_wing, run_all, volume_case, wing_case

__all__ = [
    "airfoil_case",
    "figures",
    "lofted_wing",
    "nonlinear",
    "run_all",
    "volume_case",
    "wing_case",
]


# ---------------------------------------------------------------------- figures
def _mesh_panel(
    ax: Any,
    points: np.ndarray,
    faces: np.ndarray,
    color: str,
    title: str,
    view: tuple[float, float] = (18, -60),
) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tri = points[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-300
    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    shade = 0.35 + 0.65 * np.clip(np.abs(n @ light), 0, 1)
    import matplotlib.colors as mcolors

    rgb = np.array(mcolors.to_rgb(color))
    ax.add_collection3d(Poly3DCollection(tri, facecolors=shade[:, None] * rgb, linewidths=0.0))
    lo, hi = points.min(axis=0), points.max(axis=0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(np.maximum(hi - lo, 0.08 * float(np.max(hi - lo))))
    ax.view_init(*view)
    ax.set_axis_off()
    ax.set_title(title, fontsize=9)


def _silhouette(points: np.ndarray, faces: np.ndarray, axis: int) -> np.ndarray:
    """Silhouette edges ``(e, 2, 2)`` of a closed mesh seen along the axis not in (x, ``axis``).

    An edge is on the outline where its two faces turn opposite ways to the viewer.
    """
    view = 3 - axis  # (x, z) is seen along y, (x, y) along z
    tri = points[faces]
    ny = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[:, view]
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    owner = np.tile(np.arange(len(faces)), 3)
    key = np.sort(e, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, owner = key[order], owner[order]
    pair = np.flatnonzero((key[:-1] == key[1:]).all(axis=1))
    on = np.sign(ny[owner[pair]]) != np.sign(ny[owner[pair + 1]])
    edges = key[pair[on]]
    return points[edges][:, :, [0, axis]]


def _fmt(x: float) -> str:
    return f"{x:.0e}" if x > 0 else "0"


def _figure_volume(case: Case, out: Path) -> Path:
    from ..plotting import new_figure, save_figure

    g = case.model.geometry
    num = case.numbers
    nose, tail = case.model["nose"].vertex, case.model["tail"].vertex
    fig, axes = new_figure(1, 2, width=5.0, height=2.6)
    shapes = (
        (g.points, "0.35", "--", f"baseline, V = {num['rest_volume']:.4f}"),
        (
            case.free.points,
            "tab:red",
            "-",
            f"pilot points only: V {100 * num['unconstrained_volume_change']:+.1f} %",
        ),
        (
            case.model.points,
            "tab:blue",
            "-",
            f"+ volume held: |ΔV|/V = {_fmt(num['volume_relative_error'])}",
        ),
    )
    from matplotlib.collections import LineCollection

    for ax, axis, name in zip(axes[0], (2, 1), ("side view (x, z)", "top view (x, y)")):
        for pts, color, ls, label in shapes:
            ax.add_collection(
                LineCollection(
                    _silhouette(pts, g.faces, axis),
                    colors=color,
                    linestyles=ls,
                    linewidths=1.4,
                    label=label,
                )
            )
        ax.autoscale()
        for pts in (g.points, case.model.points):
            ax.plot(*pts[[nose]][:, [0, axis]].T, "^", color="k", ms=6)
            ax.plot(*pts[[tail]][:, [0, axis]].T, "s", color="k", ms=5)
        ax.annotate(
            "",
            xy=case.model.points[nose, [0, axis]],
            xytext=g.points[nose, [0, axis]],
            arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.0},
        )
        ax.set_aspect("equal")
        ax.set_title(name, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    axes[0, 0].legend(loc="lower center", fontsize=7, bbox_to_anchor=(1.05, -0.42), ncol=3)
    fig.suptitle(
        f"(a) ellipsoid, {num['n_points']} vertices: nose pulled by "
        f"{num['pull_fraction_of_length'] * 100:.0f} % of the length, tail pinned "
        f"({num['iterations']} Newton-KKT iterations)",
        fontsize=10,
    )
    path = out / "nonlinear-volume.png"
    save_figure(fig, path)
    return path


def _figure_airfoil(case: Case, out: Path) -> Path:
    from ..plotting import draw_pilots, draw_polyline, new_figure, save_figure

    foil = case.model.geometry
    num = case.numbers
    fig, axes = new_figure(1, 2, width=5.2, height=2.6, gridspec_kw={"width_ratios": [2.2, 1]})
    pinned = [case.model["le"].vertex, case.model["te-upper"].vertex]
    moved = [p.vertex for p in case.model.parameters if p.name[:2] in ("up", "lo")]
    for ax, zoom in zip(axes[0], (False, True)):
        draw_polyline(ax, foil.points, color="0.4", lw=1.0, ls="--", label="NACA 0012")
        draw_polyline(
            ax,
            case.free.points,
            color="tab:red",
            lw=1.2,
            label=f"pilots only: area {100 * num['unconstrained_area_change']:+.1f} %, "
            f"TE {num['unconstrained_te_angle_deg']:.2f}°",
        )
        draw_polyline(
            ax,
            case.model.points,
            color="tab:blue",
            lw=1.6,
            label=f"area, TE angle held: {num['te_angle_deg']:.2f}°",
        )
        draw_pilots(ax, case.model.points, moved, pinned)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        if zoom:
            ax.set_xlim(0.8, 1.02)
            ax.set_ylim(-0.03, 0.06)
            ax.set_title("trailing edge", fontsize=9)
        else:
            ax.set_xlim(-0.05, 1.05)
            ax.set_ylim(-0.1, 0.16)
            ax.legend(loc="upper center", fontsize=7, bbox_to_anchor=(0.75, -0.04), ncol=2)
    fig.suptitle(
        f"(b) camber +{num['mean_camber_change']:.2f} c, thickness "
        f"+{num['mean_thickness_change']:.2f} c at 30/60/85 % chord; "
        f"area error {_fmt(num['area_relative_error'])}, TE angle error "
        f"{_fmt(num['te_angle_relative_error'])}",
        fontsize=10,
    )
    path = out / "nonlinear-airfoil.png"
    save_figure(fig, path)
    return path


def _figure_wing(case: Case, out: Path) -> Path:
    from ..plotting import new_figure, save_figure

    g = case.model.geometry
    num = case.numbers
    le = np.asarray(num["leading_edge_vertices"])
    pv = num["pilot_vertex"]
    fig = new_figure(1, 1, width=9.5, height=3.4)[0]
    fig.clf()
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    _mesh_panel(
        ax3, case.model.points, g.faces, "tab:blue", "straight leading edge held", view=(24, -130)
    )
    P = case.model.points[le]
    ax3.plot(P[:, 0], P[:, 1], P[:, 2], color="k", lw=1.6)
    ax3.scatter(*case.model.points[[pv]].T, color="k", marker="^", s=30, depthshade=False)
    ax = fig.add_subplot(1, 2, 2)
    y = g.points[le, 1]
    ax.plot(y, g.points[le, 2], color="0.35", ls="--", lw=1.2, label="baseline")
    for m, color, label in (
        (
            case.free,
            "tab:red",
            f"pilot only: off its line by {num['unconstrained_le_max_offset']:.3f}",
        ),
        (case.model, "tab:blue", f"+ collinearity: off by {_fmt(num['le_max_offset'])}"),
    ):
        z = m.points[le, 2]
        ax.plot(m.points[le, 1], z, color=color, marker="o", ms=3, lw=1.4, label=label)
        ax.plot(m.points[le[[0, -1]], 1], z[[0, -1]], color=color, lw=0.6, ls=":")
    ax.axvline(g.points[pv, 1], color="0.6", lw=0.8)
    lo, hi = ax.get_ylim()
    ax.text(
        g.points[pv, 1], lo + 0.55 * (hi - lo), " pilot's span station", fontsize=7, color="0.4"
    )
    ax.set_xlabel("span y")
    ax.set_ylabel("leading-edge height z")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    fig.suptitle(
        f"(c) swept wing, root fixed, upper surface at mid-span pulled up "
        f"{num['lift']} "
        f"(root chord 1); {num['iterations']} iterations",
        fontsize=10,
    )
    path = out / "nonlinear-wing.png"
    save_figure(fig, path)
    return path


def _figure_convergence(cases: list[Case], out: Path) -> Path:
    from ..plotting import new_figure, save_figure

    fig, axes = new_figure(1, 1, width=4.8, height=3.0)
    ax = axes[0, 0]
    for case, marker in zip(cases, "osd"):
        h = np.maximum(np.asarray(case.numbers["history"]), 1e-18)
        ax.semilogy(np.arange(1, h.size + 1), h, marker=marker, label=case.name)
    ax.set_xlabel("Newton-KKT iteration")
    ax.set_ylabel("max |X - F(T)|")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("residual history", fontsize=10)
    path = out / "nonlinear-convergence.png"
    save_figure(fig, path)
    return path


def figures(cases: list[Case], out: Path) -> list[Path]:
    """Write the four figures; returns their paths."""
    by = {c.name: c for c in cases}
    return [
        _figure_volume(by["volume"], out),
        _figure_airfoil(by["airfoil"], out),
        _figure_wing(by["wing"], out),
        _figure_convergence(cases, out),
    ]


# ---------------------------------------------------------------------- report
def _markdown(summary: dict[str, Any]) -> str:
    a, b, c = (summary["cases"][k] for k in ("volume", "airfoil", "wing"))

    def fmt(v: float) -> str:
        return f"{v:.1e}"

    def shape(case: dict[str, Any]) -> str:
        return "x".join(map(str, case["lattice"]))

    rows = [
        (
            f"(a) ellipsoid, {a['n_points']} vertices, {shape(a)} lattice",
            "volume + 2 pilot points",
            a,
            f"volume {fmt(a['volume_relative_error'])} rel.",
            f"volume {100 * a['unconstrained_volume_change']:+.1f} %",
        ),
        (
            f"(b) NACA 0012, {b['n_points']} vertices, {shape(b)} lattice",
            "area + TE angle + 8 pilot values",
            b,
            f"area {fmt(b['area_relative_error'])}, "
            f"TE angle {fmt(b['te_angle_relative_error'])} rel.",
            (
                f"area {100 * b['unconstrained_area_change']:+.1f} %, TE angle "
                f"{b['rest_te_angle_deg']:.2f}° → {b['unconstrained_te_angle_deg']:.2f}°"
            ),
        ),
        (
            f"(c) swept wing, {c['n_points']} vertices, {shape(c)} lattice",
            "leading-edge collinearity + root + pilot",
            c,
            f"LE offset {fmt(c['le_max_offset'])}",
            f"LE offset {c['unconstrained_le_max_offset']:.3f}",
        ),
    ]
    lines = [
        "# Nonlinear shape parameters held exactly",
        "",
        "| case | parameters | iterations | solve (s) | held to | without the constraint |",
        "|---|---|---:|---:|---|---|",
    ]
    lines += [
        f"| {name} | {params} | {num['iterations']} | {num['solve_s']:.2f} | {held} | {free} |"
        for name, params, num, held, free in rows
    ]
    lines += [
        "",
        (
            f"(a) the nose moves by {100 * a['pull_fraction_of_length']:.0f} % of the body length; "
            "the volume is recomputed independently (trimesh) on the result.  (b) exact "
            f"sensitivities dT/dX at the solution ({b['sensitivities_s'] * 1e3:.0f} ms) agree with "
            f"central differences of re-solves to {fmt(b['sensitivity_fd_max_relative_error'])} "
            "relative (largest over all columns)."
        ),
        "",
        "Residual histories (max |X − F(T)| after each iteration):",
        "",
    ]
    for name, case in summary["cases"].items():
        lines.append(f"* {name}: " + ", ".join(f"{h:.1e}" for h in case["history"]))
    machine = summary["machine"]
    lines += [
        "",
        (f"Wall time {summary['wall_s']:.1f} s on {machine['platform']} ({machine['processor']})."),
        "",
    ]
    return "\n".join(lines)


@click.command()
@out_dir_option(default="out/nonlinear")
@click.option("--quick", is_flag=True, help="Smaller meshes and lattices (a smoke test).")
def nonlinear(out: Path, quick: bool) -> None:
    """Volume, area, angle and straightness held exactly while pilot points move.

    (a) an ellipsoid keeps its volume while its nose is pulled a third of its length;
    (b) a NACA 0012 keeps its area and trailing-edge angle while its camber changes;
    (c) a swept wing keeps a straight leading edge while its mid-span is pulled up.
    Writes nonlinear-*.png and report.md / report.json.
    """
    from rich.console import Console
    from rich.table import Table

    from ..io.atomic import atomic_write

    console = Console()
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with console.status("solving the three cases"):
        cases = run_all(quick)
    with console.status("drawing figures"):
        written = figures(cases, out)
    summary = {
        "cases": {c.name: c.numbers for c in cases},
        "wall_s": time.perf_counter() - t0,
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
        },
        "figures": [p.name for p in written],
    }
    with atomic_write(out / "report.json") as fh:
        json.dump(summary, fh, indent=2)
    with atomic_write(out / "report.md") as fh:
        fh.write(_markdown(summary))
    table = Table(title="nonlinear shape parameters")
    for col in ("case", "iterations", "solve s", "max residual", "held to (relative)"):
        table.add_column(col, justify="left" if col == "case" else "right")
    held = {
        "volume": cases[0].numbers["volume_relative_error"],
        "airfoil": max(
            cases[1].numbers["area_relative_error"], cases[1].numbers["te_angle_relative_error"]
        ),
        "wing": cases[2].numbers["le_max_offset"],
    }
    for c in cases:
        table.add_row(
            c.name,
            str(c.numbers["iterations"]),
            f"{c.numbers['solve_s']:.2f}",
            f"{c.numbers['max_residual']:.1e}",
            f"{held[c.name]:.1e}",
        )
    console.print(table)
    console.print(f"wrote {len(written)} figures and report.md/report.json to {out}")

"""Reports of the two-phase airfoil optimization: the Table 2 analogue, JSON, Markdown, figures.

Figures (PNG, written atomically, names prefixed ``airfoil-opt-``):

* ``cp-phase1`` / ``cp-phase2`` — pressure at the primary design point, NACA 0012 against the
  phase I (Fig. 14a) and phase II (Fig. 16a) airfoils, at fixed lift on the validation mesh;
* ``airfoil-phase1`` / ``airfoil-phase2`` — the optimized airfoil with its pilot points and
  deformed lattice, thickness x 2 (Fig. 14b / 16b);
* ``constraints`` — every thickness variable minus its lower bound at every iteration and every
  evaluated design, and the largest constraint residual: they never go below zero;
* ``history`` — objective and drag per design point over the iterations.
"""

from __future__ import annotations

import math
import platform
from pathlib import Path
from typing import Any

import numpy as np

from .study import StudyResult

__all__ = ["PAPER_TABLE2", "markdown", "summary", "table2", "write_figures"]

#: Paper Table 2 (Euler, embedded-boundary Cartesian mesh): C_L, C_D, L/D at the primary point,
#: C_L at the two secondary points.
PAPER_TABLE2 = {
    "initial": {"cl": 0.63, "cd": 0.0313, "ld": 20, "secondary": [0.42, 0.81]},
    "phase1": {"cl": 0.63, "cd": 0.0030, "ld": 209, "secondary": [0.42, 0.78]},
    "phase2": {"cl": 0.63, "cd": 0.0027, "ld": 231, "secondary": [0.42, 0.80]},
}
TITLES = {"initial": "Initial (NACA 0012)", "phase1": "Phase I", "phase2": "Phase II"}


def _primary(result: StudyResult) -> int:
    return next(i for i, p in enumerate(result.config.points) if p.primary)


def table2(result: StudyResult) -> list[dict[str, Any]]:
    """The Table 2 analogue: one row per airfoil (initial, phase I, phase II).

    Each row has what the optimizer saw on the optimization mesh — ``cl``, ``cd``, ``ld``,
    ``alpha`` at the primary point and ``secondary`` C_L (at the optimizer's angles) — and the
    fixed-lift validation at the primary point (``validation``: ``cd``, ``ld``, ``alpha``).
    """
    i = _primary(result)
    evs = {
        "initial": result.phase1.start if result.phase1 else None,
        "phase1": result.phase1.final if result.phase1 else None,
        "phase2": result.phase2.final if result.phase2 else None,
    }
    base_cd = None
    rows = []
    for key, ev in evs.items():
        if ev is None:
            continue
        cd = float(ev.cd[i])
        base_cd = cd if base_cd is None else base_cd
        row: dict[str, Any] = {
            "airfoil": key,
            "cl": float(ev.cl[i]),
            "cd": cd,
            "ld": float(ev.cl[i] / cd) if cd > 0 else math.inf,
            "alpha": float(ev.alpha[i]),
            "secondary": [float(c) for j, c in enumerate(ev.cl) if j != i],
            "secondary_alpha": [float(a) for j, a in enumerate(ev.alpha) if j != i],
            "cd_all": [float(c) for c in ev.cd],
            "drag_reduction": 1.0 - cd / base_cd if base_cd else 0.0,
            "objective": float(ev.objective),
            "paper": PAPER_TABLE2[key],
        }
        val = result.validation.get(key, {})
        label = result.config.points[i].label
        if label in val and "cd" in val[label]:
            v = val[label]
            row["validation"] = {
                "cl": v["cl"],
                "cd": v["cd"],
                "alpha": v["alpha"],
                "ld": v["cl"] / v["cd"] if v["cd"] > 0 else math.inf,
                "all": {k: r.get("cd") for k, r in val.items()},
                "alpha_all": {k: r.get("alpha") for k, r in val.items()},
            }
        rows.append(row)
    v0 = rows[0].get("validation") if rows else None
    for row in rows:
        if v0 and "validation" in row:
            row["validation"]["drag_reduction"] = 1.0 - row["validation"]["cd"] / v0["cd"]
    return rows


def _constraint_summary(result: StudyResult) -> dict[str, Any]:
    out: dict[str, Any] = {"bounds": result.bounds}
    for phase in (result.phase1, result.phase2):
        if phase is None:
            continue
        iters = phase.iterations
        out[phase.name] = {
            "min_margin_iterations": min(
                (min(r["margin"].values()) for r in iters), default=math.nan
            ),
            "max_residual_iterations": max((r["max_residual"] for r in iters), default=0.0),
            "min_margin_all_designs": phase.min_margin,
            "max_residual_all_designs": phase.max_residual,
            "designs_evaluated": len(phase.evaluations),
            "final_thickness": dict(phase.final.check["thickness"]),
        }
    return out


def _compact(data: dict[str, Any]) -> dict[str, Any]:
    drop = ("x", "cp_upper", "cp_lower")
    return {
        k: {p: {kk: vv for kk, vv in r.items() if kk not in drop} for p, r in v.items()}
        for k, v in data.items()
    }


def summary(result: StudyResult) -> dict[str, Any]:
    """A JSON-able summary of the whole study."""
    phases = {}
    for phase in (result.phase1, result.phase2):
        if phase is not None:
            phases[phase.name] = {**phase.summary(), "iterations": phase.iterations}
    return {
        "config": result.config.as_dict(),
        "table2": table2(result),
        "initial_angles": result.initial["alpha"].tolist(),
        "phases": phases,
        "enrichment": result.enrichment,
        "constraints": _constraint_summary(result),
        "validation": _compact(result.validation),
        "validation_at_alpha": _compact(result.validation_alpha),
        "wall_seconds": result.wall_seconds,
        "flow_seconds": sum(p.seconds for p in (result.phase1, result.phase2) if p),
        "resumed": result.resumed,
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
    }


def _fmt(v: Any, spec: str) -> str:
    try:
        return format(float(v), spec)
    except (TypeError, ValueError):
        return "n/a"


def markdown(result: StudyResult, *, figures: list[str] | None = None) -> str:
    """The study as Markdown: Table 2 analogue, validation, constraints, enrichment, timing."""
    cfg = result.config
    rows = table2(result)
    i = _primary(result)
    secondary = [p.label for j, p in enumerate(cfg.points) if j != i]
    lines = [
        "# Two-phase constrained airfoil optimization (paper §5.B)",
        "",
        f"NACA 0012, {cfg.n_points} vertices, {cfg.lattice[0]}x{cfg.lattice[1]} lattice, "
        f"{cfg.energy} energy; objective Eq. 14 at M {cfg.points[i].mach:g} for C*_L = "
        + ", ".join(f"{p.cl_target:g}" for p in cfg.points)
        + f" (primary {cfg.points[i].cl_target:g}).  TSFOIL mesh {'x'.join(map(str, cfg.mesh))}"
        f" for the optimization; SLSQP, {cfg.phase1_iterations} + {cfg.phase2_iterations} "
        "iterations at most.",
        "",
        "## Table 2 analogue (optimization mesh, at the optimizer's angles of attack)",
        "",
        "| airfoil | C_L | C_D | L/D | alpha (deg) | "
        + " | ".join(f"C_L @ {s}" for s in secondary)
        + " | drag reduction | paper C_D | paper L/D | paper secondary C_L |",
        "|---|---:|---:|---:|---:|" + "---:|" * len(secondary) + "---:|---:|---:|---|",
    ]
    for r in rows:
        p = r["paper"]
        lines.append(
            f"| {TITLES[r['airfoil']]} | {r['cl']:.4f} | {r['cd']:.5f} | {r['ld']:.0f} | "
            f"{r['alpha']:.3f} | "
            + " | ".join(f"{c:.4f}" for c in r["secondary"])
            + f" | {100 * r['drag_reduction']:.1f} % | {p['cd']:.4f} | {p['ld']} | "
            + ", ".join(f"{c:.2f}" for c in p["secondary"])
            + " |"
        )
    if any("validation" in r for r in rows):
        labels = [p.label for p in cfg.points]
        lines += [
            "",
            (
                f"## Validation: fixed-lift analyses on the "
                f"{'x'.join(map(str, cfg.validation_mesh))} mesh"
            ),
            "",
            "| airfoil | "
            + " | ".join(f"C_D @ {s}" for s in labels)
            + f" | L/D @ {labels[i]} | alpha @ {labels[i]} | drag reduction @ {labels[i]} |",
            "|---|" + "---:|" * len(labels) + "---:|---:|---:|",
        ]
        for r in rows:
            v = r.get("validation")
            if not v:
                continue
            lines.append(
                f"| {TITLES[r['airfoil']]} | "
                + " | ".join(_fmt(v["all"].get(s), ".5f") for s in labels)
                + f" | {v['ld']:.0f} | {v['alpha']:.3f} | "
                f"{100 * v.get('drag_reduction', 0.0):.1f} % |"
            )
    if result.validation_alpha:
        labels = [p.label for p in cfg.points]
        va = result.validation_alpha
        lines += [
            "",
            (
                f"## Validation at the optimizer's angles of attack "
                f"({'x'.join(map(str, cfg.validation_mesh))} mesh, cold starts)"
            ),
            "",
            "| airfoil | " + " | ".join(f"C_L / C_D @ {s}" for s in labels) + " |",
            "|---|" + "---:|" * len(labels),
        ]
        for key in ("initial", "phase1", "phase2"):
            if key not in va:
                continue
            cells = []
            for s_ in labels:
                r = va[key].get(s_, {})
                cells.append(
                    f"{_fmt(r.get('cl'), '.4f')} / {_fmt(r.get('cd'), '.5f')}"
                    if "cl" in r
                    else "failed"
                )
            lines.append(f"| {TITLES[key]} | " + " | ".join(cells) + " |")
    failed = [
        (k, p, r["failed"])
        for k, v in result.validation.items()
        for p, r in v.items()
        if "failed" in r
    ]
    if failed:
        lines += ["", "Fixed-lift analyses that failed (n/a above):", ""]
        lines += [f"* {TITLES[k]} at {p}: {msg}" for k, p, msg in failed]
    cons = _constraint_summary(result)
    lines += [
        "",
        "## Geometric constraints",
        "",
        "Lower bounds (baseline thickness): "
        + ", ".join(f"{k} = {v:.6f}" for k, v in cons["bounds"].items())
        + ".",
        "",
        (
            "| phase | designs analysed | min (thickness - bound), iterates | "
            "min (thickness - bound), every design | max constraint residual |"
        ),
        "|---|---:|---:|---:|---:|",
    ]
    for name in ("phase1", "phase2"):
        if name in cons:
            c = cons[name]
            lines.append(
                f"| {name} | {c['designs_evaluated']} | "
                f"{c['min_margin_iterations']:.2e} | {c['min_margin_all_designs']:.2e} | "
                f"{c['max_residual_all_designs']:.1e} |"
            )
    lines += [
        "",
        (
            "Designs analysed: the iterates and the line-search trials; the last two "
            "columns also cover every finite-difference perturbation.  Negative margins of "
            "order 1e-17 are rounding of a thickness held exactly at its bound."
        ),
        "",
    ]
    e = result.enrichment
    if e:
        lines += [
            "## Enrichment",
            "",
            (
                f"{e['variables_before']} -> {e['variables_after']} geometric design "
                f"variables (new: {', '.join(e['new_variables'])}); after the rebase the "
                f"lattice is at rest (max |D| = {e['lattice_reset']:.1e}) and the enriched "
                f"model reproduces the phase I surface to {e['surface_change']:.1e}."
            ),
            "",
        ]
    lines += [
        "## Iterations",
        "",
        "| phase | iteration | objective | "
        + " | ".join(f"C_D @ {p.label}" for p in cfg.points)
        + " | "
        + " | ".join(f"C_L @ {p.label}" for p in cfg.points)
        + " | min margin | "
        "flow time (s) |",
        "|---|---:|---:|" + "---:|" * (2 * len(cfg.points)) + "---:|---:|",
    ]
    for phase in (result.phase1, result.phase2):
        if phase is None:
            continue
        for r in phase.iterations:
            lines.append(
                f"| {phase.name} | {r['iteration']} | {r['objective']:.6f} | "
                + " | ".join(f"{c:.5f}" for c in r["cd"])
                + " | "
                + " | ".join(f"{c:.4f}" for c in r["cl"])
                + f" | {min(r['margin'].values()):.1e} | {r['seconds']:.0f} |"
            )
    flow = sum(p.seconds for p in (result.phase1, result.phase2) if p)
    lines += [
        "",
        f"Wall time of this run {result.wall_seconds:.0f} s"
        + (
            " (resumed from a checkpoint: replayed evaluations cost nothing)"
            if result.resumed
            else ""
        )
        + f"; flow-analysis time of both phases {flow:.0f} s; "
        f"{platform.platform()}.",
        "",
    ]
    if figures:
        lines += ["## Figures", ""] + [f"![{f}]({f})" for f in figures] + [""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- figures
def write_figures(
    result: StudyResult, out: str | Path, *, prefix: str = "airfoil-opt-"
) -> list[Path]:
    """Write the PNG figures into ``out`` (created if missing); returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, fn in (
        ("cp-phase1", lambda: _cp_figure(result, ["initial", "phase1"])),
        ("cp-phase2", lambda: _cp_figure(result, ["initial", "phase1", "phase2"])),
        ("airfoil-phase1", lambda: _airfoil_figure(result, "phase1", "initial")),
        ("airfoil-phase2", lambda: _airfoil_figure(result, "phase2", "phase1")),
        ("constraints", lambda: _constraints_figure(result)),
        ("history", lambda: _history_figure(result)),
    ):
        fig = fn()
        if fig is None:
            continue
        from shapeparam.plotting import save_figure

        path = out / f"{prefix}{name}.png"
        save_figure(fig, path)
        written.append(path)
    return written


STYLE = {
    "initial": {"color": "0.35", "ls": "--"},
    "phase1": {"color": "tab:blue", "ls": "-"},
    "phase2": {"color": "tab:red", "ls": "-"},
}


def _cp_figure(result: StudyResult, keys: list[str]) -> Any:
    from shapeparam.plotting import new_figure

    if not all(k in result.cp and "cp_upper" in result.cp[k] for k in keys):
        return None
    fig, axes = new_figure(1, 1, width=6.5, height=4.2)
    ax = axes[0, 0]
    for k in keys:
        r = result.cp[k]
        x = np.asarray(r["x"])
        st = STYLE[k]
        label = f"{TITLES[k]}: alpha {r['alpha']:.2f} deg, C_D {r['cd']:.4f}"
        ax.plot(x, -np.asarray(r["cp_upper"]), lw=1.5, label=label, **st)
        ax.plot(x, -np.asarray(r["cp_lower"]), lw=1.0, alpha=0.7, color=st["color"], ls=":")
    cfg = result.config
    i = _primary(result)
    ax.set_xlabel("x / c")
    ax.set_ylabel("-Cp (solid: upper, dotted: lower)")
    ax.axhline(0.0, color="0.8", lw=0.6)
    ax.set_title(
        f"Primary point M {cfg.points[i].mach:g}, C_L {cfg.points[i].cl_target:g} "
        f"(TSFOIL {'x'.join(map(str, cfg.validation_mesh))}, fixed lift)",
        fontsize=10,
    )
    ax.legend(fontsize=8, loc="best")
    return fig


def _airfoil_figure(result: StudyResult, key: str, reference: str) -> Any:
    from shapeparam.plotting import draw_lattice, draw_pilots, draw_polyline, new_figure

    if key not in result.shapes:
        return None
    shape = result.shapes[key]
    ref = result.shapes[reference]
    fig, axes = new_figure(1, 1, width=8.0, height=3.6)
    ax = axes[0, 0]
    sy = 2.0
    draw_lattice(ax, shape.lattice, shape.D, scale_y=sy, color="0.65")
    draw_polyline(
        ax, ref.points, scale_y=sy, color="0.3", lw=1.0, ls="--", label=f"{TITLES[reference]}"
    )
    draw_polyline(
        ax, shape.points, scale_y=sy, color=STYLE[key]["color"], lw=1.8, label=TITLES[key]
    )
    draw_pilots(ax, shape.points, shape.moved, shape.pinned, scale_y=sy)
    if shape.new:
        p = shape.points[shape.new]
        ax.plot(p[:, 0], p[:, 1] * sy, "o", ms=6, color="tab:green", label="new pilots")
    ax.set_aspect("equal")
    ax.set_xlim(-0.12, 1.12)
    ax.set_ylim(-0.32, 0.32)
    ax.set_xticks([])
    ax.set_yticks([])
    th = ", ".join(f"{k} {v:.4f}" for k, v in shape.thickness.items())
    ax.set_title(
        f"{TITLES[key]}: airfoil, pilot points and deformed lattice (thickness x2); {th}",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="lower right", ncol=3)
    return fig


def _iteration_axis(result: StudyResult) -> list[tuple[str, list[dict[str, Any]], int]]:
    out, offset = [], 0
    for phase in (result.phase1, result.phase2):
        if phase is None:
            continue
        out.append((phase.name, phase.iterations, offset))
        offset += max(len(phase.iterations) - 1, 0)
    return out


def _constraints_figure(result: StudyResult) -> Any:
    from shapeparam.plotting import new_figure

    if result.phase1 is None:
        return None
    fig, axes = new_figure(3, 1, width=7.0, height=2.3)
    ax, ax_all, ax_res = axes[0, 0], axes[1, 0], axes[2, 0]
    colors = {"t30": "tab:blue", "t60": "tab:orange", "t08": "tab:green"}
    for name, iters, off in _iteration_axis(result):
        it = [off + r["iteration"] for r in iters]
        for var in iters[0]["margin"]:
            ax.plot(
                it,
                [1e3 * r["margin"][var] for r in iters],
                "-o",
                ms=3,
                color=colors.get(var, "k"),
                label=var if name == "phase1" else None,
            )
        ax_res.semilogy(it, [max(r["max_residual"], 1e-19) for r in iters], "-o", ms=3, color="k")
    start, notes = 0, []
    for phase in (result.phase1, result.phase2):
        if phase is None:
            continue
        for var in phase.evaluations[0].check["margin"]:
            m = [1e3 * e.check["margin"][var] for e in phase.evaluations]
            ax_all.plot(start + np.arange(len(m)), m, ".", ms=3, color=colors.get(var, "k"))
        notes.append(
            f"{phase.name}: {len(phase.evaluations)} designs, smallest margin incl. "
            f"finite-difference designs {phase.min_margin:+.1e}"
        )
        start += len(phase.evaluations)
        ax_all.axvline(start - 0.5, color="0.7", lw=0.8)
    ax_all.set_title("; ".join(notes), fontsize=7)
    for a in (ax, ax_all):
        a.axhline(0.0, color="tab:red", lw=1.0, ls="--", label="lower bound" if a is ax else None)
        a.set_ylabel("thickness - bound\n(1e-3 chord)", fontsize=8)
    ax.legend(fontsize=7, ncol=4)
    ax.set_title(
        "Thickness constraints: iterates (top), every evaluated design incl. line-search "
        "trials (middle), residual of all parameters (bottom)",
        fontsize=8,
    )
    ax.set_xlabel("iteration (phase I, then phase II)", fontsize=8)
    ax_all.set_xlabel("evaluated design (in order)", fontsize=8)
    ax_res.set_ylim(1e-19, 1e-9)
    ax_res.set_ylabel("max |F(T) - X(θ)|", fontsize=8)
    ax_res.set_xlabel("iteration", fontsize=8)
    n1 = len(result.phase1.iterations) - 1
    for a in (ax, ax_res):
        a.axvline(n1, color="0.7", lw=0.8)
    fig.tight_layout()
    return fig


def _history_figure(result: StudyResult) -> Any:
    from shapeparam.plotting import new_figure

    if result.phase1 is None:
        return None
    fig, axes = new_figure(1, 2, width=4.6, height=3.2)
    ax, ax2 = axes[0, 0], axes[0, 1]
    cfg = result.config
    for name, iters, off in _iteration_axis(result):
        it = [off + r["iteration"] for r in iters]
        ax.plot(
            it,
            [r["objective"] for r in iters],
            "-o",
            ms=3,
            color="tab:blue" if name == "phase1" else "tab:red",
            label=name,
        )
        for j, p in enumerate(cfg.points):
            ax2.plot(
                it,
                [r["cd"][j] for r in iters],
                "-",
                lw=1.2,
                color=f"C{j}",
                label=p.label if name == "phase1" else None,
            )
    n1 = len(result.phase1.iterations) - 1
    for a in (ax, ax2):
        a.axvline(n1, color="0.7", lw=0.8)
        a.set_xlabel("iteration")
    ax.set_ylabel("objective (Eq. 14)")
    ax2.set_yscale("log")
    ax2.set_ylabel("C_D (wave drag, optimization mesh)")
    ax.legend(fontsize=8)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return fig

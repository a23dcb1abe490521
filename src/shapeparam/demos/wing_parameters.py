"""``shapeparam demo wing-parameters``: the paper's Fig. 8, wing parameters from rigid sections.

A straight NACA wing gets rigid section groups (:mod:`shapeparam.wing.section_group`) at a few
spanwise stations and the standard wing parameters on top of them
(:class:`~shapeparam.wing.parameters.WingParameters`): tip twist, quarter-chord sweep, dihedral,
taper ratio and span.  Each parameter is applied alone, from the baseline, and then all five at
once; every instance is measured back from the deformed surface (the leading- and trailing-edge
vertices of each constrained section) and compared with the value asked for, while the other
parameters must stay at their baseline values.  The figure has one panel per parameter, the
baseline dashed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click
import numpy as np
from numpy.typing import NDArray

from ..cli.options import lattice_shape_option, out_dir_option

#: the demonstrated parameters: name -> (WingParameters input, unit, what it is)
SHOWN: dict[str, tuple[str, str, str]] = {
    "twist": ("twist_tip", "deg", "tip twist about the quarter-chord line, nose up"),
    "sweep": ("sweep", "deg", "quarter-chord sweep angle"),
    "dihedral": ("dihedral", "deg", "dihedral angle"),
    "taper": ("taper", "-", "taper ratio, tip chord over root chord"),
    "span": ("span", "chord", "root-to-tip span"),
}

#: measured quantities and their baseline values (span: the baseline's own)
MEASURED = ("twist_root", "twist_tip", "sweep", "dihedral", "taper", "span", "chord_root")


def build(
    *,
    n_span: int = 41,
    n_chord: int = 60,
    semispan: float = 4.0,
    code: str = "0012",
    lattice: tuple[int, ...] = (4, 10, 3),
    n_groups: int = 5,
    energy: str = "laplacian",
) -> dict[str, Any]:
    """The baseline wing, its model and design with ``n_groups`` equally spaced section groups.

    Returns
    -------
    dict
        ``wing`` (Geometry), ``model`` (ShapeModel), ``design`` (Design), ``groups`` (list of
        SectionGroup, root first), ``parameters`` (the WingParameters map).
    """
    import shapeparam as sp
    from shapeparam.core.design import Design
    from shapeparam.errors import InputError
    from shapeparam.wing import WingParameters, add_section_group, station_section
    from shapeparam.wing.baseline import straight_wing

    if n_groups < 2 or n_groups > n_span:
        raise InputError(f"`n_groups` must lie in 2..n_span ({n_span}), got {n_groups}")
    wing = straight_wing(code, semispan=semispan, n_span=n_span, n_chord=n_chord)
    lo, hi = wing.bounds
    pad = np.array([0.1, 0.05, 0.1])
    model = sp.ShapeModel(wing, sp.Lattice(lo - pad, hi - lo + 2 * pad, lattice), energy=energy)
    design = Design(model)
    stations = np.unique(np.round(np.linspace(0, n_span - 1, n_groups)).astype(int))
    groups = [add_section_group(design, station_section(wing, int(k))) for k in stations]
    params = design.add(WingParameters(groups, per_section=False))
    return {"wing": wing, "model": model, "design": design, "groups": groups, "parameters": params}


def measure(points: NDArray, groups: list[Any]) -> dict[str, Any]:
    """Wing parameters measured on a surface from the groups' section edges.

    Parameters
    ----------
    points : (n, 3) ndarray
        A deformed (or the baseline) surface.
    groups : list of SectionGroup
        Groups made from sections, root first, tip last.

    Returns
    -------
    dict
        ``twist_root``, ``twist_tip``, ``sweep``, ``dihedral`` (degrees), ``taper``, ``span``,
        ``chord_root``, ``sweep_shift`` (the tip quarter chord's ``x`` offset from the root's)
        and ``stations``: per group its ``y``, chord and twist (the spanwise laws).
    """
    from shapeparam.wing.parameters import measure_planform

    root, tip = groups[0], groups[-1]
    out: dict[str, Any] = dict(measure_planform(points, root, tip))
    quarter = {}
    per = []
    for g in groups:
        le, te = points[g.section.le_vertex], points[g.section.te_vertex]
        quarter[g.name] = le + 0.25 * (te - le)
        one = measure_planform(points, root, g) if g is not root else None
        per.append(
            {
                "group": g.name,
                "y": float(quarter[g.name][1]),
                "chord": float(np.linalg.norm(te - le)),
                "twist": out["twist_root"] if one is None else one["twist_tip"],
            }
        )
    out["sweep_shift"] = float(quarter[tip.name][0] - quarter[root.name][0])
    out["stations"] = per
    return out


def edge_deviation(points: NDArray, wing: Any) -> float:
    """Largest distance of a leading- or trailing-edge vertex from its root–tip line (chords).

    Zero for the straight edges of Fig. 8a; between the constrained sections the lattice
    interpolates, so this shows how straight the free stretches of the edges stay.
    """
    o = _outline(points, wing)
    worst = 0.0
    for key in ("le", "te"):
        line = o[key]
        axis = (line[-1] - line[0]) / np.linalg.norm(line[-1] - line[0])
        rel = line - line[0]
        off = rel - np.outer(rel @ axis, axis)
        worst = max(worst, float(np.linalg.norm(off, axis=1).max()))
    return worst / float(wing.metadata["chord"])


def run(
    targets: dict[str, float] | None = None,
    **options: Any,
) -> dict[str, Any]:
    """Apply each parameter alone, then all at once, and measure every instance.

    Parameters
    ----------
    targets : dict, optional
        Values per :data:`SHOWN` name (``twist`` tip twist, ``sweep``, ``dihedral`` in degrees,
        ``taper``, ``span`` in chords); defaults below.
    **options
        Passed to :func:`build`.

    Returns
    -------
    dict
        ``setup`` (the :func:`build` result), ``baseline`` (measured on the baseline) and
        ``instances``: one per parameter and ``"all"``, each with the asked ``values``, the
        ``measured`` quantities, ``points`` ``(n, 3)`` and the solve's ``max_residual``.
    """
    setup = build(**options)
    wing, design, groups = setup["wing"], setup["design"], setup["groups"]
    span0 = float(setup["parameters"].span0)
    asked = {"twist": -8.0, "sweep": 30.0, "dihedral": 10.0, "taper": 0.4, "span": 1.4 * span0}
    asked.update(targets or {})
    baseline = measure(wing.points, groups)
    instances: dict[str, Any] = {}
    cases = [(name, {SHOWN[name][0]: asked[name]}) for name in SHOWN]
    cases.append(("all", {SHOWN[n][0]: asked[n] for n in SHOWN}))
    start = setup["parameters"].defaults()
    for name, values in cases:
        result = design.solve({**start, **values})  # from the baseline, not the last instance
        instances[name] = {
            "values": values,
            "measured": measure(result.points, groups),
            "edge_deviation": edge_deviation(result.points, wing),
            "points": np.array(result.points, copy=True),
            "max_residual": float(result.max_residual),
        }
    design.solve(start)  # back to the baseline
    return {"setup": setup, "asked": asked, "baseline": baseline, "instances": instances}


def report(study: dict[str, Any]) -> dict[str, Any]:
    """The JSON-able report: per instance, asked vs measured and the others' drift from baseline."""
    base = study["baseline"]
    expected_base = {k: base[k] for k in MEASURED}
    out: dict[str, Any] = {}
    for name, inst in study["instances"].items():
        m = inst["measured"]
        expected = dict(expected_base)
        for key, value in inst["values"].items():
            expected[key] = value
        errors = {k: float(m[k] - expected[k]) for k in MEASURED}
        asked = {k: float(v) for k, v in inst["values"].items()}
        out[name] = {
            "asked": asked,
            "measured": {k: float(m[k]) for k in (*MEASURED, "sweep_shift")},
            "error": errors,
            "max_error_asked": max(abs(errors[k]) for k in asked),
            "max_drift_others": max(
                (abs(errors[k]) for k in MEASURED if k not in asked), default=0.0
            ),
            "edge_deviation": inst["edge_deviation"],
            "max_residual": inst["max_residual"],
        }
    return out


# ------------------------------------------------------------------------------------ pictures
def _outline(points: NDArray, wing: Any) -> dict[str, NDArray]:
    """Leading and trailing edge lines ``(n_span, 3)`` and quarter-chord line of a surface."""
    meta = wing.metadata
    loops = [wing.sections[f"station-{k}"] for k in range(len(meta["span_stations"]))]
    le = np.array([points[loop[meta["leading_edge"]]] for loop in loops])
    te = np.array([points[loop[meta["trailing_edge"]]] for loop in loops])
    return {"le": le, "te": te, "qc": le + 0.25 * (te - le), "loops": loops}


def _planform(ax: Any, o: dict[str, NDArray], **style: Any) -> None:
    """Top view, span to the right and the leading edge up (x downstream drawn downwards)."""
    pts = np.vstack([o["le"], o["te"][::-1], o["le"][:1]])
    ax.plot(pts[:, 1], -pts[:, 0], **style)


def _front(ax: Any, points: NDArray, o: dict[str, NDArray], **style: Any) -> None:
    """Front view: the thickness envelope of every station in the y–z plane."""
    top = np.array([points[loop].max(axis=0) for loop in o["loops"]])
    bottom = np.array([points[loop].min(axis=0) for loop in o["loops"]])
    y = o["qc"][:, 1]
    ax.plot(np.r_[y, y[::-1], y[:1]], np.r_[top[:, 2], bottom[::-1, 2], top[:1, 2]], **style)


def _side(ax: Any, points: NDArray, loop: NDArray, **style: Any) -> None:
    """Side view of one section loop in the x–z plane."""
    p = points[np.r_[loop, loop[:1]]]
    ax.plot(p[:, 0], p[:, 2], **style)


def figure(study: dict[str, Any], rep: dict[str, Any]) -> Any:
    """Fig. 8 in six panels: twist, sweep, dihedral, taper, span, all five; baseline dashed."""
    from ..plotting import new_figure

    wing = study["setup"]["wing"]
    rest = wing.points
    base = _outline(rest, wing)
    fig, axes = new_figure(2, 3, width=4.6, height=3.4)
    dashed = {"color": "0.35", "ls": "--", "lw": 1.0, "label": "baseline"}
    solid = {"color": "tab:blue", "lw": 1.6, "label": "instance"}
    tip_loop = base["loops"][-1]
    for ax, name in zip(axes.ravel(), (*SHOWN, "all")):
        inst = study["instances"][name]
        pts = inst["points"]
        o = _outline(pts, wing)
        r = rep[name]
        if name == "twist":
            _side(ax, rest, tip_loop, **dashed)
            _side(ax, pts, tip_loop, **solid)
            ax.set_xlabel("x (chord)")
            ax.set_ylabel("z")
            view = "tip section, side view"
        elif name == "dihedral":
            _front(ax, rest, base, **dashed)
            _front(ax, pts, o, **solid)
            ax.set_xlabel("y (span)")
            ax.set_ylabel("z")
            view = "front view"
        else:
            _planform(ax, base, **dashed)
            _planform(ax, o, **solid)
            ax.set_xlabel("y (span)")
            ax.set_ylabel("−x (chord)")
            view = "top view"
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, lw=0.3, color="0.85")
        ax.set_title(_panel_title(name, r) + f"\n({view})", fontsize=9)
        ax.tick_params(labelsize=8)
    axes[0, 0].legend(fontsize=8, loc="lower left")
    fig.suptitle(
        "Wing parameters from rigid section groups (paper Fig. 8): asked → measured", fontsize=11
    )
    fig.tight_layout()
    return fig


def _panel_title(name: str, r: dict[str, Any]) -> str:
    if name == "all":
        return "all five at once, worst error {:.1e}".format(r["max_error_asked"])
    key = SHOWN[name][0]
    unit = {"deg": "°", "chord": " c", "-": ""}[SHOWN[name][1]]
    return f"{name}: asked {r['asked'][key]:g}{unit}, measured {r['measured'][key]:.4f}{unit}"


# ------------------------------------------------------------------------------------ command
@click.command("wing-parameters")
@out_dir_option(default="out/wing-parameters")
@click.option("--twist", default=-8.0, show_default=True, help="Tip twist, degrees (nose up +).")
@click.option(
    "--sweep",
    default=30.0,
    show_default=True,
    type=click.FloatRange(-60.0, 60.0),
    help="Quarter-chord sweep, degrees.",
)
@click.option(
    "--dihedral",
    default=10.0,
    show_default=True,
    type=click.FloatRange(-45.0, 45.0),
    help="Dihedral, degrees.",
)
@click.option(
    "--taper",
    default=0.4,
    show_default=True,
    type=click.FloatRange(min=0.05, max=5.0),
    help="Taper ratio: tip chord over root chord.",
)
@click.option(
    "--span",
    default=None,
    type=click.FloatRange(min=0.1, min_open=False),
    help="Root-to-tip span, chords [default: 1.4 x the baseline's].",
)
@click.option(
    "--semispan",
    default=4.0,
    show_default=True,
    type=click.FloatRange(min=0.5),
    help="Baseline semispan, chords.",
)
@click.option(
    "--n-span", default=41, show_default=True, type=click.IntRange(min=3), help="Stations."
)
@click.option(
    "--n-chord",
    default=60,
    show_default=True,
    type=click.IntRange(min=8),
    help="Vertices per section loop (even).",
)
@click.option(
    "--groups",
    "n_groups",
    default=5,
    show_default=True,
    type=click.IntRange(min=2),
    help="Constrained sections, equally spaced from root to tip.",
)
@lattice_shape_option("--lattice", default="4x10x3", help="Lattice control points (x, y, z).")
@click.option(
    "--energy",
    type=click.Choice(["laplacian", "elastic"]),
    default="laplacian",
    show_default=True,
    help="Lattice energy.",
)
@click.option("--dpi", default=110, show_default=True, type=click.IntRange(min=30))
def wing_parameters(
    out: Path,
    twist: float,
    sweep: float,
    dihedral: float,
    taper: float,
    span: float | None,
    semispan: float,
    n_span: int,
    n_chord: int,
    n_groups: int,
    lattice: tuple[int, ...],
    energy: str,
    dpi: int,
) -> None:
    """Paper Fig. 8: twist, sweep, dihedral, taper and span from rigid section groups.

    A straight NACA 0012 wing (N_SPAN x N_CHORD vertices) gets GROUPS rigid section groups and
    the standard wing parameters on top of them.  Each parameter is applied alone, then all
    five together; each instance is measured back from the deformed sections' leading and
    trailing edges.  Writes to OUT: wing-parameters.png (one panel per parameter, baseline
    dashed), wing-parameters-report.json (asked vs measured values, the other parameters'
    drift from baseline) and wing-parameters.txt (the same as a table).
    """
    from ..io.atomic import atomic_write
    from ..plotting import save_figure

    if len(lattice) != 3:
        raise click.BadParameter("the wing lattice is 3D, e.g. 4x10x3", param_hint="--lattice")
    if n_chord % 2:
        raise click.BadParameter(f"{n_chord} is odd; give an even number", param_hint="--n-chord")
    if n_groups > n_span:
        raise click.BadParameter(
            f"{n_groups} groups need at least as many stations (--n-span {n_span})",
            param_hint="--groups",
        )
    targets = {"twist": twist, "sweep": sweep, "dihedral": dihedral, "taper": taper}
    if span is not None:
        targets["span"] = span
    study = run(
        targets,
        n_span=n_span,
        n_chord=n_chord,
        semispan=semispan,
        lattice=lattice,
        n_groups=n_groups,
        energy=energy,
    )
    rep = report(study)
    out.mkdir(parents=True, exist_ok=True)
    png = out / "wing-parameters.png"
    save_figure(figure(study, rep), png, dpi=dpi)
    text = table(rep)
    txt = out / "wing-parameters.txt"
    with atomic_write(txt) as fh:
        fh.write(text)
    setup = study["setup"]
    document = {
        "setup": {
            "n_vertices": int(setup["wing"].n_points),
            "lattice": list(lattice),
            "energy": energy,
            "groups": [g.name for g in setup["groups"]],
            "baseline_span": float(setup["parameters"].span0),
        },
        "baseline": {k: float(study["baseline"][k]) for k in MEASURED},
        "instances": rep,
        "files": [png.name, txt.name, "wing-parameters-report.json"],
    }
    with atomic_write(out / "wing-parameters-report.json") as fh:
        json.dump(document, fh, indent=2)
    click.echo(text, nl=False)
    click.echo(f"wrote {png.name}, {txt.name}, wing-parameters-report.json to {out}")


def table(rep: dict[str, Any]) -> str:
    """Asked vs measured, one line per instance and asked parameter."""
    lines = [
        f"{'instance':<9} {'parameter':<10} {'asked':>10} {'measured':>12} {'error':>9} "
        f"{'others drift':>12} {'edges off':>9}"
    ]
    for name, r in rep.items():
        for key, value in r["asked"].items():
            lines.append(
                f"{name:<9} {key:<10} {value:>10.4f} {r['measured'][key]:>12.6f} "
                f"{r['error'][key]:>9.1e} {r['max_drift_others']:>12.1e} "
                f"{r['edge_deviation']:>9.4f}"
            )
        if name != "all" and "sweep" in r["asked"]:
            lines.append(
                f"{'':<9} {'tip shift':<10} {'':>10} {r['measured']['sweep_shift']:>12.6f}"
            )
    return "\n".join(lines) + "\n"

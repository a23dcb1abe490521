"""``shapeparam demo wingtip``: the paper's §5.A parametric wingtips (Fig. 9–12), the main job.

Builds a straight NACA wing in code, parameterizes it with rigid section groups on a lattice
(240 control points, Laplacian energy by default), generates a C-wing or a blended winglet from
named parameters, and writes the surface, pictures, a sensitivity field and a timed report.
"""

from __future__ import annotations

import itertools
import json
import platform
import time
from pathlib import Path
from typing import Any

import click
import numpy as np

from ..cli.options import lattice_shape_option, out_dir_option

#: instances of the family picture (Fig. 10): label and parameter overrides, per kind
FAMILY: dict[str, list[tuple[str, dict[str, float]]]] = {
    "cwing": [
        ("reference", {}),
        ("taller: height 1.4", {"height": 1.4}),
        ("longer extension 1.3", {"extension": 1.3}),
        ("juncture radius 0.45", {"radius": 0.45}),
        ("cant 70°, tip taper 0.5", {"cant": 70.0, "tip_taper": 0.5}),
        ("span 3.0, tip twist −6°", {"span": 3.0, "tip_twist": -6.0}),
    ],
    "winglet": [
        ("reference", {}),
        ("vertical: cant 90°", {"cant": 90.0}),
        ("taller: height 1.3", {"height": 1.3}),
        ("tight juncture: radius 0.2", {"radius": 0.2}),
        ("cant 45°, height 0.5", {"cant": 45.0, "height": 0.5}),
        ("tip twist −8°, taper 0.35", {"tip_twist": -8.0, "tip_taper": 0.35}),
    ],
}


def _points_per_section(value: str) -> int | str:
    if value == "all":
        return "all"
    try:
        n = int(value)
    except ValueError:
        raise click.BadParameter(f"{value!r}: give an integer >= 4 or 'all'") from None
    if n < 4:
        raise click.BadParameter(f"{value!r}: at least 4 vertices per section")
    return n


def _station(ctx: Any, param: Any, values: tuple[str, ...]) -> tuple[tuple[int, float], ...]:
    """``SEGMENT:FRACTION`` pairs of ``--station``."""
    out = []
    for value in values:
        seg, sep, frac = value.partition(":")
        try:
            if not sep:
                raise ValueError
            pair = (int(seg), float(frac))
        except ValueError:
            raise click.BadParameter(
                f"{value!r}: give SEGMENT:FRACTION, e.g. 4:0.75 (a path segment index and a "
                "fraction in [0, 1] along it)"
            ) from None
        out.append(pair)
    return tuple(out)


def _param_option(name: str, help: str) -> Any:
    return click.option(f"--{name.replace('_', '-')}", name, type=float, default=None, help=help)


def _help(name: str) -> str:
    """Option help from the generator's parameter table, with both kinds' defaults."""
    from ..wing.wingtip import DEFAULTS, PARAMETERS

    info = PARAMETERS[name]
    unit = {"deg": "degrees", "chord": "chords", "-": ""}[info.unit]
    text = info.help[0].upper() + info.help[1:] + (f", {unit}" if unit else "") + "."
    defaults = [
        f"{kind} {DEFAULTS[kind][name]:g}"
        for kind in ("cwing", "winglet")
        if name in DEFAULTS[kind]
    ]
    return f"{text} [default: {', '.join(defaults)}]"


@click.command()
@click.option(
    "--kind",
    type=click.Choice(["cwing", "winglet"]),
    default="cwing",
    show_default=True,
    help="C-wing (vertical fence and inboard extension) or blended winglet.",
)
@out_dir_option(default="out/wingtip")
@click.option(
    "--n-span",
    default=85,
    show_default=True,
    type=click.IntRange(min=8),
    help="Spanwise stations of the baseline wing (section loops).",
)
@click.option(
    "--n-chord",
    default=100,
    show_default=True,
    type=click.IntRange(min=8),
    help="Vertices per section loop (even).",
)
@click.option("--code", default="0012", show_default=True, help="NACA 4-digit section.")
@lattice_shape_option(
    "--lattice",
    default="4x20x3",
    help="Lattice control points along x (chord), y (span), z (thickness).",
)
@click.option(
    "--energy",
    type=click.Choice(["laplacian", "elastic", "least-squares"]),
    default="laplacian",
    show_default=True,
    help="Lattice energy that picks the deformation (elastic: the C-wing's upside-down "
    "extension loses thickness between its sections; see docs/wingtip.md).",
)
@click.option(
    "--points-per-section",
    "pps",
    default="10",
    show_default=True,
    help="Vertices pinned per constrained section (integer >= 4, or 'all').",
)
@click.option(
    "--station",
    "extra_stations",
    multiple=True,
    callback=_station,
    metavar="SEGMENT:FRACTION",
    help="An extra constrained station after the kind's own (repeatable), e.g. 4:0.75 "
    "for three quarters along the C-wing's extension.",
)
@click.option(
    "--min-spacing",
    default=0.7,
    show_default=True,
    type=click.FloatRange(min=0.0),
    help="Stations closer than this many spanwise lattice knot spans to a kept one are dropped.",
)
@_param_option("span", _help("span"))
@_param_option("height", _help("height"))
@_param_option("cant", _help("cant"))
@_param_option("radius", _help("radius"))
@_param_option("tip_twist", _help("tip_twist"))
@_param_option("tip_taper", _help("tip_taper"))
@_param_option("extension", _help("extension"))
@click.option(
    "--family/--no-family",
    default=True,
    show_default=True,
    help="Also generate and draw a family of six instances (Fig. 10).",
)
@click.option(
    "--pictures/--no-pictures",
    default=True,
    show_default=True,
    help="Draw the PNG pictures (the slowest part).",
)
@click.option(
    "--dpi",
    default=110,
    show_default=True,
    type=click.IntRange(min=30),
    help="Resolution of the PNG pictures.",
)
@click.option(
    "--repeat",
    default=50,
    show_default=True,
    type=click.IntRange(min=1),
    help="Timed deformations (random parameter sets) for the timing statistics.",
)
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the timed sets.")
def wingtip(
    kind: str,
    out: Path,
    n_span: int,
    n_chord: int,
    code: str,
    lattice: tuple[int, ...],
    energy: str,
    pps: str,
    extra_stations: tuple[tuple[int, float], ...],
    min_spacing: float,
    family: bool,
    pictures: bool,
    dpi: int,
    repeat: int,
    seed: int,
    **params: float | None,
) -> None:
    """Paper §5.A, Fig. 9-12: turn a straight wing into a C-wing or a blended winglet.

    A straight NACA wing (N_SPAN x N_CHORD vertices, 8,500 by default) is parameterized by
    rigid section groups: at 8 (winglet) or 10 (C-wing) stations, 10 vertices per section are
    pinned to a rigid motion + scale of the section (7 parameters each; stations crowded on a
    coarse lattice are dropped).  The named wingtip parameters move those groups along a
    parametric path; a lattice (240 control points by default) with the Laplacian energy
    deforms the rest of the surface.  The named parameters default to the reference instance
    of the kind.

    Writes to OUT: wingtip-KIND.stl and .obj (the instance), wingtip-KIND-instance.png
    (baseline vs instance), wingtip-KIND-family.png (six instances), wingtip-KIND-preservation.png
    (airfoil preservation at the tip, Fig. 11), wingtip-KIND-sensitivity.png and .vtu (|dT/dX|
    for one pilot point on the inboard vertical surface, Fig. 12) and wingtip-KIND-report.json
    (set-up and deformation times, residuals, preservation metrics).
    """
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from ..io.atomic import atomic_write
    from ..wing.baseline import write_surface
    from ..wing.wingtip import STATIONS, WingtipGenerator, wingtip_baseline

    console = Console()
    if len(lattice) != 3:
        raise click.BadParameter(
            "the wing lattice is 3D: give three numbers like 4x20x3", param_hint="--lattice"
        )
    if n_chord % 2:
        raise click.BadParameter(f"{n_chord} is odd; give an even number", param_hint="--n-chord")
    if kind != "cwing" and params.get("extension") is not None:
        raise click.BadParameter("only a C-wing has an extension", param_hint="--extension")
    overrides = {k: v for k, v in params.items() if v is not None}
    out.mkdir(parents=True, exist_ok=True)
    stem = f"wingtip-{kind}"
    written: list[Path] = []

    t0 = time.perf_counter()
    wing = wingtip_baseline(kind, n_span=n_span, n_chord=n_chord, code=code)
    t_base = time.perf_counter() - t0
    gen = WingtipGenerator(
        wing,
        kind,
        lattice_shape=lattice,
        energy=energy,
        points_per_section=_points_per_section(pps),
        stations=(*STATIONS[kind], *extra_stations),
        min_spacing=min_spacing,
    )
    values = gen.parameters(**overrides)  # validate before the expensive part
    labels = {
        "embed": "embedding the surface in the lattice",
        "energy": "energy matrix K",
        "sections": "section groups and the wingtip map",
        "factorize": "factorizing the constraint system",
    }
    columns = (
        TextColumn("{task.description:<44}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console, transient=False) as progress:
        task = progress.add_task("precomputation", total=len(labels))
        stages = gen.prepare()
        progress.update(task, description=labels["embed"])
        for stage in stages:
            progress.advance(task)
            nxt = list(labels)[min(list(labels).index(stage) + 1, len(labels) - 1)]
            progress.update(
                task, description=labels[nxt] if stage != "factorize" else "precomputation done"
            )

    times = _time_deformations(gen, values, repeat, seed)
    result = gen.generate(**values)
    instance = gen.deformed()
    report_instance = _instance_report("requested", gen, result, values)

    write_surface(instance, out / f"{stem}.stl")
    write_surface(instance, out / f"{stem}.obj")
    written += [out / f"{stem}.stl", out / f"{stem}.obj"]

    group, vertex = gen.pilot_vertex()
    sens = gen.pilot_sensitivity(group, vertex)
    normals = instance.to_trimesh().vertex_normals
    normal = np.asarray(normals[vertex])
    dT_dn = np.einsum("nij,j->ni", sens, normal)  # surface motion per unit normal pilot motion
    magnitude = np.linalg.norm(dT_dn, axis=1)
    normal_part = np.abs(np.einsum("ni,ni->n", dT_dn, normals))  # the shape-changing part
    from ..io.vtk import write_vtk

    vtu = out / f"{stem}-sensitivity.vtu"
    write_vtk(
        vtu,
        instance,
        {
            "dT_dn": dT_dn,
            "sensitivity": magnitude,
            "sensitivity_normal": normal_part,
            "dT_dX_frobenius": np.linalg.norm(sens, axis=(1, 2)),
            "dT_dX_x": sens[:, :, 0],
            "dT_dX_y": sens[:, :, 1],
            "dT_dX_z": sens[:, :, 2],
            "displacement": instance.points - wing.points,
        },
    )
    written.append(vtu)

    family_reports: list[dict[str, Any]] = []
    family_points: list[tuple[str, np.ndarray]] = []
    if family:
        for label, over in FAMILY[kind]:
            vals = gen.parameters(**over)
            res = gen.generate(**vals)
            family_points.append((label, res.points.copy()))
            short = ", ".join(f"{k}={v:g}" for k, v in over.items()) or "reference"
            family_reports.append(_instance_report(short, gen, res, vals))
        gen.generate(**values)  # back to the requested instance

    if pictures:
        with Progress(*columns, console=console) as progress:
            n_pics = 3 + int(family)
            task = progress.add_task("drawing pictures", total=n_pics)
            written += _pictures(
                gen,
                wing,
                instance,
                values,
                stem,
                out,
                dpi,
                group,
                vertex,
                [
                    ("|dT/dX · n_p|: surface motion", magnitude),
                    ("|n · dT/dX · n_p|: its normal part (shape change)", normal_part),
                ],
                family_points,
                progress,
                task,
            )

    report = {
        "options": {
            k: (str(v) if isinstance(v, Path) else v)
            for k, v in click.get_current_context().params.items()
        },
        "kind": kind,
        "setup": {
            **gen.describe(),
            "dropped_stations": [list(st) for st in gen.dropped],
            "baseline_s": t_base,
            "times_s": dict(gen.timings),
            "n_chord": n_chord,
            "n_span": n_span,
            "code": code,
        },
        "deformation_ms": times,
        "parameters": values,
        "instance": report_instance,
        "family": family_reports,
        "sensitivity": {
            "group": group.name,
            "vertex": int(vertex),
            "pilot_point": instance.points[vertex].tolist(),
            "normal": normal.tolist(),
            "max": float(magnitude.max()),
            "at_pilot": float(magnitude[vertex]),
            "max_normal_part": float(normal_part.max()),
        },
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
        },
    }
    report_path = out / f"{stem}-report.json"
    report["files"] = [p.name for p in written] + [report_path.name]
    with atomic_write(report_path) as fh:
        json.dump(report, fh, indent=2)
    written.append(report_path)
    _print_tables(console, report)
    console.print(f"wrote {len(written)} files to {out}: " + ", ".join(p.name for p in written))


# ---------------------------------------------------------------------------------------- parts
def _time_deformations(
    gen: Any, values: dict[str, float], repeat: int, seed: int
) -> dict[str, Any]:
    """Time ``repeat`` deformations (solve + apply) at random parameter sets near ``values``."""
    rng = np.random.default_rng(seed)
    sets = []
    for _ in range(repeat):
        v = dict(values)
        v["height"] = values["height"] * (1.0 + 0.1 * rng.uniform(-1, 1))
        v["tip_twist"] = values["tip_twist"] + rng.uniform(-2, 2)
        v["tip_taper"] = values["tip_taper"] * (1.0 + 0.1 * rng.uniform(-1, 1))
        sets.append(v)
    gen.generate(**values)  # warm-up
    ms = []
    for v in sets:
        t = time.perf_counter()
        gen.generate(**v)
        ms.append(1e3 * (time.perf_counter() - t))
    arr = np.array(ms)
    return {
        "n": int(arr.size),
        "mean": float(arr.mean()),
        "median": float(np.median(arr)),
        "min": float(arr.min()),
        "max": float(arr.max()),
    }


def _instance_report(label: str, gen: Any, result: Any, values: dict[str, float]) -> dict[str, Any]:
    pres = gen.preservation()
    worst_c = max(pres["constrained"], key=lambda p: p.max_pct)
    worst_u = max(pres["unconstrained"], key=lambda p: p.max_pct) if pres["unconstrained"] else None
    return {
        "label": label,
        "parameters": dict(values),
        "max_residual": result.max_residual,
        "residuals": {n: float(np.abs(r).max()) for n, r in result.residuals.items()},
        "tip": pres["tip"].to_dict(),
        "tip_midway": pres["tip_midway"].to_dict() if pres["tip_midway"] else None,
        "worst_constrained": worst_c.to_dict(),
        "worst_unconstrained": worst_u.to_dict() if worst_u else None,
        "constrained": [p.to_dict() for p in pres["constrained"]],
        "unconstrained": [p.to_dict() for p in pres["unconstrained"]],
    }


def _pictures(
    gen: Any,
    wing: Any,
    instance: Any,
    values: dict[str, float],
    stem: str,
    out: Path,
    dpi: int,
    group: Any,
    vertex: int,
    fields: list[tuple[str, np.ndarray]],
    family_points: list[tuple[str, np.ndarray]],
    progress: Any,
    task: Any,
) -> list[Path]:
    from ..plotting import save_figure
    from ..plotting import wing as render
    from ..wing.metrics import profile

    written = []
    faces = wing.faces
    pinned = np.concatenate([g.vertices for g in gen.groups])
    text = ", ".join(f"{k} {v:g}" for k, v in values.items())
    fig = render.figure_instance(
        wing.points, instance.points, faces, pinned=pinned, title=f"{gen.kind}: {text}"
    )
    save_figure(fig, out / f"{stem}-instance.png", dpi=dpi)
    written.append(out / f"{stem}-instance.png")
    progress.advance(task)

    if family_points:
        fig = render.figure_family(
            family_points,
            faces,
            title=f"a family of {gen.kind} instances from one parameterization (Fig. 10)",
        )
        save_figure(fig, out / f"{stem}-family.png", dpi=dpi)
        written.append(out / f"{stem}-family.png")
        progress.advance(task)

    pres = gen.preservation()
    tip = max(gen.groups, key=lambda g: wing.points[g.vertices, 1].mean())
    x_tip = gen.group_transform(tip)
    panels = []
    p = profile(tip.section, wing.points, instance.points, group=tip, x=x_tip)
    c = pres["tip"]
    panels.append(
        {
            **p,
            "name": f"tip section ({tip.name}): constrained, {c.n_pinned} pinned",
            "summary": f"max {c.max_pct:.3f} %, RMS {c.rms_pct:.3f} % chord; pinned "
            f"{c.pinned_max_pct:.1e} %",
        }
    )
    mid = pres["tip_midway"]
    if mid is not None:
        sec = next(s for s in _midway_sections(gen) if s.name == mid.section)
        p = profile(sec, wing.points, instance.points)
        panels.append(
            {
                **p,
                "name": f"midway to the next inboard section ({mid.section}): unconstrained",
                "summary": f"max {mid.max_pct:.3f} %, RMS {mid.rms_pct:.3f} % chord "
                "(vs best-fit rigid motion + scale)",
            }
        )
    fig = render.figure_preservation(panels, title="airfoil preservation (Fig. 11)")
    save_figure(fig, out / f"{stem}-preservation.png", dpi=dpi)
    written.append(out / f"{stem}-preservation.png")
    progress.advance(task)

    where = "vertical surface" if gen.kind == "cwing" else "winglet"
    fig = render.figure_sensitivity(
        instance.points,
        faces,
        fields,
        instance.points[vertex],
        title=f"Fig. 12: exact sensitivity to the normal motion n_p of "
        f"pilot point {vertex} (red star; {group.name}, inboard "
        f"face of the {where})",
    )
    save_figure(fig, out / f"{stem}-sensitivity.png", dpi=dpi)
    written.append(out / f"{stem}-sensitivity.png")
    progress.advance(task)
    return written


def _midway_sections(gen: Any) -> list[Any]:
    from ..wing.metrics import midway_section

    rest = gen.wing.points
    ordered = sorted(gen.groups, key=lambda g: rest[g.vertices, 1].mean())
    return [midway_section(gen.wing, a.section, b.section) for a, b in itertools.pairwise(ordered)]


def _print_tables(console: Any, report: dict[str, Any]) -> None:
    from rich import box
    from rich.table import Table

    s = report["setup"]
    t = Table(
        title=f"wingtip generator ({report['kind']}): set-up",
        show_header=False,
        box=box.SIMPLE_HEAD,
    )
    t.add_column("item")
    t.add_column("value", justify="right")
    rows = [
        ("surface vertices", f"{s['n_vertices']:,}"),
        ("lattice", f"{'x'.join(map(str, s['lattice_shape']))} = {s['n_control']} control points"),
        ("energy", s["energy"]),
        (
            "constrained sections",
            f"{len(s['sections'])} x {s['points_per_section']} pinned vertices",
        ),
        ("constraint rows / system size", f"{s['n_constraints']} / {s['system_size']}"),
        (
            "set-up: embed / energy / factorize",
            " / ".join(f"{1e3 * s['times_s'][k]:.0f} ms" for k in ("embed", "energy", "factorize")),
        ),
    ]
    d = report["deformation_ms"]
    rows.append(
        (
            "deformation (solve + apply)",
            f"{d['median']:.2f} ms median, {d['min']:.2f}-{d['max']:.2f} ms over {d['n']}",
        )
    )
    for r in rows:
        t.add_row(*r)
    console.print(t)

    t = Table(
        title="instances: max residual; airfoil preservation, max and RMS in % chord "
        "(Fig. 11), at the tip, midway inboard of it, worst constrained / free section",
        box=box.SIMPLE_HEAD,
        padding=(0, 1),
    )
    t.add_column("instance", no_wrap=True, overflow="ellipsis", max_width=14)
    for col in ("resid", "tip", "tip rms", "mid", "mid rms", "cons", "free"):
        t.add_column(col, justify="right", no_wrap=True)
    for inst in [report["instance"]] + report["family"]:
        mid = inst["tip_midway"] or {}
        wu = inst["worst_unconstrained"] or {}
        t.add_row(
            inst["label"],
            f"{inst['max_residual']:.0e}",
            f"{inst['tip']['max_pct']:.3f}",
            f"{inst['tip']['rms_pct']:.3f}",
            f"{mid.get('max_pct', float('nan')):.3f}",
            f"{mid.get('rms_pct', float('nan')):.3f}",
            f"{inst['worst_constrained']['max_pct']:.3f}",
            f"{wu.get('max_pct', float('nan')):.3f}",
        )
    console.print(t)

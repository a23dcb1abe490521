"""``shapeparam demo cad``: back to CAD (paper §7, Fig. 17) — pole transfer against refit.

A twenty-face CAD wing is lofted in code through NACA 0012 sections, tessellated, and
parameterized on a lattice with three rigid sections (root, mid-span, tip) driven by the wing
parameters sweep and tip twist, plus a pilot point on the upper surface at mid-span (a bump).
The solved lattice deformation is taken back to CAD both ways:

* *pole transfer* (the paper's Fig. 17): the faces' poles moved by the lattice;
* *refit* (the paper's future work): each face refitted to its deformed sampling, watertight.

For a grid of lattice resolutions and CAD pole counts the study measures the largest and RMS
distance between the CAD surface and the lattice-deformed dense sampling, and the largest gap
along shared edges, and writes the deformed wing as STEP, a table, pictures and a report.
"""

from __future__ import annotations

import json
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click
import numpy as np
from numpy.typing import NDArray

__all__ = ["CadCase", "cad", "parameterize", "run_case", "study"]

#: the design of the study: wing parameters and the bump of the upper-surface pilot point
DESIGN = {"sweep": 12.0, "twist_tip": -5.0}
BUMP = 0.03  # chord


@dataclass
class CadCase:
    """One cell of the study: a lattice resolution and a CAD pole count."""

    lattice: tuple[int, int, int]
    points_per_side: int
    transfer: dict[str, Any]
    refit: dict[str, Any]
    refit_seconds: float


def parameterize(
    model_cad: Any, lattice: tuple[int, int, int], *, tessellation: float = 5e-4
) -> tuple[Any, Any, Any]:
    """Tessellate the CAD wing and parameterize it: sections, wing parameters, a pilot point.

    Returns
    -------
    design : shapeparam.core.design.Design
    geometry : Geometry
        The tessellation.
    bump_vertex : int
    """
    import shapeparam as sp
    from shapeparam.cad.tessellate import tessellate
    from shapeparam.core.design import Design, LinearMap
    from shapeparam.wing import WingParameters, add_section_group

    geom = tessellate(model_cad, tessellation)
    lo, hi = model_cad.bounding_box()
    lo = np.minimum(lo, geom.points.min(axis=0))
    hi = np.maximum(hi, geom.points.max(axis=0))
    pad = np.array([0.15, 0.05, 0.15]) * max(hi - lo)
    model = sp.ShapeModel(
        geom, sp.Lattice(lo - pad, hi - lo + 2 * pad, lattice), energy="laplacian"
    )
    design = Design(model)
    span = hi[1] - lo[1]
    groups = [
        add_section_group(design, _station(geom, y, name), name=name)
        for name, y in (("root", lo[1]), ("mid", lo[1] + span / 2), ("tip", hi[1]))
    ]
    design.add(WingParameters(groups, per_section=False))
    target = np.array([0.4, lo[1] + span * 0.3, 0.06])
    upper = np.flatnonzero(geom.points[:, 2] > 0)
    k = int(upper[np.argmin(np.linalg.norm(geom.points[upper] - target, axis=1))])
    model.add(sp.PilotPoint(k, components="z"), name="bump")
    z0 = geom.points[k, 2]
    design.add(
        LinearMap(
            ["bump_height"], [("bump", 1)], [[1.0]], offset=[z0], defaults={"bump_height": 0.0}
        )
    )
    return design, geom, k


def _station(geom: Any, y: float, name: str) -> Any:
    """The section loop of the tessellation at a CAD section station (vertices on its edges)."""
    from shapeparam.wing.sections import section_from_loop

    size = float(np.ptp(geom.points, axis=0).max())
    idx = np.flatnonzero(np.abs(geom.points[:, 1] - y) <= 1e-7 * size)
    P = geom.points[idx]
    c = P.mean(axis=0)
    order = np.argsort(np.arctan2(P[:, 2] - c[2], P[:, 0] - c[0]))
    return section_from_loop(geom, idx[order], name=name)


def run_case(
    lattice: tuple[int, int, int],
    points_per_side: int,
    *,
    tolerance: float = 1e-4,
    write: Path | None = None,
) -> tuple[CadCase, dict[str, Any]]:
    """Solve the wing design on one lattice and take it back to CAD both ways."""
    from shapeparam.cad.loft import naca_loft_wing
    from shapeparam.cad.refit import refit
    from shapeparam.cad.transfer import pole_transfer
    from shapeparam.cad.write import write_cad

    wing = naca_loft_wing("0012", n_sections=11, semispan=4.0, n_points=points_per_side)
    design, geom, bump = parameterize(wing, lattice)
    res = design.solve({**DESIGN, "bump_height": BUMP})
    model = design.model
    pt = pole_transfer(wing, model)
    t0 = time.perf_counter()
    rf = refit(wing, model, tolerance)
    seconds = time.perf_counter() - t0
    case = CadCase(lattice, points_per_side, _brief(pt.report()), _brief(rf.report()), seconds)
    extra = {
        "wing": wing,
        "geometry": geom,
        "points": res.points,
        "transfer": pt,
        "refit": rf,
        "tolerance": tolerance,
        "max_residual": float(res.max_residual),
        "bump_vertex": bump,
    }
    if write is not None:
        extra["step"] = write_cad(rf, write / "wing-refit.step")
        extra["step_transfer"] = write_cad(pt, write / "wing-pole-transfer.step")
    return case, extra


def _brief(rep: dict[str, Any]) -> dict[str, Any]:
    keep = (
        "max_deviation",
        "rms_deviation",
        "max_gap",
        "poles",
        "rounds",
        "converged",
        "knots_inserted",
    )
    return {k: rep[k] for k in keep if k in rep}


def study(
    lattices: list[tuple[int, int, int]], pole_counts: list[int], *, tolerance: float = 1e-4
) -> list[CadCase]:
    """The table of the study: every lattice resolution with every CAD pole count."""
    return [run_case(lat, n, tolerance=tolerance)[0] for lat in lattices for n in pole_counts]


def surface_deviation(
    extra: dict[str, Any], which: str, n: int = 41
) -> list[tuple[NDArray, NDArray]]:
    """Per face: the deformed dense sample grid ``(n, n, 3)`` and the CAD surface's distance to it.

    This is the measure of :meth:`~shapeparam.cad.deformed.DeformedCad.face_deviation`, kept
    as fields for the picture.
    """
    from shapeparam.cad.deformed import face_samples

    deformed = extra[which]
    out = []
    for face, new in zip(deformed.model.faces, deformed.surfaces):
        u, v = face_samples(face.uv_bounds, n)
        target = deformed.deformation(face.surface.evaluate_grid(u, v).reshape(-1, 3))
        got = new.evaluate_grid(u, v).reshape(-1, 3)
        out.append((target.reshape(n, n, 3), np.linalg.norm(got - target, axis=1).reshape(n, n)))
    return out


def _figures(out: Path, cases: list[CadCase], extra: dict[str, Any]) -> list[Path]:
    from matplotlib import colors

    from shapeparam.plotting import new_figure, save_figure

    paths = []
    geom, P = extra["geometry"], extra["points"]
    upper = np.flatnonzero(geom.points[:, 2] >= 0)
    faces_up = geom.faces[np.all(np.isin(geom.faces, upper), axis=1)]
    fig, axes = new_figure(1, 2, width=6.0, height=4.6)
    axes = axes.ravel()
    devs = {w: surface_deviation(extra, w) for w in ("transfer", "refit")}
    vmin = max(min(d.min() for fields in devs.values() for _, d in fields), 1e-9)
    vmax = max(d.max() for fields in devs.values() for _, d in fields)
    for ax, (which, title) in zip(
        axes,
        (
            ("transfer", "pole transfer (Fig. 17)"),
            ("refit", f"refit, tolerance {extra['tolerance']:g}"),
        ),
    ):
        for X, d in devs[which]:
            if X[..., 2].mean() < 0:  # upper surface only
                continue
            tpc = ax.pcolormesh(
                X[..., 1],
                X[..., 0],
                np.maximum(d, vmin),
                shading="gouraud",
                norm=colors.LogNorm(vmin, vmax),
                cmap="magma",
            )
        worst = max(d.max() for _, d in devs[which])
        ax.set_title(f"{title}: max {worst:.1e} chord")
        ax.set_xlabel("span y")
        ax.set_ylabel("chord x")
        ax.invert_yaxis()
        ax.set_aspect("equal")
    fig.colorbar(tpc, ax=axes, label="CAD surface − deformed surface (chord)")
    paths.append(out / "cad-deviation.png")
    save_figure(fig, paths[-1])

    fig, axes = new_figure(1, 2, width=5.5, height=4.0)
    axes = axes.ravel()
    lat_labels = sorted({c.lattice for c in cases}, key=lambda s: np.prod(s))
    for ax, key, title in ((axes[0], "transfer", "pole transfer"), (axes[1], "refit", "refit")):
        for n in sorted({c.points_per_side for c in cases}):
            row = [
                next(c for c in cases if c.lattice == lat and c.points_per_side == n)
                for lat in lat_labels
            ]
            ax.semilogy(
                [np.prod(lat) for lat in lat_labels],
                [getattr(c, key)["max_deviation"] for c in row],
                "o-",
                label=f"{row[0].transfer['poles']} CAD poles",
            )
        ax.set_xlabel("lattice control points")
        ax.set_ylabel("max deviation (chord)")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    paths.append(out / "cad-resolution.png")
    save_figure(fig, paths[-1])

    fig, ax = new_figure(1, 1, width=9.0, height=3.6)
    ax = ax[0, 0]
    G = extra["geometry"]
    ax.triplot(
        G.points[:, 1],
        G.points[:, 0],
        G.faces[np.all(np.isin(G.faces, upper), axis=1)],
        lw=0.5,
        color="0.55",
    )
    ax.triplot(P[:, 1], P[:, 0], faces_up, lw=0.4, color="tab:blue", alpha=0.8)
    b = extra["bump_vertex"]
    ax.plot(P[b, 1], P[b, 0], "r*", ms=10, label="pilot point (bump)")
    ax.set_title(
        f"planform: baseline (grey) and deformed (sweep {DESIGN['sweep']:g}°, "
        f"tip twist {DESIGN['twist_tip']:g}°, bump {BUMP:g} c)"
    )
    ax.set_xlabel("span y")
    ax.set_ylabel("chord x")
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.legend(fontsize=8, loc="lower right")
    paths.append(out / "cad-planform.png")
    save_figure(fig, paths[-1])
    return paths


@click.command()
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("out/cad"),
    show_default=True,
    help="Output directory.",
)
@click.option("--quick", is_flag=True, help="One lattice and one pole count (smoke test).")
@click.option(
    "--tolerance", type=float, default=1e-4, show_default=True, help="Refit tolerance, in chords."
)
def cad(out: Path, quick: bool, tolerance: float) -> None:
    """Paper §7 / Fig. 17: a CAD wing deformed by a wing parameterization, back to STEP."""
    from rich.console import Console
    from rich.table import Table

    from shapeparam.io.atomic import atomic_write

    console = Console(stderr=True, width=140)
    out.mkdir(parents=True, exist_ok=True)
    lattices = [(6, 8, 4)] if quick else [(4, 6, 3), (6, 8, 4), (8, 12, 5), (12, 16, 6)]
    poles = [21] if quick else [11, 21, 41]
    t0 = time.perf_counter()
    main_case, extra = run_case((6, 8, 4), 21, tolerance=tolerance, write=out)
    cases = []
    with console.status("lattice × CAD resolution study"):
        for lat in lattices:
            for n in poles:
                cases.append(
                    main_case
                    if (lat, n) == ((6, 8, 4), 21)
                    else run_case(lat, n, tolerance=tolerance)[0]
                )
    figures = _figures(out, cases, extra)
    table = Table(title="distance to the lattice-deformed surface (chord)")
    for col in (
        "lattice",
        "CAD poles",
        "transfer max",
        "transfer RMS",
        "refit max",
        "refit RMS",
        "refit gap",
        "refit poles",
        "refit s",
    ):
        table.add_column(col, justify="right")
    for c in cases:
        table.add_row(
            "×".join(map(str, c.lattice)),
            str(c.transfer["poles"]),
            f"{c.transfer['max_deviation']:.2e}",
            f"{c.transfer['rms_deviation']:.2e}",
            f"{c.refit['max_deviation']:.2e}",
            f"{c.refit['rms_deviation']:.2e}",
            f"{c.refit['max_gap']:.1e}",
            str(c.refit["poles"]),
            f"{c.refit_seconds:.2f}",
        )
    console.print(table)
    report = {
        "design": {**DESIGN, "bump": BUMP},
        "tolerance": tolerance,
        "faces": len(extra["wing"].faces),
        "max_residual": extra["max_residual"],
        "cases": [c.__dict__ for c in cases],
        "files": [str(extra["step"]), str(extra["step_transfer"]), *map(str, figures)],
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "seconds": time.perf_counter() - t0,
    }
    with atomic_write(out / "report.json") as fh:
        json.dump(
            report, fh, indent=2, default=lambda o: list(o) if isinstance(o, tuple) else str(o)
        )
    console.print(f"wrote {out}/report.json, {len(figures)} figures and 2 STEP files")

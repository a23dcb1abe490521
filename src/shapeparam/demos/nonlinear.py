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

Writes ``nonlinear-*.png``, ``report.json`` and ``report.md`` to ``--out``.
"""

from __future__ import annotations

import json
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import click
import numpy as np

from ..cli.options import out_dir_option

__all__ = ["airfoil_case", "lofted_wing", "nonlinear", "run_all", "volume_case", "wing_case"]


@dataclass
class Case:
    """One demonstration: the constrained and the unconstrained model and what they measured."""

    name: str
    title: str
    model: Any
    free: Any
    numbers: dict[str, Any] = field(default_factory=dict)


def _solve_timed(model: Any, targets: dict) -> tuple[Any, float]:
    t0 = time.perf_counter()
    res = model.solve(targets)
    return res, time.perf_counter() - t0


def _result_numbers(res: Any, seconds: float) -> dict[str, Any]:
    return {"iterations": res.iterations, "history": [float(h) for h in res.history],
            "solve_s": seconds, "max_residual": res.max_residual, "energy": res.energy,
            "residuals": {k: v.tolist() for k, v in res.residuals.items()}}


# ---------------------------------------------------------------------- (a) volume
def volume_case(subdivisions: int = 4, lattice: tuple[int, int, int] = (5, 5, 5),
                pull: tuple[float, float, float] = (0.6, 0.0, 0.35)) -> Case:
    """A closed ellipsoid keeps its volume while its nose moves by ``pull``."""
    import trimesh

    import shapeparam as sp
    from shapeparam.constraints.volume import EnclosedVolume

    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    g = sp.Geometry(m.vertices * np.array([1.0, 0.45, 0.3]), faces=m.faces, name="ellipsoid")
    nose_v, tail_v = g.nearest((1, 0, 0)), g.nearest((-1, 0, 0))
    target = g.points[nose_v] + np.asarray(pull)
    models = []
    for constrained in (True, False):
        model = sp.ShapeModel(g, sp.Lattice.around(g, shape=lattice), energy="elastic")
        if constrained:
            model.add(EnclosedVolume.of(g), name="volume")
        model.add(sp.PilotPoint(nose_v), name="nose")
        model.add(sp.PilotPoint(tail_v), name="tail")
        models.append(model)
    model, free = models
    V0 = float(g.to_trimesh().volume)
    res, secs = _solve_timed(model, {"nose": target})
    free_res, _ = _solve_timed(free, {"nose": target})
    v_free = float(trimesh.Trimesh(free_res.points, g.faces, process=False).volume)
    v_held = float(trimesh.Trimesh(res.points, g.faces, process=False).volume)  # independent
    numbers = _result_numbers(res, secs)
    numbers.update(
        n_points=g.n_points, n_faces=len(g.faces), lattice=list(lattice),
        pull=list(pull), pull_fraction_of_length=float(np.linalg.norm(pull) / 2.0),
        rest_volume=V0, volume=v_held, volume_relative_error=abs(v_held - V0) / V0,
        unconstrained_volume=v_free, unconstrained_volume_change=(v_free - V0) / V0,
        max_displacement=float(np.abs(res.points - g.points).max()))
    return Case("volume", "closed body: volume held while the nose moves", model, free, numbers)


# ---------------------------------------------------------------------- (b) airfoil
def airfoil_case(n: int = 201, lattice: tuple[int, int] = (18, 7),
                 moves: tuple[tuple[float, float, float], ...] = ((0.3, 0.05, 0.03),
                                                                 (0.6, 0.06, 0.04),
                                                                 (0.85, 0.04, 0.03)),
                 fd_step: float = 1e-6) -> Case:
    """NACA 0012: camber through pilot points, area and trailing-edge angle held.

    ``moves`` are ``(chord station, upper Δy, lower Δy)``: the mean line rises and the section
    thickens there, which alone would add area and open the trailing-edge wedge.  The wedge
    angle is measured between the trailing-edge vertices and the vertices at 91 % chord.
    """
    import shapeparam as sp
    from shapeparam.constraints.angle import Angle
    from shapeparam.constraints.area import EnclosedArea

    foil = sp.airfoil.naca4("0012", n=n)
    k = int(np.sum(foil.points[foil.sections["upper"], 0] > 0.92))  # last ~8 % of the chord
    models = []
    for constrained in (True, False):
        model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=lattice), energy="elastic",
                              tol=1e-13)
        if constrained:
            model.add(EnclosedArea.of(foil), name="area")
            model.add(Angle((0, k), (n - 1, n - 1 - k)), name="te-angle")
        model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
        model.add(sp.PilotPoint(0), name="te-upper")
        for x, _, _ in moves:
            iu, il = sp.airfoil.station(foil, x)
            model.add(sp.PilotPoint(iu, components="y"), name=f"up{int(100 * x)}")
            model.add(sp.PilotPoint(il, components="y"), name=f"lo{int(100 * x)}")
        models.append(model)
    model, free = models
    targets = {}
    for x, du, dl in moves:
        iu, il = sp.airfoil.station(foil, x)
        targets[f"up{int(100 * x)}"] = foil.points[iu, 1] + du
        targets[f"lo{int(100 * x)}"] = foil.points[il, 1] + dl
    A0 = float(model.targets["area"][0])
    W0 = float(model.targets["te-angle"][0])
    res, secs = _solve_timed(model, targets)
    _solve_timed(free, targets)
    area_p, angle_p = model["area"], model["te-angle"]
    free_area = float(area_p.value(free.points[area_p.vertices])[0])
    free_angle = float(angle_p.value(free.points[angle_p.vertices])[0])
    t0 = time.perf_counter()
    S = model.sensitivities()
    sens_s = time.perf_counter() - t0
    fd_err = _fd_check(model, S, fd_step)
    numbers = _result_numbers(res, secs)
    numbers.update(
        n_points=n, lattice=list(lattice), moves=[list(m) for m in moves], wedge_vertices=k,
        rest_area=A0, area=float(res.values["area"][0]),
        area_relative_error=abs(float(res.values["area"][0]) - A0) / A0,
        unconstrained_area_change=(free_area - A0) / A0,
        rest_te_angle_deg=float(np.degrees(W0)),
        te_angle_deg=float(np.degrees(res.values["te-angle"][0])),
        te_angle_relative_error=abs(float(res.values["te-angle"][0]) - W0) / W0,
        unconstrained_te_angle_deg=float(np.degrees(free_angle)),
        sensitivities_s=sens_s, sensitivity_fd_max_relative_error=fd_err,
        mean_camber_change=float(np.mean([(du + dl) / 2 for _, du, dl in moves])),
        mean_thickness_change=float(np.mean([du - dl for _, du, dl in moves])))
    return Case("airfoil", "NACA 0012: camber changes, area and trailing-edge angle held",
                model, free, numbers)


def _fd_check(model: Any, S: np.ndarray, h: float) -> float:
    """Largest relative difference between ``dT/dX`` and central differences of re-solves."""
    base = model.targets
    worst = 0.0
    for name, sl in model.slices().items():
        for j in range(sl.stop - sl.start):
            pts = []
            for sign in (1, -1):
                t = dict(base)
                t[name] = base[name].copy()
                t[name][j] += sign * h
                pts.append(model.solve(t).points)
            fd = (pts[0] - pts[1]).reshape(-1) / (2 * h)
            col = S[:, sl.start + j]
            worst = max(worst, float(np.abs(fd - col).max() / max(np.abs(col).max(), 1e-300)))
    model.solve(base)
    return worst


# ---------------------------------------------------------------------- (c) wing
def lofted_wing(n_section: int = 41, n_span: int = 13, span: float = 3.0, taper: float = 0.6,
                sweep_deg: float = 20.0) -> Any:
    """A closed, swept, tapered NACA 0012 wing: lofted sections plus flat root and tip caps.

    Returns a :class:`~shapeparam.geometry.Geometry` with sections ``"s0"`` ... and metadata
    ``leading_edge`` (the leading-edge vertex of every section, root to tip).
    """
    import shapeparam as sp

    foil = sp.airfoil.naca4("0012", n=n_section)
    xy = foil.points
    le = foil.nearest((0, 0))
    eta = np.linspace(0.0, 1.0, n_span)
    chord = 1.0 - (1.0 - taper) * eta
    x_le = eta * span * np.tan(np.radians(sweep_deg))
    pts = [np.c_[x_le[s] + chord[s] * xy[:, 0], np.full(n_section, span * eta[s]),
                 chord[s] * xy[:, 1]] for s in range(n_span)]
    P = np.vstack(pts)
    faces = []
    for s in range(n_span - 1):
        a, b = s * n_section, (s + 1) * n_section
        for i in range(n_section):
            j = (i + 1) % n_section
            faces += [[a + i, b + i, a + j], [a + j, b + i, b + j]]
    centres = []
    for s, flip in ((0, False), (n_span - 1, True)):
        c = P.shape[0] + len(centres)
        centres.append(pts[s].mean(axis=0))
        base = s * n_section
        for i in range(n_section):
            j = (i + 1) % n_section
            tri = [c, base + i, base + j]
            faces.append(tri[::-1] if flip else tri)
    P = np.vstack([P, np.array(centres)])
    sections = {f"s{s}": np.arange(s * n_section, (s + 1) * n_section) for s in range(n_span)}
    return sp.Geometry(P, faces=np.array(faces), sections=sections, name="wing",
                       metadata={"leading_edge": [s * n_section + le for s in range(n_span)],
                                 "span": span, "chord": chord.tolist()})


def wing_case(lattice: tuple[int, int, int] = (5, 8, 4), lift: float = 0.12, *,
              wing: Any = None) -> Case:
    """The leading edge stays straight while a mid-span upper-surface point is pulled up.

    The root section is fixed and the tip free: the wing bends like a cantilever.  Without the
    collinearity the leading edge bows; with it, it stays a straight line (which may turn
    about the root).
    """
    import shapeparam as sp
    from shapeparam.constraints.collinear import Collinearity

    wing = lofted_wing() if wing is None else wing
    le = np.asarray(wing.metadata["leading_edge"])
    mid = len(le) // 2
    sec = wing.sections[f"s{mid}"]
    P = wing.points[sec]
    x_le, c = P[:, 0].min(), np.ptp(P[:, 0])
    upper = sec[(P[:, 2] > 0)]
    pilot = int(upper[np.argmin(np.abs(wing.points[upper, 0] - (x_le + 0.15 * c)))])
    target = wing.points[pilot] + np.array([0.0, 0.0, lift])
    models = []
    for constrained in (True, False):
        model = sp.ShapeModel(wing, sp.Lattice.around(wing, shape=lattice, padding=0.1),
                              energy="elastic")
        if constrained:
            model.add(Collinearity(le), name="le-straight", target=0.0)
        model.add(sp.FixedRegion(wing.sections["s0"]), name="root")
        model.add(sp.PilotPoint(pilot), name="pull")
        models.append(model)
    model, free = models
    res, secs = _solve_timed(model, {"pull": target})
    _solve_timed(free, {"pull": target})
    numbers = _result_numbers(res, secs)
    numbers.update(
        n_points=wing.n_points, n_faces=len(wing.faces), lattice=list(lattice),
        lift=lift, pilot_vertex=pilot, leading_edge_vertices=le.tolist(),
        le_max_offset=_line_offset(res.points[le]),
        unconstrained_le_max_offset=_line_offset(free.points[le]),
        max_displacement=float(np.abs(res.points - wing.points).max()))
    return Case("wing", "wing: leading edge kept straight while mid-span pulls up", model,
                free, numbers)


def _line_offset(points: np.ndarray) -> float:
    """Largest distance of ``points`` from the line through the first and the last."""
    e = points[-1] - points[0]
    e = e / np.linalg.norm(e)
    d = points - points[0]
    return float(np.linalg.norm(d - np.outer(d @ e, e), axis=1).max())


def run_all(quick: bool = False) -> list[Case]:
    """The three demonstrations (``quick``: smaller meshes and lattices, for a smoke test)."""
    if quick:
        return [volume_case(subdivisions=2, lattice=(4, 4, 4)),
                airfoil_case(n=81, lattice=(10, 5)),
                wing_case(lattice=(4, 5, 3), wing=lofted_wing(n_section=21, n_span=7))]
    return [volume_case(), airfoil_case(), wing_case()]


# ---------------------------------------------------------------------- figures
def _mesh_panel(ax: Any, points: np.ndarray, faces: np.ndarray, color: str, title: str,
                view: tuple[float, float] = (18, -60)) -> None:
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
    shapes = ((g.points, "0.35", "--", f"baseline, V = {num['rest_volume']:.4f}"),
              (case.free.points, "tab:red", "-",
               f"pilot points only: V {100 * num['unconstrained_volume_change']:+.1f} %"),
              (case.model.points, "tab:blue", "-",
               f"+ volume held: |ΔV|/V = {_fmt(num['volume_relative_error'])}"))
    from matplotlib.collections import LineCollection

    for ax, axis, name in zip(axes[0], (2, 1), ("side view (x, z)", "top view (x, y)")):
        for pts, color, ls, label in shapes:
            ax.add_collection(LineCollection(_silhouette(pts, g.faces, axis), colors=color,
                                             linestyles=ls, linewidths=1.4, label=label))
        ax.autoscale()
        for pts in (g.points, case.model.points):
            ax.plot(*pts[[nose]][:, [0, axis]].T, "^", color="k", ms=6)
            ax.plot(*pts[[tail]][:, [0, axis]].T, "s", color="k", ms=5)
        ax.annotate("", xy=case.model.points[nose, [0, axis]], xytext=g.points[nose, [0, axis]],
                    arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.0})
        ax.set_aspect("equal")
        ax.set_title(name, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    axes[0, 0].legend(loc="lower center", fontsize=7, bbox_to_anchor=(1.05, -0.42), ncol=3)
    fig.suptitle(f"(a) ellipsoid, {num['n_points']} vertices: nose pulled by "
                 f"{num['pull_fraction_of_length'] * 100:.0f} % of the length, tail pinned "
                 f"({num['iterations']} Newton-KKT iterations)", fontsize=10)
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
        draw_polyline(ax, case.free.points, color="tab:red", lw=1.2,
                      label=f"pilots only: area {100 * num['unconstrained_area_change']:+.1f} %, "
                            f"TE {num['unconstrained_te_angle_deg']:.2f}°")
        draw_polyline(ax, case.model.points, color="tab:blue", lw=1.6,
                      label=f"area, TE angle held: {num['te_angle_deg']:.2f}°")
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
    fig.suptitle(f"(b) camber +{num['mean_camber_change']:.2f} c, thickness "
                 f"+{num['mean_thickness_change']:.2f} c at 30/60/85 % chord; "
                 f"area error {_fmt(num['area_relative_error'])}, TE angle error "
                 f"{_fmt(num['te_angle_relative_error'])}", fontsize=10)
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
    _mesh_panel(ax3, case.model.points, g.faces, "tab:blue", "straight leading edge held",
                view=(24, -130))
    P = case.model.points[le]
    ax3.plot(P[:, 0], P[:, 1], P[:, 2], color="k", lw=1.6)
    ax3.scatter(*case.model.points[[pv]].T, color="k", marker="^", s=30, depthshade=False)
    ax = fig.add_subplot(1, 2, 2)
    y = g.points[le, 1]
    ax.plot(y, g.points[le, 2], color="0.35", ls="--", lw=1.2, label="baseline")
    for m, color, label in ((case.free, "tab:red",
                             f"pilot only: off its line by {num['unconstrained_le_max_offset']:.3f}"),
                            (case.model, "tab:blue",
                             f"+ collinearity: off by {_fmt(num['le_max_offset'])}")):
        z = m.points[le, 2]
        ax.plot(m.points[le, 1], z, color=color, marker="o", ms=3, lw=1.4, label=label)
        ax.plot(m.points[le[[0, -1]], 1], z[[0, -1]], color=color, lw=0.6, ls=":")
    ax.axvline(g.points[pv, 1], color="0.6", lw=0.8)
    lo, hi = ax.get_ylim()
    ax.text(g.points[pv, 1], lo + 0.55 * (hi - lo), " pilot's span station", fontsize=7,
            color="0.4")
    ax.set_xlabel("span y")
    ax.set_ylabel("leading-edge height z")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    fig.suptitle(f"(c) swept wing, root fixed, upper surface at mid-span pulled up "
                 f"{num['lift']} "
                 f"(root chord 1); {num['iterations']} iterations", fontsize=10)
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
    return [_figure_volume(by["volume"], out), _figure_airfoil(by["airfoil"], out),
            _figure_wing(by["wing"], out), _figure_convergence(cases, out)]


# ---------------------------------------------------------------------- report
def _markdown(summary: dict[str, Any]) -> str:
    a, b, c = (summary["cases"][k] for k in ("volume", "airfoil", "wing"))

    def fmt(v: float) -> str:
        return f"{v:.1e}"

    def shape(case: dict[str, Any]) -> str:
        return "x".join(map(str, case["lattice"]))

    rows = [
        (f"(a) ellipsoid, {a['n_points']} vertices, {shape(a)} lattice", "volume + 2 pilot points",
         a, f"volume {fmt(a['volume_relative_error'])} rel.",
         f"volume {100 * a['unconstrained_volume_change']:+.1f} %"),
        (f"(b) NACA 0012, {b['n_points']} vertices, {shape(b)} lattice",
         "area + TE angle + 8 pilot values", b,
         f"area {fmt(b['area_relative_error'])}, TE angle {fmt(b['te_angle_relative_error'])} rel.",
         (f"area {100 * b['unconstrained_area_change']:+.1f} %, TE angle "
         f"{b['rest_te_angle_deg']:.2f}° → {b['unconstrained_te_angle_deg']:.2f}°")),
        (f"(c) swept wing, {c['n_points']} vertices, {shape(c)} lattice",
         "leading-edge collinearity + root + pilot", c, f"LE offset {fmt(c['le_max_offset'])}",
         f"LE offset {c['unconstrained_le_max_offset']:.3f}"),
    ]
    lines = [
        "# Nonlinear shape parameters held exactly",
        "",
        "| case | parameters | iterations | solve (s) | held to | without the constraint |",
        "|---|---|---:|---:|---|---|",
    ]
    lines += [f"| {name} | {params} | {num['iterations']} | {num['solve_s']:.2f} | {held} | {free} |"
              for name, params, num, held, free in rows]
    lines += [
        "",
        (f"(a) the nose moves by {100 * a['pull_fraction_of_length']:.0f} % of the body length; "
         "the volume is recomputed independently (trimesh) on the result.  (b) exact "
         f"sensitivities dT/dX at the solution ({b['sensitivities_s'] * 1e3:.0f} ms) agree with "
         f"central differences of re-solves to {fmt(b['sensitivity_fd_max_relative_error'])} "
         "relative (largest over all columns)."),
        "",
        "Residual histories (max |X − F(T)| after each iteration):",
        "",
    ]
    for name, case in summary["cases"].items():
        lines.append(f"* {name}: " + ", ".join(f"{h:.1e}" for h in case["history"]))
    machine = summary["machine"]
    lines += ["", (f"Wall time {summary['wall_s']:.1f} s on {machine['platform']} "
              f"({machine['processor']})."), ""]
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
    summary = {"cases": {c.name: c.numbers for c in cases}, "wall_s": time.perf_counter() - t0,
               "machine": {"python": platform.python_version(), "platform": platform.platform(),
                           "processor": platform.processor() or platform.machine()},
               "figures": [p.name for p in written]}
    with atomic_write(out / "report.json") as fh:
        json.dump(summary, fh, indent=2)
    with atomic_write(out / "report.md") as fh:
        fh.write(_markdown(summary))
    table = Table(title="nonlinear shape parameters")
    for col in ("case", "iterations", "solve s", "max residual", "held to (relative)"):
        table.add_column(col, justify="left" if col == "case" else "right")
    held = {"volume": cases[0].numbers["volume_relative_error"],
            "airfoil": max(cases[1].numbers["area_relative_error"],
                           cases[1].numbers["te_angle_relative_error"]),
            "wing": cases[2].numbers["le_max_offset"]}
    for c in cases:
        table.add_row(c.name, str(c.numbers["iterations"]), f"{c.numbers['solve_s']:.2f}",
                      f"{c.numbers['max_residual']:.1e}", f"{held[c.name]:.1e}")
    console.print(table)
    console.print(f"wrote {len(written)} figures and report.md/report.json to {out}")

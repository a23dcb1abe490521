"""A picture of a parameterization: geometry, lattice, pilot points, parameters labelled.

:func:`plot_case` draws the baseline and the deformed surface of a :class:`Case`, the
(displaced) control lattice and the vertices every shape parameter reads, design variables in
red and constraints in black, each parameter labelled by name.  2D geometries (airfoils) are
drawn as polylines; 3D surfaces as shaded triangulations in an isometric view, with a front view
beside it.  Parameters that read many vertices (a volume, a whole loop) are named in the legend
rather than marked vertex by vertex.

In the 3D views the parameter names are not written at their vertices, where they would pile up
on each other and on the surface (parameters often share a region, and a front view puts the
leading and trailing edges on the same spot): they stand in a column beside each view, in the
order of their projected height, joined to their vertices by leader lines.  Each axis gets at
most 4 ticks, fewer along a thin one, so the tick labels of a flat wing do not run together.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from .case import Case

__all__ = ["MARK_LIMIT", "plot_case"]

#: parameters reading more vertices than this are not marked vertex by vertex
MARK_LIMIT = 40

_ROLE_STYLE = {"design-variable": ("tab:red", "^"), "constraint": ("k", "s")}
_LIGHT = np.array([-0.4, -0.3, 0.85]) / np.linalg.norm([-0.4, -0.3, 0.85])


def _lattice_nodes(deformer: Any, D: NDArray | None) -> list[NDArray]:
    """Control grids ``(*shape, d)`` of the lattice parts, displaced by ``D``."""
    out, start = [], 0
    for part in deformer.parts:
        n = part.n_control
        grid = getattr(part, "control_grid", None)
        if grid is not None:
            g = np.array(grid, dtype=float)
            if D is not None:
                g = g + np.asarray(D)[start : start + n].reshape(g.shape)
            out.append(g)
        start += n
    return out


def _grid_lines(grid: NDArray) -> list[NDArray]:
    """Polylines ``(k, d)`` along every lattice axis."""
    d = grid.shape[-1]
    lines = []
    for axis in range(d):
        moved = np.moveaxis(grid, axis, -2)  # (..., n_axis, d)
        lines += list(moved.reshape(-1, moved.shape[-2], d))
    return lines


def _marks(case: Case) -> list[tuple[str, str, NDArray]]:
    """(name, role, vertices) of every parameter, in model order."""
    return [(p.name, case.role(p.name), np.asarray(p.vertices)) for p in case.model.parameters]


def _draw_2d(
    ax: Any,
    case: Case,
    points: NDArray,
    D: NDArray,
    *,
    lattice: bool,
    labels: bool,
    field: NDArray | None,
    norm: Any,
) -> Any:
    base = case.model.geometry.points
    closed = case.model.geometry.closed

    def loop(P: NDArray) -> NDArray:
        return np.vstack([P, P[:1]]) if closed else P

    if lattice:
        for grid in _lattice_nodes(case.model.deformer, D):
            for line in _grid_lines(grid):
                ax.plot(line[:, 0], line[:, 1], color="0.7", lw=0.6, zorder=1)
            ax.plot(grid[..., 0].ravel(), grid[..., 1].ravel(), ".", color="0.55", ms=3, zorder=1)
    ax.plot(*loop(base).T, color="0.45", lw=1.0, ls="--", label="baseline", zorder=2)
    ax.plot(*loop(points).T, color="tab:blue", lw=1.6, label="deformed", zorder=3)
    mappable = None
    if field is not None:
        mappable = ax.scatter(
            points[:, 0], points[:, 1], c=field, cmap=_cmap(norm), norm=norm, s=10, zorder=3.5
        )
    seen: set[str] = set()
    many = []
    for name, role, verts in _marks(case):
        if verts.size > MARK_LIMIT:
            many.append(name)
            continue
        color, marker = _ROLE_STYLE[role]
        label = role if role not in seen else None
        seen.add(role)
        P = points[verts]
        if verts.size == 2:  # a relative position or distance: join its two vertices
            ax.plot(P[:, 0], P[:, 1], ":", color=color, lw=0.8, zorder=4)
        ax.plot(P[:, 0], P[:, 1], marker, color=color, ms=5, ls="none", label=label, zorder=4)
        if labels:
            ax.annotate(
                name,
                P.mean(axis=0),
                xytext=(4, 4),
                textcoords="offset points",
                fontsize=7,
                color=color,
                zorder=5,
            )
    if many:
        ax.plot([], [], " ", label="also: " + ", ".join(many))
    ax.set_aspect("equal")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=5, fontsize=7, frameon=False)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    return mappable


def _shade(tri: NDArray, rgb: tuple[float, float, float]) -> NDArray:
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-300
    k = 0.4 + 0.6 * np.abs(n @ _LIGHT)
    return np.clip(np.asarray(rgb)[None, :] * k[:, None], 0.0, 1.0)


def _cmap(norm: Any) -> str:
    """A diverging colour map for a signed field (symmetric norm), else a sequential one."""
    return "coolwarm" if norm is not None and norm.vmin < 0 else "viridis"


def vertex_normals(geometry: Any, points: NDArray) -> NDArray:
    """Unit outward normals ``(n, d)`` of a surface (area-weighted face normals) or of a 2D
    polyline (perpendicular to the central-difference tangent, outward for a closed loop)."""
    P = np.asarray(points, dtype=float)
    if geometry.dim == 3:
        if geometry.faces is None:
            raise InputError("normals of a 3D point set need faces")
        tri = P[geometry.faces]
        fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # length = 2 × area
        n = np.zeros_like(P)
        for k in range(3):
            np.add.at(n, geometry.faces[:, k], fn)
    else:
        if geometry.closed:
            t = np.roll(P, -1, axis=0) - np.roll(P, 1, axis=0)
            x, y = P[:, 0], P[:, 1]
            ccw = float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) > 0
        else:
            t = np.gradient(P, axis=0)
            ccw = True
        n = np.column_stack([t[:, 1], -t[:, 0]]) * (1.0 if ccw else -1.0)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(length > 0, length, 1.0)


def _baseline_lines(geo: Any, limit: int = 12) -> list[NDArray]:
    """Dashed outlines of the baseline surface: up to ``limit`` of its section loops (evenly
    spread), else its boundary edges, else the edges of up to 600 of its faces."""
    P = geo.points
    loops = [np.asarray(v, dtype=np.int64) for v in geo.sections.values() if len(v) > 2]
    if loops:
        pick = np.unique(np.linspace(0, len(loops) - 1, min(limit, len(loops))).round().astype(int))
        return [P[np.append(loops[i], loops[i][0])] for i in pick]
    if geo.faces is None:
        return []
    edges = np.sort(
        np.concatenate([geo.faces[:, [0, 1]], geo.faces[:, [1, 2]], geo.faces[:, [2, 0]]]), axis=1
    )
    uniq, counts = np.unique(edges, axis=0, return_counts=True)
    boundary = uniq[counts == 1]
    if len(boundary) == 0:
        step = max(1, len(geo.faces) // 600)
        boundary = np.unique(
            np.sort(np.concatenate([geo.faces[::step, [0, 1]], geo.faces[::step, [1, 2]]]), axis=1),
            axis=0,
        )
    return [P[e] for e in boundary]


def _draw_3d(
    ax: Any,
    case: Case,
    points: NDArray,
    D: NDArray,
    *,
    lattice: bool,
    elev: float,
    azim: float,
    field: NDArray | None,
    norm: Any,
) -> Any:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    geo = case.model.geometry
    mappable = None
    if geo.faces is not None:
        tri = points[geo.faces]
        if field is None:
            colors = _shade(tri, (0.35, 0.55, 0.85))
        else:
            from matplotlib import cm

            mappable = cm.ScalarMappable(norm=norm, cmap=_cmap(norm))
            rgb = mappable.to_rgba(field[geo.faces].mean(axis=1))[:, :3]
            colors = np.clip(rgb * (0.75 + 0.25 * _shade(tri, (1.0, 1.0, 1.0))), 0.0, 1.0)
        ax.add_collection3d(Poly3DCollection(tri, facecolors=colors, edgecolors="none", alpha=0.9))
    else:
        mappable = ax.scatter(
            *points.T,
            s=2,
            c=field if field is not None else "tab:blue",
            norm=norm if field is not None else None,
        )
    for k, line in enumerate(_baseline_lines(geo)):
        ax.plot(
            *line.T, color="0.25", lw=0.7, ls="--", label="baseline" if k == 0 else None, zorder=5
        )
    if lattice:
        for grid in _lattice_nodes(case.model.deformer, D):
            for line in _grid_lines(grid):
                ax.plot(*line.T, color="0.6", lw=0.4)
            ax.scatter(*grid.reshape(-1, 3).T, s=3, color="0.45", depthshade=False)
    for _name, role, verts in _marks(case):
        if verts.size > MARK_LIMIT:
            continue
        color, marker = _ROLE_STYLE[role]
        P = points[verts]
        ax.scatter(*P.T, s=12, color=color, marker=marker, depthshade=False)
    allp = (
        np.vstack([points, *[g.reshape(-1, 3) for g in _lattice_nodes(case.model.deformer, D)]])
        if lattice
        else points
    )
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = hi - lo
    pad = 0.02 * float(span.max())
    for setter, a, b in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), lo - pad, hi + pad):
        setter(a, b)
    ax.set_box_aspect(tuple(np.maximum(span + 2 * pad, 0.08 * float(span.max()))))  # true scale
    ax.view_init(elev=elev, azim=azim)
    _thin_ticks(ax, span + 2 * pad)
    ax.set_xlabel("x", labelpad=2)
    ax.set_ylabel("y", labelpad=2)
    ax.set_zlabel("z", labelpad=2)
    return mappable


def _thin_ticks(ax: Any, extent: NDArray) -> None:
    """At most 4 ticks per axis, 2 along an axis under a fifth of the longest, small labels."""
    from matplotlib.ticker import MaxNLocator

    longest = float(np.max(extent)) or 1.0
    for axis, length in zip((ax.xaxis, ax.yaxis, ax.zaxis), extent):
        ratio = float(length) / longest
        bins = 4 if ratio > 0.5 else 3 if ratio > 0.2 else 2
        axis.set_major_locator(MaxNLocator(nbins=bins, steps=[1, 2, 2.5, 5, 10]))
    ax.tick_params(labelsize=7, pad=0)


def _anchors(case: Case, points: NDArray) -> list[tuple[str, str, NDArray]]:
    """(name, role, anchor point) of every parameter marked vertex by vertex."""
    return [
        (name, role, points[verts].mean(axis=0))
        for name, role, verts in _marks(case)
        if 0 < verts.size <= MARK_LIMIT
    ]


def _leader_labels(
    ax: Any, anchors: list[tuple[str, str, NDArray]], *, side: str, fontsize: float = 7.0
) -> list[Any]:
    """Write the names of ``anchors`` beside a 3D axes, evenly spaced, with leader lines.

    The anchors are projected with the view.  When they spread much wider than tall (a wing
    seen from the front) the names stand in a row along the bottom of the axes, in the order of
    the anchors' projected ``x``; otherwise in a column just outside the axes on ``side``
    (``"left"`` or ``"right"``), in the order of their projected height.  Either way no two
    names overlap and the leader lines do not cross each other's names.  Returns the
    annotations.
    """
    from mpl_toolkits.mplot3d import proj3d

    if not anchors:
        return []
    M = ax.get_proj()
    to_axes = ax.transAxes.inverted()
    flat = []
    for name, role, p in anchors:
        x2, y2, _ = proj3d.proj_transform(*p, M)
        fx, fy = to_axes.transform(ax.transData.transform((float(x2), float(y2))))
        flat.append((name, role, float(x2), float(y2), float(fx), float(fy)))
    fx = np.array([f[4] for f in flat])
    fy = np.array([f[5] for f in flat])
    n = len(flat)
    wide = np.ptp(fx) > 2.5 * max(float(np.ptp(fy)), 1e-9) and n > 1
    rows = _rows_needed(ax, [f[0] for f in flat], fontsize) if wide else 0
    if rows:
        order = np.argsort(fx)
        step = min(0.22, 0.9 / max(n - 1, 1))
        start = 0.5 - 0.5 * step * (n - 1)
        # staggered on ``rows`` levels when the names are too long for one
        places = [(start + rank * step, 0.03 + 0.06 * (rank % rows)) for rank in range(n)]
        align = {"ha": "center", "va": "bottom"}
    else:
        order = np.argsort(fy)[::-1]  # top first
        step = min(0.08, 0.84 / max(n - 1, 1))
        top = 0.5 + 0.5 * step * (n - 1)
        x_text, ha = (-0.02, "right") if side == "left" else (1.02, "left")
        places = [(x_text, top - rank * step) for rank in range(n)]
        align = {"ha": ha, "va": "center"}
    out = []
    for (x_text, y_text), k in zip(places, order):
        name, role, x, y, _, _ = flat[k]
        color = _ROLE_STYLE[role][0]
        out.append(
            ax.annotate(
                name,
                xy=(x, y),
                xycoords="data",
                xytext=(x_text, y_text),
                textcoords="axes fraction",
                fontsize=fontsize,
                color=color,
                arrowprops={"arrowstyle": "-", "color": color, "lw": 0.5, "alpha": 0.7},
                annotation_clip=False,
                **align,
            )
        )
    return out


def _rows_needed(ax: Any, names: list[str], fontsize: float) -> int:
    """1 or 2 staggered rows in which these names fit along the axes' width, or 0 if none do."""
    from matplotlib.textpath import TextPath

    fig = ax.figure
    width_pt = ax.get_position().width * fig.get_figwidth() * 72.0
    n = len(names)
    step = min(0.22, 0.9 / max(n - 1, 1)) * width_pt  # the spacing the row uses
    widest = max(TextPath((0, 0), name, size=fontsize).get_extents().width for name in names)
    for rows in (1, 2):
        if widest + 4.0 < rows * step:  # neighbours on one level are ``rows`` steps apart
            return rows
    return 0


def _legend_3d(fig: Any, case: Case, *, field: bool) -> None:
    """One legend under the 3D views: baseline, deformed, the roles, unmarked parameters."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="0.25", lw=0.8, ls="--", label="baseline")]
    if not field:
        handles.append(Line2D([], [], color=(0.35, 0.55, 0.85), lw=4, label="deformed"))
    roles = {role for _, role, verts in _marks(case) if 0 < verts.size <= MARK_LIMIT}
    for role in ("design-variable", "constraint"):
        if role in roles:
            color, marker = _ROLE_STYLE[role]
            handles.append(Line2D([], [], color=color, marker=marker, ls="none", label=role))
    many = [name for name, _, verts in _marks(case) if verts.size > MARK_LIMIT]
    if many:
        handles.append(Line2D([], [], ls="none", label="also: " + ", ".join(many)))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)


def plot_case(
    case: Case,
    path: str | os.PathLike[str],
    *,
    points: NDArray | None = None,
    D: NDArray | None = None,
    lattice: bool = True,
    labels: bool = True,
    title: str | None = None,
    field: NDArray | None = None,
    field_label: str = "",
    dpi: int = 130,
) -> Path:
    """Draw a parameterization and write it as PNG (atomically).

    Parameters
    ----------
    case : Case
    path : str or os.PathLike
        The ``.png`` file.
    points : (n, d) ndarray, optional
        Deformed surface; default the model's current surface.
    D : (n_control, d) ndarray, optional
        Control displacements for the lattice; default the model's current ones.
    lattice : bool
        Draw the control lattice.
    labels : bool
        Write parameter names next to their vertices.
    title : str, optional
    field : (n,) ndarray, optional
        A value per vertex to colour the surface with (e.g. the magnitude of a sensitivity
        ``|dT/dX|``), with a colour bar labelled ``field_label``.
    field_label : str
    dpi : int

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from ..plotting import new_figure, save_figure

    model = case.model
    P = model.points if points is None else np.asarray(points, dtype=float)
    Dm = model.D if D is None else np.asarray(D, dtype=float)
    heading = title or (case.name or model.geometry.name)
    norm = None
    if field is not None:
        import matplotlib.colors as mcolors

        field = np.asarray(field, dtype=float).reshape(-1)
        if field.shape != (model.geometry.n_points,):
            from ..errors import InputError

            raise InputError(f"`field` needs {model.geometry.n_points} values, got {field.size}")
        if field.min() < 0:  # signed (a normal component): symmetric about zero
            a = float(np.abs(field).max()) or 1.0
            norm = mcolors.Normalize(vmin=-a, vmax=a)
        else:
            norm = mcolors.Normalize(vmin=float(field.min()), vmax=float(field.max()) or 1.0)
    if model.geometry.dim == 2:
        fig, axes = new_figure(1, 1, width=9.0, height=4.0)
        mappable = _draw_2d(
            axes[0, 0], case, P, Dm, lattice=lattice, labels=labels, field=field, norm=norm
        )
        axes[0, 0].set_title(heading, fontsize=10)
    else:
        fig, axes = new_figure(1, 2, width=6.0, height=5.5, subplot_kw={"projection": "3d"})
        for ax, (elev, azim, name) in zip(axes[0], ((25, -60, "isometric"), (0, 0, "front"))):
            mappable = _draw_3d(
                ax,
                case,
                P,
                Dm,
                lattice=lattice,
                elev=elev,
                azim=azim,
                field=field,
                norm=norm,
            )
            ax.set_title(f"{heading}: {name}", fontsize=10)
            if name == "front":  # the x axis points at the viewer
                ax.set_xticks([])
                ax.set_xlabel("")
    if field is not None and mappable is not None:
        fig.colorbar(mappable, ax=axes[0].tolist(), shrink=0.7, label=field_label)
    if model.geometry.dim == 3:
        _legend_3d(fig, case, field=field is not None)
    if model.geometry.dim == 3 and labels:
        anchors = _anchors(case, P)
        width = max((len(name) for name, _, _ in anchors), default=0)
        margin = min(0.25, 0.02 + 0.0065 * width)  # room for the name columns (7 pt text)
        if field is None:
            fig.subplots_adjust(left=margin, right=1.0 - margin, wspace=2 * margin)
        for ax, side in zip(axes[0], ("left", "right")):
            _leader_labels(ax, anchors, side=side)
    out = Path(path)
    save_figure(fig, out, dpi=dpi)
    return out

"""Pictures of wings with matplotlib 3D (Agg, no display needed).

Small functions that build :class:`matplotlib.figure.Figure` objects: the baseline against an
instance (paper Fig. 9), a family of instances (Fig. 10), airfoil preservation (Fig. 11) and a
surface colour map of a sensitivity (Fig. 12).  Surfaces are drawn with flat Lambert shading and
equal axis scales in orthographic projection; nothing is shown or printed — the caller saves
the figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "VIEWS",
    "draw_surface",
    "figure_family",
    "figure_instance",
    "figure_preservation",
    "figure_sensitivity",
    "frame",
    "shade",
]

#: named camera views: (elevation, azimuth) in degrees
VIEWS: dict[str, tuple[float, float]] = {
    "iso": (24.0, -128.0),
    "rear": (0.0, 0.0),  # from behind, looking forward: y to the right, z up
    "top": (90.0, 0.0),  # from above: y right, x down
}

#: orthographic 2D projections: (horizontal axis, vertical axis, depth axis towards the viewer)
PROJECTIONS: dict[str, tuple[int, int, int]] = {
    "rear": (1, 2, 0),  # from behind (viewer at +x): y right, z up
    "top": (1, 0, 2),  # from above (viewer at +z): y right, x down (axis inverted)
}
_AXIS = ("x (chord)", "y (span)", "z")

BLUE = (0.30, 0.50, 0.85)
ORANGE = (0.95, 0.55, 0.20)
_LIGHT = np.array([-0.45, -0.35, 0.82])


def _figure(**kw: Any) -> Any:
    from matplotlib.figure import Figure

    return Figure(**kw)


def shade(triangles: NDArray, rgb: Sequence[float] | NDArray, *, ambient: float = 0.38) -> NDArray:
    """Per-face colours ``(m, 3)``: ``rgb`` (one colour or ``(m, 3)``) times Lambert shading."""
    n = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-300
    light = _LIGHT / np.linalg.norm(_LIGHT)
    k = ambient + (1.0 - ambient) * np.abs(n @ light)
    base = np.broadcast_to(np.asarray(rgb, dtype=np.float64)[..., :3], (len(triangles), 3))
    return np.clip(base * k[:, None], 0.0, 1.0)


def draw_surface(
    ax: Any,
    points: NDArray,
    faces: NDArray,
    *,
    color: Sequence[float] = ORANGE,
    face_values: NDArray | None = None,
    cmap: Any = None,
    norm: Any = None,
    alpha: float = 1.0,
) -> Any:
    """Add a shaded triangulation to a 3D axes; returns the collection.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
    points : (n, 3) ndarray
    faces : (m, 3) int ndarray
    color : rgb
        Uniform colour (ignored with ``face_values``).
    face_values : (m,) ndarray, optional
        Scalar per face, coloured with ``cmap``/``norm``.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tri = points[faces]
    if face_values is not None:
        rgb = np.asarray(cmap(norm(face_values)))[:, :3]
        colors = shade(tri, rgb, ambient=0.75)
    else:
        colors = shade(tri, color)
    coll = Poly3DCollection(tri, facecolors=colors, edgecolors="none", alpha=alpha)
    ax.add_collection3d(coll)
    return coll


def draw_projection(
    ax: Any,
    surfaces: Sequence[tuple[NDArray, NDArray, Sequence[float]]],
    *,
    view: str = "rear",
    title: str | None = None,
) -> None:
    """Orthographic 2D view of triangulations on plain axes (painter's order, equal aspect).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    surfaces : sequence of (points (n, 3), faces (m, 3), rgb)
        Drawn one after the other (later ones on top), each with its far faces first.
    view : {"rear", "top"}
    """
    from matplotlib.collections import PolyCollection

    h, v, depth = PROJECTIONS[view]
    polys = []
    for points, faces, rgb in surfaces:
        tri = points[faces]
        order = np.argsort(tri[:, :, depth].mean(axis=1), kind="stable")
        poly = tri[order][:, :, [h, v]]
        ax.add_collection(
            PolyCollection(
                poly, facecolors=shade(tri, rgb)[order], edgecolors="face", linewidths=0.2
            )
        )
        polys.append(poly)
    poly = np.concatenate(polys)
    pts = poly.reshape(-1, 2)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.03 * float((hi - lo).max())
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    if view == "top":
        ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel(_AXIS[h])
    ax.set_ylabel(_AXIS[v])
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)


def frame(
    ax: Any,
    clouds: Sequence[NDArray],
    *,
    view: str = "iso",
    title: str | None = None,
    labels: bool = True,
    margin: float = 0.03,
    zoom: float = 1.0,
) -> None:
    """Equal-aspect orthographic framing of the points ``clouds`` and a named camera view."""
    pts = np.concatenate([np.asarray(c).reshape(-1, 3) for c in clouds])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.maximum(hi - lo, 1e-3 * float((hi - lo).max()))
    pad = margin * float(span.max())
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo), zoom=zoom)
    ax.set_proj_type("ortho")
    elev, azim = VIEWS[view]
    ax.view_init(elev=elev, azim=azim)
    if labels:
        ax.set_xticks(_ticks(lo[0], hi[0]))
        ax.set_yticks(_ticks(lo[1], hi[1]))
        ax.set_zticks(_ticks(lo[2], hi[2]))
        ax.set_xlabel("x (chord)")
        ax.set_ylabel("y (span)")
        ax.set_zlabel("z")
        if view == "rear":
            ax.set_xticks([])
            ax.set_xlabel("")
        if view == "top":
            ax.set_zticks([])
            ax.set_zlabel("")
    else:
        ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=10)


def _ticks(lo: float, hi: float) -> NDArray:
    """At most ~6 round ticks inside [lo, hi], spaced like the longest axes (0.5 or 1)."""
    step = 0.5 if hi - lo <= 3.0 else 1.0
    return np.arange(np.ceil(lo / step) * step, hi + 1e-9, step)


def figure_instance(
    baseline: NDArray,
    instance: NDArray,
    faces: NDArray,
    *,
    title: str = "",
    pinned: NDArray | None = None,
) -> Any:
    """Baseline (blue) and one instance (orange) in three views (paper Fig. 9).

    Parameters
    ----------
    baseline, instance : (n, 3) ndarray
    faces : (m, 3) int ndarray
    pinned : (k,) int ndarray, optional
        Pinned vertices, marked on the instance in the iso view.
    """
    fig = _figure(figsize=(12, 11), dpi=110, layout="constrained")
    grid = fig.add_gridspec(3, 1, height_ratios=[1.7, 0.55, 0.55])
    clouds = [baseline, instance]
    ax = fig.add_subplot(grid[0], projection="3d")
    ax.computed_zorder = False  # the instance over the (translucent) baseline
    draw_surface(ax, baseline, faces, color=BLUE, alpha=0.45).set_zorder(1)
    draw_surface(ax, instance, faces, color=ORANGE).set_zorder(2)
    if pinned is not None:
        p = instance[pinned]
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=5, c="k", depthshade=False, zorder=3)
    frame(
        ax,
        clouds,
        zoom=1.35,
        title="baseline (blue) and instance (orange); black dots: pinned section vertices",
    )
    for row, view, label in (
        (1, "rear", "rear view (from behind): y right, z up"),
        (2, "top", "top view: y right, x (flow) down"),
    ):
        ax = fig.add_subplot(grid[row])
        draw_projection(
            ax, [(baseline, faces, BLUE), (instance, faces, ORANGE)], view=view, title=label
        )
    if title:
        fig.suptitle(title, fontsize=12)
    return fig


def figure_family(
    instances: Sequence[tuple[str, NDArray]], faces: NDArray, *, ncols: int = 3, title: str = ""
) -> Any:
    """A grid of instances (Fig. 10): each panel titled with its parameters."""
    n = len(instances)
    ncols = max(1, min(ncols, n))
    nrows = int(np.ceil(n / ncols))
    fig = _figure(figsize=(4.6 * ncols, 3.9 * nrows), dpi=110, layout="constrained")
    allpts = [p for _, p in instances]
    for i, (label, pts) in enumerate(instances):
        ax = fig.add_subplot(nrows, ncols, i + 1, projection="3d")
        draw_surface(ax, pts, faces, color=ORANGE)
        frame(ax, allpts, title=label, labels=False, zoom=1.3)
    if title:
        fig.suptitle(title, fontsize=12)
    return fig


def figure_sensitivity(
    points: NDArray,
    faces: NDArray,
    fields: Sequence[tuple[str, NDArray]],
    pilot: NDArray,
    *,
    title: str = "",
) -> Any:
    """Surface colour maps of per-vertex sensitivity magnitudes (Fig. 12), one panel each.

    Parameters
    ----------
    points : (n, 3) ndarray
    faces : (m, 3) int ndarray
    fields : sequence of (str, (n,) ndarray)
        Panel title and per-vertex magnitude; one colour scale for all.
    pilot : (3,) ndarray
        The pilot point, marked with a red star.
    """
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    cmap = colormaps["viridis"]
    vmax = max(float(v.max()) for _, v in fields)
    norm = Normalize(0.0, max(vmax, 1e-300))
    fig = _figure(figsize=(6.6 * len(fields) + 1.0, 6.0), dpi=110, layout="constrained")
    axes = []
    for i, (label, values) in enumerate(fields):
        ax = fig.add_subplot(1, len(fields), i + 1, projection="3d")
        ax.computed_zorder = False  # keep the pilot-point star on top
        draw_surface(
            ax, points, faces, face_values=values[faces].mean(axis=1), cmap=cmap, norm=norm
        ).set_zorder(1)
        ax.scatter(
            [pilot[0]],
            [pilot[1]],
            [pilot[2]],
            marker="*",
            s=260,
            c="red",
            edgecolors="k",
            depthshade=False,
            zorder=5,
        )
        frame(ax, [points], title=label, zoom=1.25)
        axes.append(ax)
    fig.colorbar(
        ScalarMappable(norm=norm, cmap=cmap),
        ax=axes,
        shrink=0.6,
        label="sensitivity (per unit motion of the pilot point)",
    )
    if title:
        fig.suptitle(title, fontsize=12)
    return fig


def figure_preservation(panels: Sequence[dict[str, Any]], *, title: str = "") -> Any:
    """Airfoil preservation (Fig. 11): per section, the shape and the deviation along the chord.

    Parameters
    ----------
    panels : sequence of dict
        Each with ``"name"``, ``"reference"`` ``(k, 2)`` (the rigidly transformed original in
        the section's chord frame, unit chord), ``"deformed"`` ``(k, 2)`` (same frame),
        ``"deviation"`` ``(k,)`` (% chord), ``"pinned"`` ``(k,)`` bool, ``"summary"`` str.
    """
    fig = _figure(figsize=(6.4 * len(panels), 6.0), dpi=110, layout="constrained")
    grid = fig.add_gridspec(2, len(panels), height_ratios=[0.8, 1.0])
    for i, p in enumerate(panels):
        ref, dfm, dev, pin = p["reference"], p["deformed"], p["deviation"], p["pinned"]
        ax = fig.add_subplot(grid[0, i])
        loop = np.vstack([ref, ref[:1]])
        ax.plot(
            loop[:, 0], loop[:, 1], "-", color=BLUE, lw=2.2, label="rigidly transformed original"
        )
        loop = np.vstack([dfm, dfm[:1]])
        ax.plot(loop[:, 0], loop[:, 1], "--", color=ORANGE, lw=1.4, label="deformed")
        if pin.any():
            ax.plot(
                dfm[pin, 0], dfm[pin, 1], "o", mfc="none", mec="k", ms=7, label="pinned vertices"
            )
        ax.set_aspect("equal")
        ax.set_xlabel("x / c")
        ax.set_ylabel("z / c")
        ax.set_title(p["name"], fontsize=10)
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.5), ncol=3, frameon=False)
        ax2 = fig.add_subplot(grid[1, i])
        order = np.arange(len(dev))
        ax2.plot(order, dev, "-", color="k", lw=1.0)
        if pin.any():
            ax2.plot(order[pin], dev[pin], "o", mfc="none", mec="k", ms=6)
        ax2.set_xlabel("loop vertex (trailing edge → upper → leading edge → lower)")
        ax2.set_ylabel("deviation (% chord)")
        ax2.set_title(p["summary"], fontsize=9)
        ax2.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=12)
    return fig

"""Matplotlib pictures of 2D parameterizations: polylines, lattices, pilot points, fields.

Functions draw on a given :class:`matplotlib.axes.Axes` and return it; :func:`save_figure`
writes a figure as PNG atomically (whole or not at all).  matplotlib is imported here only, with
the non-interactive Agg backend, so the library stays importable without a display.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["draw_lattice", "draw_pilots", "draw_polyline", "new_figure", "save_figure"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def new_figure(
    nrows: int = 1, ncols: int = 1, *, width: float = 6.0, height: float = 3.0, **kw: Any
) -> tuple[Any, Any]:
    """A figure with ``nrows x ncols`` axes of ``width x height`` inches each."""
    plt = _plt()
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False, **kw
    )
    return fig, axes


def draw_polyline(
    ax: Any, points: NDArray, *, closed: bool = True, scale_y: float = 1.0, **style: Any
) -> Any:
    """Draw a 2D polyline ``(n, 2)``; ``scale_y`` exaggerates thickness (paper: ×2)."""
    pts = np.asarray(points)
    if closed:
        pts = np.vstack([pts, pts[:1]])
    ax.plot(pts[:, 0], pts[:, 1] * scale_y, **style)
    return ax


def draw_lattice(
    ax: Any, lattice: Any, D: NDArray | None = None, *, scale_y: float = 1.0, **style: Any
) -> Any:
    """Draw a 2D lattice's control net, displaced by ``D`` ``(n_control, 2)`` if given."""
    grid = np.array(lattice.control_grid, dtype=float)
    if D is not None:
        grid = grid + np.asarray(D).reshape(grid.shape)
    style = {"color": "0.55", "lw": 0.6, **style}
    for i in range(grid.shape[0]):
        ax.plot(grid[i, :, 0], grid[i, :, 1] * scale_y, **style)
    for j in range(grid.shape[1]):
        ax.plot(grid[:, j, 0], grid[:, j, 1] * scale_y, **style)
    ax.plot(grid[..., 0].ravel(), grid[..., 1].ravel() * scale_y, ".", ms=2.5, color=style["color"])
    return ax


def draw_pilots(
    ax: Any, points: NDArray, moved: list[int], pinned: list[int], *, scale_y: float = 1.0
) -> Any:
    """Mark moved pilot points (red triangles) and pinned ones (black squares)."""
    p = np.asarray(points)
    if pinned:
        ax.plot(p[pinned, 0], p[pinned, 1] * scale_y, "s", ms=5, color="k", label="pinned")
    if moved:
        ax.plot(p[moved, 0], p[moved, 1] * scale_y, "^", ms=7, color="tab:red", label="moved")
    return ax


def save_figure(fig: Any, path: str | os.PathLike[str], *, dpi: int = 130) -> None:
    """Write ``fig`` as PNG through an atomic replace, then close it."""
    from ..io.atomic import atomic_write

    try:
        with atomic_write(path, mode="wb") as fh:
            fig.savefig(fh, format="png", dpi=dpi, bbox_inches="tight")
    finally:
        _plt().close(fig)

"""Picture of a benchmark run: one bar chart per measure (for ``shapeparam bench``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..benchmark import CaseResult
from . import save_figure

__all__ = ["plot_results"]

_METRICS = (
    ("setup_s", "set-up [s]", True),
    ("deform_s", "deform [s]", True),
    ("peak_mb", "peak memory [MB]", True),
    ("residual", "max residual", True),
    ("roughness", "roughness", False),
    ("spread", "spread", False),
)


def plot_results(results: Sequence[CaseResult], path: Path) -> Path:
    """Grouped bar charts of every measure (problems on the x axis, one bar per configuration).

    Parameters
    ----------
    results : sequence of shapeparam.benchmark.CaseResult
        Successful cases.
    path : Path
        The PNG to write (atomically; its directory is created).

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problems = list(dict.fromkeys(r.problem for r in results))
    configs = list(dict.fromkeys(r.config for r in results))
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5))
    width = 0.8 / max(len(configs), 1)
    for ax, (key, title, log) in zip(axes.ravel(), _METRICS):
        for j, cfg in enumerate(configs):
            vals = []
            for p in problems:
                r = next((r for r in results if r.problem == p and r.config == cfg), None)
                v = None if r is None else getattr(r, key)
                vals.append(np.nan if v is None else max(float(v), 1e-17 if log else 0.0))
            ax.bar(
                np.arange(len(problems)) + (j - (len(configs) - 1) / 2) * width,
                vals,
                width,
                label=cfg,
            )
        sizes = {r.problem: r.n_points for r in results}
        ax.set_xticks(np.arange(len(problems)), [f"{p}\n{sizes[p]:,} vertices" for p in problems])
        ax.set_title(title)
        if log:
            ax.set_yscale("log")
        ax.grid(axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("shapeparam backends on the same problems")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, dpi=120)
    return path

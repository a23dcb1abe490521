"""Inverse design with SciPy's SLSQP: morph a NACA 0012 towards a NACA 2412 with exact gradients.

Eight pilot points (four on each side) are the design variables; the leading and trailing edges
are pinned by the parameterization itself.  For comparison, the same problem is solved with the
classical FFD baseline: 40 local control-point design variables, nothing pinned.  The optimizer
sees two geometric constraints with exact jacobians: the thickness at five stations may not drop
below 97 % of the baseline, and the enclosed area may not drop below the baseline.  The objective
is the squared distance of the surface to the target's vertices; its gradient is one transpose
apply of the lattice.

    python examples/scipy_inverse_design.py [--out DIR]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

import shapeparam as sp
from shapeparam import geomcon as gc
from shapeparam.adapters.scipy import PointObjective, minimize_args
from shapeparam.dv import DesignProblem


def build(
    parameterization: str = "pilot-points",
    n: int = 101,
) -> tuple[DesignProblem, np.ndarray]:
    """The design problem and the target surface ``(n, 2)``.

    ``"pilot-points"``: the constraint-based parameterization (edges pinned by the solve, eight
    pilot points as design variables).  ``"local"``: the classical FFD baseline, the lattice's
    interior control points moved vertically (40 design variables, nothing pinned).
    """
    foil = sp.airfoil.naca4("0012", n=n)
    target = sp.airfoil.naca4("2412", n=n).points
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(10, 5)), energy="elastic")
    if parameterization == "pilot-points":
        model.add(sp.PilotPoint(foil.nearest((0.0, 0.0))), name="le")
        model.add(sp.PilotPoint(foil.nearest((1.0, 0.0012))), name="te-up")
        model.add(sp.PilotPoint(foil.nearest((1.0, -0.0012))), name="te-lo")
        for i, xc in enumerate([0.1, 0.3, 0.5, 0.75]):
            up, lo = sp.airfoil.station(foil, xc)
            for side, v in (("up", up), ("lo", lo)):
                model.add(sp.PilotPoint(v, components="y"), name=f"{side}{i}")
        problem = DesignProblem(model)  # after the parameters: targets are snapshotted
        for name in model.names[3:]:
            problem.add_parameter_dv(name, lower=-0.2, upper=0.2)
    elif parameterization == "local":
        problem = DesignProblem(model)
        problem.add_local_dv("ffd", axis="y", ranges=[(1, 9), None], lower=-0.1, upper=0.1)
    else:
        raise ValueError(f"unknown parameterization {parameterization!r}")
    problem.add_constraint(
        "thickness", gc.Thickness(foil, (0.1, 0), (0.8, 0), n_chord=5), lower=0.97
    )
    problem.add_constraint("area", gc.EnclosedVolume(foil), lower=1.0)
    return problem, target


def optimize(parameterization: str) -> tuple[DesignProblem, np.ndarray, dict[str, float]]:
    """Run SLSQP on one parameterization; returns the problem, the optimum and a summary."""
    problem, target = build(parameterization)

    def value(P: np.ndarray) -> float:
        return float(np.sum((P - target) ** 2))

    def gradient(P: np.ndarray) -> np.ndarray:
        return 2.0 * (P - target)

    objective = PointObjective(problem, value, gradient)
    j0 = objective.fun(problem.x)
    res = minimize(
        method="SLSQP", options={"maxiter": 100, "ftol": 1e-12}, **minimize_args(problem, objective)
    )
    cons = problem.constraint_values(res.x)
    P = problem.points(res.x)
    le = problem.model.geometry.nearest((0.0, 0.0))
    summary = {
        "success": bool(res.success),
        "n_dv": problem.dv.size,
        "iterations": int(res.nit),
        "objective_start": j0,
        "objective_end": float(res.fun),
        "thickness_min": float(cons["thickness"].min()),
        "area": float(cons["area"][0]),
        "le_motion": float(np.linalg.norm(P[le] - problem.model.geometry.points[le])),
    }
    return problem, res.x, summary


def main(out: Path | None = None) -> dict[str, dict[str, float]]:
    """Both parameterizations; returns their summaries (writes ``inverse-design.png``)."""
    runs = {name: optimize(name) for name in ("pilot-points", "local")}
    if out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from shapeparam.io.atomic import atomic_write

        out.mkdir(parents=True, exist_ok=True)
        target = sp.airfoil.naca4("2412", n=101).points
        fig, axes = plt.subplots(2, 1, figsize=(8, 4.0), sharex=True)
        for ax, (name, (problem, x, summ)) in zip(axes, runs.items()):
            T0 = problem.model.geometry.points
            P = problem.points(x)
            ax.plot(T0[:, 0], T0[:, 1], color="0.6", lw=1, label="baseline NACA 0012")
            ax.plot(target[:, 0], target[:, 1], "k--", lw=1, label="target NACA 2412")
            ax.plot(P[:, 0], P[:, 1], color="C3", lw=1.5, label="optimized")
            ax.set_aspect("equal")
            ax.set_title(
                f"{name} ({summ['n_dv']} design variables): J "
                f"{summ['objective_start']:.2e} → {summ['objective_end']:.2e} in "
                f"{summ['iterations']} SLSQP iterations; leading edge moved "
                f"{summ['le_motion']:.1e}",
                fontsize=9,
            )
        axes[-1].legend(
            loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=3, fontsize=8, frameon=False
        )
        fig.tight_layout()
        with atomic_write(out / "inverse-design.png", mode="wb") as fh:
            fig.savefig(fh, dpi=120, format="png")
        plt.close(fig)
    return {name: summ for name, (_, _, summ) in runs.items()}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."), help="where to write the figure")
    args = parser.parse_args()
    for name, summary in main(args.out).items():
        print(name)
        for key, val in summary.items():
            print(f"  {key:>16}: {val}")

"""Inverse design with SciPy's SLSQP: morph a NACA 0012 towards a NACA 2412 with exact gradients.

Eight pilot points (four on each side) are the design variables; the leading and trailing edges
are pinned by the parameterization itself.  The optimizer sees two geometric constraints with
exact jacobians: the thickness at five stations may not drop below 97 % of the baseline, and the
enclosed area may not drop below the baseline.  The objective is the squared distance of the
surface to the target's vertices; its gradient is one transpose apply of the lattice.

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


def build(n: int = 101) -> tuple[DesignProblem, np.ndarray]:
    """The design problem and the target surface ``(n, 2)``."""
    foil = sp.airfoil.naca4("0012", n=n)
    target = sp.airfoil.naca4("2412", n=n).points
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(10, 5)), energy="elastic")
    model.add(sp.PilotPoint(foil.nearest((0.0, 0.0))), name="le")
    model.add(sp.PilotPoint(foil.nearest((1.0, 0.0012))), name="te-up")
    model.add(sp.PilotPoint(foil.nearest((1.0, -0.0012))), name="te-lo")
    for i, xc in enumerate([0.1, 0.3, 0.5, 0.75]):
        up, lo = sp.airfoil.station(foil, xc)
        for side, v in (("up", up), ("lo", lo)):
            name = f"{side}{i}"
            model.add(sp.PilotPoint(v, components="y"), name=name)
    problem = DesignProblem(model)  # after the parameters: targets are snapshotted
    for name in model.names[3:]:
        problem.add_parameter_dv(name, lower=-0.2, upper=0.2)
    problem.add_constraint(
        "thickness", gc.Thickness(foil, (0.1, 0), (0.8, 0), n_chord=5), lower=0.97
    )
    problem.add_constraint("area", gc.EnclosedVolume(foil), lower=1.0)
    return problem, target


def main(out: Path | None = None) -> dict[str, float]:
    """Run the optimization; returns a summary (and writes ``inverse-design.png`` to ``out``)."""
    problem, target = build()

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
    summary = {
        "success": bool(res.success),
        "iterations": int(res.nit),
        "objective_start": j0,
        "objective_end": float(res.fun),
        "thickness_min": float(cons["thickness"].min()),
        "area": float(cons["area"][0]),
    }
    if out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        out.mkdir(parents=True, exist_ok=True)
        P = problem.points(res.x)
        T0 = problem.model.geometry.points
        fig, ax = plt.subplots(figsize=(8, 3))
        ax.plot(T0[:, 0], T0[:, 1], color="0.6", lw=1, label="baseline NACA 0012")
        ax.plot(target[:, 0], target[:, 1], "k--", lw=1, label="target NACA 2412")
        ax.plot(P[:, 0], P[:, 1], color="C3", lw=1.5, label="optimized")
        ax.set_aspect("equal")
        ax.set_title(f"SLSQP inverse design: J {j0:.2e} → {res.fun:.2e} in {res.nit} iterations")
        ax.legend(
            loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=3, fontsize=8, frameon=False
        )
        fig.tight_layout()
        from shapeparam.io.atomic import atomic_write

        with atomic_write(out / "inverse-design.png", mode="wb") as fh:
            fig.savefig(fh, dpi=120, format="png")
        plt.close(fig)
    return summary


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."), help="where to write the figure")
    args = parser.parse_args()
    for key, val in main(args.out).items():
        print(f"{key:>16}: {val}")

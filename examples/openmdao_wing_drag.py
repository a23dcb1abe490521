"""OpenMDAO: minimize a surface-based drag surrogate of a wing under thickness and volume
constraints, with ``ScipyOptimizeDriver`` (SLSQP) and exact derivatives end to end.

The wing is a straight NACA 0012 (semispan 3, chord 1) in a 6×4×3 elastic lattice.  The design
variables are twelve pilot points (vertical position, upper and lower surface, three chord and two
span stations) and the lattice's upper control layer over the tip (local design variables, the
classical FFD baseline), side by side.  The drag surrogate reads the deformed surface:

    D = A_frontal + c_f · A_wetted

(pressure drag scaling with the frontal area seen along the flow ``x``, friction with the wetted
area), computed by a small OpenMDAO component with its own exact partials.  The geometric
constraints the optimizer sees: thickness on a 3×5 chord/span grid no less than 85 % of the
baseline, and the enclosed volume no less than 95 % of it.

    python examples/openmdao_wing_drag.py [--out DIR]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import openmdao.api as om

import shapeparam as sp
from shapeparam import geomcon as gc
from shapeparam.adapters.openmdao import ShapeComp
from shapeparam.dv import DesignProblem
from shapeparam.wing.baseline import straight_wing

CF = 0.01  # friction coefficient relative to the pressure-drag one


class DragSurrogate(om.ExplicitComponent):
    """``D = A_frontal + c_f A_wetted`` of a triangulated surface, with exact partials."""

    def initialize(self) -> None:
        self.options.declare("geometry", recordable=False)

    def setup(self) -> None:
        g = self.options["geometry"]
        self._faces = np.asarray(g.faces)
        self._frontal = gc.ProjectedArea(g, (1.0, 0.0, 0.0))
        self.add_input("surface", val=g.points.copy())
        self.add_output("drag", val=0.0)
        self.declare_partials("drag", "surface")

    def _parts(self, P: np.ndarray) -> tuple[float, np.ndarray]:
        f = self._faces
        a, b, c = P[f[:, 0]], P[f[:, 1]], P[f[:, 2]]
        n = np.cross(b - a, c - a)
        area = np.linalg.norm(n, axis=1)
        nh = n / area[:, None]
        g = np.zeros_like(P)
        # d|n|/2 w.r.t. the corners: ½ n̂ × (opposite edge)
        np.add.at(g, f[:, 0], 0.5 * np.cross(c - b, nh))
        np.add.at(g, f[:, 1], 0.5 * np.cross(a - c, nh))
        np.add.at(g, f[:, 2], 0.5 * np.cross(b - a, nh))
        front = self._frontal.raw_value(P)[0]
        gfront = self._frontal.raw_jacobian(P).toarray().reshape(P.shape)
        return front + CF * 0.5 * area.sum(), gfront + CF * g

    def compute(self, inputs, outputs) -> None:
        outputs["drag"] = self._parts(np.asarray(inputs["surface"]))[0]

    def compute_partials(self, inputs, partials) -> None:
        partials["drag", "surface"] = self._parts(np.asarray(inputs["surface"]))[1].reshape(1, -1)


def build() -> tuple[DesignProblem, sp.Geometry]:
    """The wing's design problem (pilot points + local control points, two constraints)."""
    wing = straight_wing("0012", semispan=3.0, n_span=13, n_chord=48)
    model = sp.ShapeModel(wing, sp.Lattice.around(wing, shape=(6, 4, 3)), energy="elastic")
    problem_vars = []
    for y in (1.0, 2.5):
        for xc in (0.2, 0.45, 0.7):
            for side, z in (("up", 0.06), ("lo", -0.06)):
                name = f"{side}-{xc:.2f}-{y:.1f}"
                model.add(sp.PilotPoint(wing.nearest((xc, y, z)), components="z"), name=name)
                problem_vars.append(name)
    problem = DesignProblem(model)
    for name in problem_vars:
        problem.add_parameter_dv(name, lower=-0.1, upper=0.1, scale=10.0)
    problem.add_local_dv(
        "tip-top", ranges=[None, (3, 4), (2, 3)], axis="z", lower=-0.05, upper=0.05, scale=10.0
    )
    le, te = [[0.05, 0.2, 0.0], [0.05, 2.8, 0.0]], [[0.8, 0.2, 0.0], [0.8, 2.8, 0.0]]
    problem.add_constraint("thickness", gc.Thickness(wing, le, te, n_chord=3, n_span=5), lower=0.85)
    problem.add_constraint("volume", gc.EnclosedVolume(wing), lower=0.95)
    return problem, wing


def main(out: Path | None = None, maxiter: int = 60) -> dict[str, float]:
    """Run the optimization; returns a summary (writes ``wing-drag.png`` to ``out``)."""
    problem, wing = build()
    prob = om.Problem(reports=False)
    prob.model.add_subsystem(
        "geometry", ShapeComp(problem=problem, point_sets=["surface"]), promotes=["*"]
    )
    prob.model.add_subsystem("drag", DragSurrogate(geometry=wing), promotes=["*"])
    prob.model.add_objective("drag", ref=0.1)
    prob.driver = om.ScipyOptimizeDriver(optimizer="SLSQP", maxiter=maxiter, tol=1e-9, disp=False)
    prob.setup()
    prob.run_model()
    d0 = float(prob.get_val("drag")[0])
    failed = prob.run_driver()
    success = not (failed.success is False if hasattr(failed, "success") else bool(failed))
    summary = {
        "success": success,
        "drag_start": d0,
        "drag_end": float(prob.get_val("drag")[0]),
        "thickness_min": float(prob.get_val("thickness").min()),
        "volume": float(prob.get_val("volume")[0]),
    }
    if out is not None:
        _figure(out, wing, np.asarray(prob.get_val("surface")), summary)
    return summary


def _figure(out: Path, wing: sp.Geometry, P: np.ndarray, summary: dict[str, float]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shapeparam.io.atomic import atomic_write

    out.mkdir(parents=True, exist_ok=True)
    n_chord = int(wing.metadata["n_chord"])
    fig, axes = plt.subplots(1, 2, figsize=(10, 2.6))
    for ax, k, label in ((axes[0], 4, "y = 1.0"), (axes[1], 10, "y = 2.5")):
        loop = np.arange(k * n_chord, (k + 1) * n_chord)
        loop = np.append(loop, loop[0])
        ax.plot(wing.points[loop, 0], wing.points[loop, 2], color="0.6", label="baseline")
        ax.plot(P[loop, 0], P[loop, 2], color="C3", label="optimized")
        ax.set_aspect(2.0)
        ax.set_title(f"section at {label} (z exaggerated 2×)", fontsize=9)
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle(
        f"drag surrogate {summary['drag_start']:.4f} → {summary['drag_end']:.4f}; "
        f"min thickness ratio {summary['thickness_min']:.3f}, "
        f"volume ratio {summary['volume']:.3f}",
        fontsize=10,
    )
    fig.tight_layout()
    with atomic_write(out / "wing-drag.png", mode="wb") as fh:
        fig.savefig(fh, dpi=110, format="png")
    plt.close(fig)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."), help="where to write the figure")
    args = parser.parse_args()
    for key, val in main(args.out).items():
        print(f"{key:>14}: {val}")

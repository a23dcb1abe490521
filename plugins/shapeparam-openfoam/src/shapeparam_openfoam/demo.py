"""``shapeparam demo openfoam-naca0012``: the tutorial NACA 0012, optimized with shapeparam.

Pilot points on the upper and lower surface are the design variables; the leading and trailing
edges are pinned and the enclosed area (the 2D volume) is held exactly by the
parameterization.  SLSQP runs on OpenFOAM's adjoint gradients chained through the shape model;
the variant ``lift`` maximizes the lift (the tutorial's objective and constraint), ``drag``
minimizes the drag at a lift no lower than the baseline's.  ``--quick`` uses a small O-grid and
short solves (a few minutes); the full run uses the tutorial's 37,800-cell mesh.  With
``--reference`` the tutorial's own optimization (volumetric B-splines, constraint projection)
runs on the same mesh, and the report puts the two side by side.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

__all__ = ["openfoam_naca0012"]


@click.command("openfoam-naca0012")
@click.option(
    "--out",
    "-o",
    type=click.Path(file_okay=False, path_type=Path),
    default="openfoam-naca0012",
    show_default=True,
    help="Output folder (runs, report, figures); an interrupted run resumes from it.",
)
@click.option(
    "--variant",
    type=click.Choice(["lift", "drag"]),
    default="lift",
    show_default=True,
    help="lift: maximize lift at fixed area; drag: minimize drag at lift >= baseline.",
)
@click.option("--quick", is_flag=True, help="Small O-grid, short solves: a few minutes.")
@click.option(
    "--iterations",
    type=click.IntRange(min=10),
    default=None,
    help="SIMPLE iterations per primal/adjoint solve (default 3000, --quick 1500).",
)
@click.option(
    "--maxiter",
    type=click.IntRange(min=1),
    default=None,
    help="SLSQP iterations (default 8, --quick 4).",
)
@click.option(
    "--bound",
    type=click.FloatRange(min=1e-4, max=0.05),
    default=0.005,
    show_default=True,
    help="Largest pilot-point offset from the baseline (chord units); the tutorial moves its "
    "control points by at most 5e-3 per cycle.",
)
@click.option(
    "--nprocs",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="MPI processes per flow run (decomposePar + mpirun).",
)
@click.option(
    "--reference/--no-reference",
    default=True,
    show_default=True,
    help="Also run the tutorial's own optimization on the same mesh.",
)
def openfoam_naca0012(
    out: Path,
    variant: str,
    quick: bool,
    iterations: int | None,
    maxiter: int | None,
    bound: float,
    nprocs: int,
    reference: bool,
) -> None:
    """OpenFOAM adjoint optimization of the tutorial NACA 0012 (lift under a volume constraint)."""
    from rich.console import Console

    from shapeparam.flow import FlowSolverUnavailableError

    from .chain import AirfoilMeshParameterization
    from .mesh import write_ogrid_case_mesh
    from .naca import WALLS, naca_solver
    from .optimize import AdjointProblem, run_slsqp
    from .solver import OpenFOAMSolver

    console = Console(stderr=True)
    reason = OpenFOAMSolver.unavailable_reason()
    if reason is not None:
        raise FlowSolverUnavailableError(reason)
    out.mkdir(parents=True, exist_ok=True)
    iterations = iterations or (1500 if quick else 3000)
    maxiter = maxiter or (4 if quick else 8)
    if quick:
        mesh_case = out / "mesh"
        if not (mesh_case / "constant" / "polyMesh").is_dir():
            write_ogrid_case_mesh(mesh_case, n_around=64, n_radial=24)
        mesh_dir = mesh_case
    else:
        mesh_dir = None
    names = ["lift"] if variant == "lift" else ["lift", "drag"]
    solver = naca_solver(
        mesh_dir,
        objectives=names,
        primal_iterations=iterations,
        adjoint_iterations=iterations,
        tolerance=1e-7,
        adjoint_tolerance=1e-6,
    )
    par = AirfoilMeshParameterization(solver.baseline_mesh, list(WALLS))

    def progress(ev):
        vals = ", ".join(f"{k} {v:.5g}" for k, v in ev.values.items())
        console.print(f"  run {ev.run_dir.name}: {vals} ({ev.wall_time:.0f} s)")

    console.print(
        f"[bold]shapeparam + OpenFOAM[/]: NACA 0012, variant {variant}, "
        f"{solver.baseline_mesh.n_cells} cells, {par.n_design} design variables"
    )
    problem = AdjointProblem(solver, par, out / f"runs-{variant}", nprocs=nprocs, progress=progress)
    opt = run_slsqp(problem, variant, bound=bound, maxiter=maxiter)
    ref = None
    if reference and variant == "lift":
        from .reference import run_tutorial

        console.print("running the tutorial's own optimization on the same mesh ...")
        src = solver.mesh_dir
        ref = run_tutorial(out / "tutorial", src, cycles=maxiter + 1, iterations=iterations)
    from .report import write_report

    summary = write_report(out, opt, problem, ref)
    console.print(summary["table"])
    click.echo(
        json.dumps({k: v for k, v in summary.items() if k != "table"}, indent=2, default=float)
    )

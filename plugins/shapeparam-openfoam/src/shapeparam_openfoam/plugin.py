"""shapeparam plugin hooks: the ``openfoam`` flow solver and ``shapeparam demo openfoam-naca0012``.

Both are registered by import path, so listing them imports nothing.
"""

from __future__ import annotations

from shapeparam.hookspecs import hookimpl


@hookimpl
def shapeparam_register_flow_solvers(registry) -> None:
    """Register ``"openfoam"`` (adjointOptimisationFoam with surface sensitivities)."""
    registry.add_flow_solver(
        "openfoam",
        "shapeparam_openfoam.solver:OpenFOAMSolver",
        description="OpenFOAM adjointOptimisationFoam: forces and adjoint surface sensitivities",
    )


@hookimpl
def shapeparam_register_commands(registry) -> None:
    """Register the ``openfoam-naca0012`` demonstration."""
    registry.add_command(
        "openfoam-naca0012",
        "shapeparam_openfoam.demo:openfoam_naca0012",
        help="OpenFOAM adjoint optimization of the tutorial NACA 0012 (lift under a volume "
        "constraint; drag at fixed lift).",
        group="demo",
    )

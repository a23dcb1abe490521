"""shapeparam plugin hooks of the aerodynamics distribution.

Registered through ``[project.entry-points.shapeparam] aero = "shapeparam_aero.plugin"``.
Everything is given by import path, so listing the registry or ``shapeparam --help`` imports
neither the solver nor pytsfoil.
"""

from __future__ import annotations

from shapeparam.hookspecs import hookimpl


@hookimpl
def shapeparam_register_flow_solvers(registry) -> None:
    """Register TSFOIL (transonic small-disturbance airfoil analysis) as ``"tsfoil"``."""
    registry.add_flow_solver(
        "tsfoil",
        "shapeparam_aero.tsfoil:TsfoilSolver",
        description="TSFOIL transonic small-disturbance airfoil analysis (pytsfoil)",
    )


@hookimpl
def shapeparam_register_commands(registry) -> None:
    """Add ``shapeparam demo airfoil-opt`` (paper §5.B)."""
    registry.add_command(
        "airfoil-opt",
        "shapeparam_aero.demo:airfoil_opt",
        help="Paper §5.B: two-phase airfoil optimization on TSFOIL.",
        group="demo",
    )

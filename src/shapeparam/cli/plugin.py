"""Built-in plugin: the ``shapeparam`` commands and demonstrations.

Registered through the same ``shapeparam_register_commands`` hook as any outside plugin (it is
listed in :data:`shapeparam.registry.DEFAULT_PLUGINS`).  Each command is given by import path and
imported only when it runs or shows its own help.
"""

from __future__ import annotations

from ..hookspecs import hookimpl

#: name -> (import path of a click command, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "backends": (
        "shapeparam.cli.backends:backends",
        "List deformers, energies, parameters, flow solvers and commands.",
    ),
    "plugins": ("shapeparam.cli.plugins:plugins", "List installed plugins and what each added."),
    "inspect": ("shapeparam.cli.workflow:inspect", "Describe a geometry file."),
    "deform": (
        "shapeparam.cli.workflow:deform",
        "Solve a parameterization file and write the result.",
    ),
    "sensitivities": ("shapeparam.cli.workflow:sensitivities", "Write exact sensitivity fields."),
    "plot": ("shapeparam.cli.workflow:plot", "Picture of a parameterization."),
    "bench": ("shapeparam.cli.bench:bench", "Compare the installed backends on the same problems."),
    "batch": (
        "shapeparam.cli.batch:batch",
        "Evaluate many designs of a case (process pool or Dask).",
    ),
}

#: ``shapeparam demo NAME``: name -> (import path, one-line help)
DEMOS: dict[str, tuple[str, str]] = {
    "airfoil": (
        "shapeparam.demos.airfoil:airfoil",
        "Paper Fig. 3-7: energies and lattice resolution.",
    ),
    "wingtip": ("shapeparam.demos.wingtip:wingtip", "Paper Fig. 9-12: parametric wingtips."),
    "wing-parameters": (
        "shapeparam.demos.wing_parameters:wing_parameters",
        "Paper Fig. 8: twist, sweep, dihedral, taper and span from rigid sections.",
    ),
    "nonlinear": (
        "shapeparam.demos.nonlinear:nonlinear",
        "Volume, area, angle and straightness held exactly.",
    ),
    "nested-lattice": (
        "shapeparam.demos.nested_lattice:nested",
        "Paper Fig. 1b: a coarse global lattice and a fine local one at the leading edge.",
    ),
    "cad": (
        "shapeparam.demos.cad:cad",
        "Paper §7 / Fig. 17: a CAD wing deformed and written back to STEP (needs [cad]).",
    ),
}


@hookimpl
def shapeparam_register_commands(registry) -> None:
    """Register the built-in commands and demonstrations."""
    for name, (target, help_) in COMMANDS.items():
        registry.add_command(name, target, help=help_)
    for name, (target, help_) in DEMOS.items():
        registry.add_command(name, target, help=help_, group="demo")

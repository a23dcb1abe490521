"""The NACA 0012 problem of OpenFOAM's adjoint tutorials, as shapeparam sets it up.

The tutorial (``sensitivityMaps/naca0012/laminar/lift`` and
``shapeOptimisation/naca0012/lift/opt/constraintProjection``): laminar flow (``nu = 6e-3``,
``|U| = 6``, 2 degrees incidence, ``Re = 1000``) past a unit-chord NACA 0012; the objective
``lift`` is the force along ``(sin 2°, -cos 2°)`` — *minus* the lift, so that minimizing it
maximizes the lift — with the tutorial's ``rhoInf = 1.225, UInf = 1, Aref = 2``; numerically
it is the kinematic force per unit span along that direction, ``lift = -18 Cl`` (``Cl`` from the
``forceCoeffs`` function object with ``|U| = 6`` and unit chord and span, as measured).
``drag`` is the same along the flow (``drag = 18 Cd``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shapeparam.errors import InputError

from .env import tutorials_dir
from .solver import OpenFOAMSolver

__all__ = ["AOA_DEG", "WALLS", "forces", "naca_objectives", "naca_solver", "tutorial_case"]

AOA_DEG = 2.0
WALLS = ("pressure", "suction")
_ADJ = Path("incompressible") / "adjointOptimisationFoam"


def tutorial_case(*parts: str) -> Path:
    """A directory of the installed adjointOptimisationFoam tutorials.

    Raises
    ------
    InputError
        The tutorials (Debian package ``openfoam-examples``) are not installed.
    """
    root = tutorials_dir()
    if root is None:
        raise InputError(
            "OpenFOAM's tutorials are not installed (Debian/Ubuntu: apt-get install "
            "openfoam-examples); they provide the NACA 0012 case and mesh"
        )
    path = root / _ADJ / Path(*parts)
    if not path.is_dir():
        raise InputError(f"the tutorial directory {path} is missing")
    return path


def naca_objectives() -> dict[str, dict]:
    """The tutorial's ``lift`` objective and the matching ``drag``."""
    a = np.radians(AOA_DEG)
    common = {"type": "force", "patches": list(WALLS), "Aref": 2.0, "rhoInf": 1.225, "UInf": 1}
    return {
        "lift": {**common, "direction": [float(np.sin(a)), float(-np.cos(a)), 0]},
        "drag": {**common, "direction": [float(np.cos(a)), float(np.sin(a)), 0]},
    }


def forces() -> dict:
    """forceCoeffs settings: lift and drag directions, ``|U| = 6``, unit chord and span."""
    a = np.radians(AOA_DEG)
    return {
        "lift_dir": (float(-np.sin(a)), float(np.cos(a)), 0.0),
        "drag_dir": (float(np.cos(a)), float(np.sin(a)), 0.0),
        "mag_u": 6.0,
    }


def naca_solver(
    mesh: Path | None = None, *, objectives=("lift", "drag"), **kwargs
) -> OpenFOAMSolver:
    """The solver on the tutorial's lift case.

    Parameters
    ----------
    mesh : Path, optional
        A case or polyMesh directory (default the tutorial's 37,800-cell mesh).
    objectives : sequence of {"lift", "drag"}
        Which objectives get an adjoint solve.
    **kwargs
        Passed to :class:`OpenFOAMSolver` (iterations, tolerance, timeout).
    """
    template = tutorial_case("sensitivityMaps", "naca0012", "laminar", "lift")
    if mesh is None:
        mesh = tutorial_case("resources", "meshes", "naca0012")
    known = naca_objectives()
    bad = [o for o in objectives if o not in known]
    if bad:
        raise InputError(f"unknown objective(s) {bad}; choose from {sorted(known)}")
    return OpenFOAMSolver(
        template,
        mesh=mesh,
        objectives={o: known[o] for o in objectives},
        wall_patches=list(WALLS),
        forces=forces(),
        **kwargs,
    )

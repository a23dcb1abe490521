"""OpenFOAM dictionaries written for a run: optimisationDict, the forces function object.

Only what shapeparam controls is generated: which objectives get an adjoint, the iteration
budgets and residual targets, and the sensitivity type (``surfacePoints`` on the wall
patches).  Boundary conditions, schemes and solvers come from the template case unchanged.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = [
    "adjoint_solver_name",
    "decompose_par_dict",
    "forces_function",
    "format_value",
    "optimisation_dict",
    "with_function",
]

_HEADER = """/*--------------------------------*- C++ -*----------------------------------*\\
  written by shapeparam-openfoam
\\*---------------------------------------------------------------------------*/
FoamFile
{{
    version     2.0;
    format      ascii;
    class       dictionary;
    location    "system";
    object      {obj};
}}

"""


def format_value(v: Any) -> str:
    """An OpenFOAM entry value: numbers, words, ``(a b c)`` lists."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "(" + " ".join(format_value(x) for x in v) + ")"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def adjoint_solver_name(objective: str) -> str:
    """The adjoint solver of an objective (its fields and output files carry this name)."""
    return f"{objective}Adj"


def _entries(d: Mapping[str, Any], indent: str) -> str:
    return "".join(f"{indent}{k:<15} {format_value(v)};\n" for k, v in d.items())


def optimisation_dict(
    objectives: Mapping[str, Mapping[str, Any]],
    *,
    wall_patches: Sequence[str],
    primal_iterations: int,
    adjoint_iterations: int,
    primal_tolerance: float = 1e-7,
    adjoint_tolerance: float = 1e-7,
    sensitivity: Mapping[str, Any] | None = None,
    atc: Mapping[str, Any] | None = None,
) -> str:
    """``system/optimisationDict`` for one primal solve and one adjoint solve per objective.

    The sensitivities are ``surfacePoints`` with ``includeSurfaceArea true``: OpenFOAM's
    default divides each point's derivative by the wall area around the point (a density);
    with the area included ``pointSensNormal`` is ``dJ/dx_p · n_p`` itself.  With
    ``writeAllSurfaceFiles true`` (the default here) OpenFOAM also writes the whole vector
    ``pointSensVec`` = ``dJ/dx_p``, tangential part included.

    Parameters
    ----------
    objectives : dict of str to dict
        Objective name → its OpenFOAM entries (``type force; direction (..); patches (..);
        Aref ..; rhoInf ..; UInf ..``).
    wall_patches : sequence of str
        Patches whose point sensitivities are written (``surfacePoints``).
    primal_iterations, adjoint_iterations : int
        SIMPLE iteration budgets (each stops early at its residual target).
    primal_tolerance, adjoint_tolerance : float
        Residual targets.
    sensitivity : dict, optional
        Entries added to (or overriding) the ``sensitivities`` dictionary, e.g.
        ``{"includeMeshMovement": False}`` for the plain surface-integral (SI) form instead of
        the default E-SI, whose adjoint grid-displacement equation accounts for the motion of
        the volume mesh.
    atc : dict, optional
        Entries of each adjoint solver's ``ATCModel`` dictionary (default ``ATCModel
        standard``), e.g. ``{"extraConvection": 1}``: extra implicit convection, subtracted
        explicitly, which steadies the iterations without changing the converged adjoint.
    """
    sens = {"includeSurfaceArea": True, "writeAllSurfaceFiles": True, **dict(sensitivity or {})}
    atc_entries = {"ATCModel": "standard", **dict(atc or {})}
    solvers = []
    for name, spec in objectives.items():
        entries = {"weight": 1.0, **spec}
        solvers.append(f"""            {adjoint_solver_name(name)}
            {{
                active                 true;
                type                   incompressible;
                solver                 adjointSimple;
                useSolverNameForFields true;
                objectives
                {{
                    type            incompressible;
                    objectiveNames
                    {{
                        {name}
                        {{
{_entries(entries, " " * 28)}                        }}
                    }}
                }}
                ATCModel
                {{
{_entries(atc_entries, " " * 20)}                }}
                solutionControls
                {{
                    nIters {int(adjoint_iterations)};
                    residualControl
                    {{
                        "pa.*"       {adjoint_tolerance!r};
                        "Ua.*"       {adjoint_tolerance!r};
                    }}
                }}
            }}
""")
    patches = format_value(list(wall_patches))
    return (
        _HEADER.format(obj="optimisationDict")
        + f"""optimisationManager    singleRun;

primalSolvers
{{
    op1
    {{
        active                 true;
        type                   incompressible;
        solver                 simple;
        solutionControls
        {{
            nIters {int(primal_iterations)};
            residualControl
            {{
                "p.*"       {primal_tolerance!r};
                "U.*"       {primal_tolerance!r};
            }}
        }}
    }}
}}

adjointManagers
{{
    am1
    {{
        primalSolver             op1;
        adjointSolvers
        {{
{"".join(solvers)}        }}
    }}
}}

optimisation
{{
    sensitivities
    {{
        type            surfacePoints;
        patches         {patches};
        // includeSurfaceArea: the derivative for each point (not divided by its share of
        // the wall area); writeAllSurfaceFiles: pointSensVec, the whole vector, too
{_entries(sens, " " * 8)}    }}
}}
"""
    )


def forces_function(
    patches: Sequence[str],
    *,
    lift_dir,
    drag_dir,
    mag_u: float,
    l_ref: float = 1.0,
    a_ref: float = 1.0,
    cofr=(0.25, 0.0, 0.0),
) -> str:
    """A ``forceCoeffs`` function object (incompressible: ``rho rhoInf; rhoInf 1``)."""
    return f"""    shapeparamForces
    {{
        type            forceCoeffs;
        libs            ("libforces.so");
        writeControl    timeStep;
        writeInterval   1;
        patches         {format_value(list(patches))};
        rho             rhoInf;
        rhoInf          1;
        liftDir         {format_value(list(lift_dir))};
        dragDir         {format_value(list(drag_dir))};
        CofR            {format_value(list(cofr))};
        pitchAxis       (0 0 1);
        magUInf         {mag_u!r};
        lRef            {l_ref!r};
        Aref            {a_ref!r};
    }}
"""


def with_function(control_dict: str, function: str) -> str:
    """A controlDict text with ``function`` added to its ``functions`` dictionary."""
    m = re.search(r"^functions\s*\{", control_dict, re.MULTILINE)
    if m:
        return control_dict[: m.end()] + "\n" + function + control_dict[m.end() :]
    return control_dict.rstrip() + "\n\nfunctions\n{\n" + function + "}\n"


def decompose_par_dict(n: int) -> str:
    """``system/decomposeParDict`` for ``n`` subdomains.

    ``hierarchical`` with ``n`` slabs along x (as the tutorial does): it needs no graph
    partitioner (Debian's v1912 ships scotch only as a stub).
    """
    return _HEADER.format(obj="decomposeParDict") + (
        f"numberOfSubdomains {int(n)};\n\nmethod          hierarchical;\n\n"
        f"coeffs\n{{\n    n               ({int(n)} 1 1);\n}}\n"
    )

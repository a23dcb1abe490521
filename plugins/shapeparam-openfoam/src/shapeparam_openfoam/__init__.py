"""OpenFOAM for shapeparam: a flow solver with adjoint surface sensitivities.

``OpenFOAMSolver`` (registered as ``"openfoam"``) runs OpenFOAM's ``adjointOptimisationFoam``
on a case set up from a template with a deformed mesh, reads the objectives and the wall-point
sensitivities, and returns them as ``dJ/dx`` on the wall points; :mod:`.chain` turns those
into exact design gradients through the shape model.  OpenFOAM itself is an external program
(Debian: ``apt-get install openfoam openfoam-examples``); nothing here imports it.
"""

__all__ = ["OpenFOAMSolver"]


def __getattr__(name):
    if name == "OpenFOAMSolver":
        from .solver import OpenFOAMSolver

        return OpenFOAMSolver
    raise AttributeError(name)

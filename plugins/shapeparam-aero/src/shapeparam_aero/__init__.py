"""Aerodynamics for shapeparam: TSFOIL airfoil analysis and the paper's airfoil optimization.

A plugin distribution (``shapeparam-aero``, entry point ``aero`` in the group ``shapeparam``).
It registers the flow solver ``"tsfoil"`` and the command ``shapeparam demo airfoil-opt``.

:class:`AirfoilSolver` is the airfoil layer on the general flow-solver interface
:class:`shapeparam.flow.FlowSolver` (``setup``/``run`` in a run directory, a
:class:`shapeparam.flow.FlowResult`), with the in-memory airfoil call :meth:`AirfoilSolver.analyze`
(at an angle of attack or at a lift coefficient) returning an :class:`AirfoilAnalysis` with the
pressure distribution.  :class:`TsfoilSolver` implements it on TSFOIL (``pytsfoil``, which needs
the gfortran compiler).  Importing this package does not import pytsfoil: that happens on the
first analysis, or on :meth:`TsfoilSolver.check_available`.  :func:`analyze_many` and
:class:`ParallelAnalyzer` run many analyses through :func:`shapeparam.executors.get_executor`
(a process pool, or a Dask client), each worker with its own Fortran state.

The paper's two-phase constrained airfoil optimization (§5.B) is built on them, in submodules
imported on demand: :mod:`~shapeparam_aero.parameterization` (Fig. 13/15 on the engine),
:mod:`~shapeparam_aero.objective` (Eq. 14), :mod:`~shapeparam_aero.evaluator` (flow and
finite-difference gradient in worker processes), :mod:`~shapeparam_aero.optimize` (SLSQP phases),
:mod:`~shapeparam_aero.checkpoint` (replayable checkpoints), :mod:`~shapeparam_aero.study` (both
phases end to end) and :mod:`~shapeparam_aero.report` (Table 2 analogue, figures).
"""

from __future__ import annotations

from shapeparam.flow import FlowSolverError, FlowSolverUnavailableError

from .flow import (
    AirfoilAnalysis,
    AirfoilSolver,
    airfoil_points,
    solve_for_lift,
    thin_airfoil_slope,
)
from .parallel import FlowCase, ParallelAnalyzer, analyze_many
from .tsfoil import TsfoilSolver, tsfoil_available

__all__ = [
    "AirfoilAnalysis",
    "AirfoilSolver",
    "FlowCase",
    "FlowSolverError",
    "FlowSolverUnavailableError",
    "ParallelAnalyzer",
    "TsfoilSolver",
    "airfoil_points",
    "analyze_many",
    "solve_for_lift",
    "thin_airfoil_slope",
    "tsfoil_available",
]

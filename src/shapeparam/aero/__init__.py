"""Aerodynamic analysis of airfoils (the optional ``aero`` extra).

:class:`FlowSolver` is the interface (geometry in; lift, drag and pressure out), and
:class:`TsfoilSolver` its implementation on TSFOIL (the ``pytsfoil`` package, installed with
``pip install shapeparam[aero]``; it needs the gfortran compiler).  Importing this package does
not import pytsfoil: that happens on the first analysis, or on
:meth:`TsfoilSolver.check_available`.  :func:`analyze_many` and :class:`ParallelAnalyzer` run many
analyses in worker processes, each with its own Fortran state.

The paper's two-phase constrained airfoil optimization (§5.B) is built on them, in submodules
imported on demand: :mod:`~shapeparam.aero.parameterization` (Fig. 13/15 on the engine),
:mod:`~shapeparam.aero.objective` (Eq. 14), :mod:`~shapeparam.aero.evaluator` (flow and
finite-difference gradient in worker processes), :mod:`~shapeparam.aero.optimize` (SLSQP phases),
:mod:`~shapeparam.aero.checkpoint` (replayable checkpoints), :mod:`~shapeparam.aero.study` (both
phases end to end) and :mod:`~shapeparam.aero.report` (Table 2 analogue, figures).
"""

from __future__ import annotations

from .flow import (
    FlowResult,
    FlowSolver,
    FlowSolverError,
    FlowSolverUnavailableError,
    airfoil_points,
    solve_for_lift,
    thin_airfoil_slope,
)
from .parallel import FlowCase, ParallelAnalyzer, analyze_many
from .tsfoil import TsfoilSolver, tsfoil_available

__all__ = [
    "FlowCase",
    "FlowResult",
    "FlowSolver",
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

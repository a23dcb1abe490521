"""Aerodynamic analysis of airfoils (the optional ``aero`` extra).

:class:`FlowSolver` is the interface (geometry in; lift, drag and pressure out), and
:class:`TsfoilSolver` its implementation on TSFOIL (the ``pytsfoil`` package, installed with
``pip install shapeparam[aero]``; it needs the gfortran compiler).  Importing this package does
not import pytsfoil: that happens on the first analysis, or on
:meth:`TsfoilSolver.check_available`.  :func:`analyze_many` and :class:`ParallelAnalyzer` run many
analyses in worker processes, each with its own Fortran state.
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

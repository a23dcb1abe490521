r"""The flow-solver interface shared by every flow-solver plugin.

A flow solver turns a shape into objective and constraint values and, where it has an adjoint,
into the surface sensitivities :math:`\partial J / \partial T` that
:meth:`shapeparam.ShapeModel.vjp` (or a point set's ``vjp``) turns into exact design gradients:

.. math::

    \frac{dJ}{dX} = \left(\frac{\partial T}{\partial X}\right)^{\mathsf T}
    \frac{\partial J}{\partial T}.

Every run lives in its own directory, so runs can go in parallel, be resumed, and be inspected
afterwards (logs kept).  The life of one evaluation::

    solver = registry.flow_solver("openfoam")(template="path/to/case")
    run = solver.setup(run_dir, shape)          # writes the deformed mesh/geometry and inputs
    result = solver.run(run, nprocs=2)          # runs; raises FlowSolverError on failure
    result.values["cl"], result.sensitivities["cl"]   # (n_surface, d) dJ/dT, or absent

Plugins register a subclass with ``registry.add_flow_solver(name, cls)`` in the
``shapeparam_register_flow_solvers`` hook.  The library itself knows no solver by name.

Parallel work goes through a standard :class:`concurrent.futures.Executor`
(:func:`shapeparam.executors.get_executor`): a process pool by default, a Dask client's
executor when one is given.
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from .errors import ShapeParamError

__all__ = [
    "FlowResult",
    "FlowRun",
    "FlowSolver",
    "FlowSolverError",
    "FlowSolverUnavailableError",
    "log_tail",
]


class FlowSolverError(ShapeParamError):
    """A flow run failed: crashed, diverged, or its output could not be read.

    Attributes
    ----------
    run_dir : pathlib.Path or None
        The run's directory (kept for inspection).
    log_tail : str
        The last lines of the solver's log, when there is one.
    """

    def __init__(self, message: str, *, run_dir: Path | None = None, log_tail: str = "") -> None:
        if log_tail:
            message = f"{message}\n--- last lines of the log ---\n{log_tail}"
        super().__init__(message)
        self.run_dir = run_dir
        self.log_tail = log_tail


class FlowSolverUnavailableError(FlowSolverError, ImportError):
    """The flow solver's executable or optional dependency is not installed or not usable."""


def log_tail(path: str | Path, lines: int = 20) -> str:
    """The last ``lines`` lines of a text log, or ``""`` if it does not exist.

    Parameters
    ----------
    path : str or Path
        Log file.
    lines : int
        How many lines to keep.

    Returns
    -------
    str
    """
    p = Path(path)
    if not p.is_file():
        return ""
    text = p.read_text(errors="replace").splitlines()
    return "\n".join(text[-lines:])


@dataclass(frozen=True)
class FlowRun:
    """A prepared run: its directory and what the solver needs to run it.

    Attributes
    ----------
    run_dir : pathlib.Path
        The run's own directory; everything the run writes goes there.
    solver : str
        The registered name of the solver that prepared it.
    spec : dict
        Solver-specific, JSON-serializable description of the run (conditions, patches, ...),
        written to ``run_dir / "run.json"`` so a run can be resumed or audited.
    """

    run_dir: Path
    solver: str
    spec: Mapping[str, Any] = field(default_factory=dict)

    def write_spec(self) -> Path:
        """Write :attr:`spec` to ``run.json`` in the run directory; returns the path."""
        path = Path(self.run_dir) / "run.json"
        payload = {"solver": self.solver, "spec": dict(self.spec)}
        path.write_text(json.dumps(payload, indent=2, default=str))
        return path


@dataclass(frozen=True, eq=False)
class FlowResult:
    """The outcome of one flow run.

    Attributes
    ----------
    values : dict of str to float
        Objective and constraint values by name (``"cd"``, ``"cl"``, ``"cm"``, ...).
    sensitivities : dict of str to (n, d) float
        Surface sensitivities ``dJ/dT`` by function name, on the surface points the run was set
        up with (in their order); empty when the solver has no adjoint or none was asked for.
    converged : bool
        Whether the solver met its convergence criterion.
    run_dir : pathlib.Path or None
        Where the run lives (logs, fields).
    info : dict
        Solver-specific extras (iterations, residual history, wall time, log paths, ...).
    """

    values: Mapping[str, float]
    sensitivities: Mapping[str, NDArray] = field(default_factory=dict)
    converged: bool = True
    run_dir: Path | None = None
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        values = {str(k): float(v) for k, v in dict(self.values).items()}
        bad = [k for k, v in values.items() if not np.isfinite(v)]
        if bad:
            raise FlowSolverError(
                f"flow run in {self.run_dir} returned non-finite values for {', '.join(bad)}",
                run_dir=self.run_dir,
            )
        sens = {}
        for k, v in dict(self.sensitivities).items():
            arr = np.array(v, dtype=np.float64, copy=True)
            if not np.all(np.isfinite(arr)):
                raise FlowSolverError(
                    f"flow run in {self.run_dir} returned non-finite sensitivities of {k!r}",
                    run_dir=self.run_dir,
                )
            arr.setflags(write=False)
            sens[str(k)] = arr
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "sensitivities", sens)
        object.__setattr__(self, "converged", bool(self.converged))
        object.__setattr__(self, "info", dict(self.info))


class FlowSolver(ABC):
    """A flow solver: set up a run in its own directory, run it, read its results.

    Class attributes declare what the solver can do, so that callers (and the contract kit)
    need not guess:

    Attributes
    ----------
    name : str
        The name it is registered under.
    dimensions : tuple of int
        Spatial dimensions of the shapes it takes (``(2,)`` for an airfoil code).
    has_adjoint : bool
        Whether :meth:`run` can return surface sensitivities.
    parallel : bool
        Whether :meth:`run` honours ``nprocs > 1`` (MPI).
    """

    name: ClassVar[str] = ""
    dimensions: ClassVar[tuple[int, ...]] = (2, 3)
    has_adjoint: ClassVar[bool] = False
    parallel: ClassVar[bool] = False

    @classmethod
    def unavailable_reason(cls) -> str | None:
        """Why the solver cannot run here (missing executable, ...), or ``None`` if it can."""
        return None

    @abstractmethod
    def setup(self, run_dir: str | Path, shape: Any, **conditions: Any) -> FlowRun:
        """Prepare a run in ``run_dir`` (created if missing) for ``shape``.

        Parameters
        ----------
        run_dir : str or Path
            The run's own directory.
        shape : Geometry, (n, d) array or mesh
            What to analyse; each solver documents what it takes.
        **conditions
            Flow conditions and options (Mach, Reynolds, angle of attack, which adjoints).

        Returns
        -------
        FlowRun
        """

    @abstractmethod
    def run(self, run: FlowRun, *, nprocs: int = 1) -> FlowResult:
        """Run a prepared run and read its results.

        Raises
        ------
        FlowSolverError
            The run crashed, diverged or left unreadable output; the message carries the tail
            of the log and the run directory is kept.
        """

    def evaluate(
        self, run_dir: str | Path, shape: Any, *, nprocs: int = 1, **conditions: Any
    ) -> FlowResult:
        """:meth:`setup` then :meth:`run`, in one call."""
        return self.run(self.setup(run_dir, shape, **conditions), nprocs=nprocs)

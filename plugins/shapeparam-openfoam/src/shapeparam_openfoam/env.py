"""Finding OpenFOAM and running its programs with the environment they need.

Debian's ``openfoam`` package puts the executables in ``/usr/bin`` but they still need
``WM_PROJECT_DIR`` to find their ``etc/controlDict`` (otherwise: "Could not find mandatory etc
entry 'controlDict'").  :func:`foam_environment` supplies it — from the environment if set,
else from the first installation found — so users need not source a bashrc.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from shapeparam.flow import FlowSolverError, FlowSolverUnavailableError, log_tail

__all__ = [
    "PROGRAMS",
    "find_project_dir",
    "foam_environment",
    "missing_programs",
    "run_program",
    "tutorials_dir",
]

#: the programs a run may need
PROGRAMS = ("adjointOptimisationFoam", "decomposePar", "reconstructPar", "mpirun")
_PROJECT_DIRS = ("/usr/share/openfoam", "/usr/lib/openfoam/openfoam", "/opt/openfoam")
_TUTORIALS = (
    "/usr/share/doc/openfoam-examples/examples",
    "/usr/share/openfoam/tutorials",
)


def find_project_dir() -> Path | None:
    """The OpenFOAM project directory (holding ``etc/controlDict``), or ``None``."""
    env = os.environ.get("WM_PROJECT_DIR")
    cands = ([env] if env else []) + list(_PROJECT_DIRS)
    for c in cands:
        if c and (Path(c) / "etc" / "controlDict").is_file():
            return Path(c)
    return None


def tutorials_dir() -> Path | None:
    """The directory of OpenFOAM's tutorials (``openfoam-examples``), or ``None``."""
    env = os.environ.get("FOAM_TUTORIALS")
    for c in ([env] if env else []) + list(_TUTORIALS):
        if c and (Path(c) / "incompressible" / "adjointOptimisationFoam").is_dir():
            return Path(c)
    return None


def missing_programs(programs=("adjointOptimisationFoam",)) -> list[str]:
    """Which of ``programs`` are not on ``PATH``."""
    return [p for p in programs if shutil.which(p) is None]


def foam_environment() -> dict[str, str]:
    """The process environment with ``WM_PROJECT_DIR`` set and MPI allowed to run as root.

    Raises
    ------
    FlowSolverUnavailableError
        No OpenFOAM installation was found.
    """
    project = find_project_dir()
    if project is None:
        raise FlowSolverUnavailableError(
            "OpenFOAM is not installed (no etc/controlDict under $WM_PROJECT_DIR or "
            f"{', '.join(_PROJECT_DIRS)}); on Debian/Ubuntu: apt-get install openfoam "
            "openfoam-examples"
        )
    env = dict(os.environ)
    env["WM_PROJECT_DIR"] = str(project)
    env.setdefault("FOAM_SIGFPE", "1")
    # Open MPI refuses root unless told; containers often run as root
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    env.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")
    return env


def run_program(args: list[str], case: Path, log: Path, *, timeout: float | None = None) -> None:
    """Run an OpenFOAM program in ``case``, its output to ``log``.

    Raises
    ------
    FlowSolverUnavailableError
        The program is not installed.
    FlowSolverError
        It exited with an error or printed a FOAM FATAL ERROR; the message carries the log tail.
    """
    exe = args[0]
    if shutil.which(exe) is None:
        raise FlowSolverUnavailableError(
            f"{exe} is not installed or not on PATH; on Debian/Ubuntu: apt-get install openfoam"
        )
    env = foam_environment()
    with open(log, "w") as fh:
        try:
            proc = subprocess.run(
                args,
                cwd=case,
                stdout=fh,
                stderr=subprocess.STDOUT,
                env=env,
                timeout=timeout,
                check=False,
            )
        except subprocess.TimeoutExpired:
            raise FlowSolverError(
                f"{' '.join(args)} timed out after {timeout} s in {case}",
                run_dir=case,
                log_tail=log_tail(log),
            ) from None
    text = log.read_text(errors="replace")
    if proc.returncode != 0 or "FOAM FATAL" in text:
        raise FlowSolverError(
            f"{' '.join(args)} failed (exit code {proc.returncode}) in {case}",
            run_dir=case,
            log_tail=log_tail(log, 25),
        )

"""The tutorial's own optimization, run on the same mesh for a side-by-side comparison.

``shapeOptimisation/naca0012/lift/opt/constraintProjection`` maximizes the lift under a volume
constraint with OpenFOAM's volumetric B-splines and its constraint-projection update, one
optimisation cycle per time step.  :func:`run_tutorial` copies it, puts the chosen mesh in,
limits the cycles and the iterations per solve, runs it, and reads the objective and the
constraint per cycle from the log.
"""

from __future__ import annotations

import gzip
import re
import shutil
import time
from pathlib import Path

from .env import run_program
from .naca import tutorial_case

__all__ = ["run_tutorial"]


def _text(path: Path) -> str:
    gz = path.with_name(path.name + ".gz")
    if gz.is_file():
        return gzip.decompress(gz.read_bytes()).decode()
    return path.read_text()


def run_tutorial(case: Path, mesh_dir: Path, *, cycles: int, iterations: int) -> dict:
    """Run the tutorial optimization (``cycles`` cycles, ``iterations`` per solve) in ``case``.

    Returns
    -------
    dict
        ``lift`` (objective after each primal solve, one per cycle), ``vol`` (the volume
        constraint's value per cycle), ``flow_solves``, ``adjoint_solves``, ``wall_time``,
        ``wall_xy`` the final wall loop ``(k, 2)`` when the tutorial wrote its meshes.
    """
    case = Path(case)
    log = case / "log.adjointOptimisationFoam"
    if not log.is_file() or "End" not in log.read_text(errors="replace"):
        if case.exists():
            shutil.rmtree(case)
        src = tutorial_case("shapeOptimisation", "naca0012", "lift", "opt", "constraintProjection")
        shutil.copytree(src, case)
        shutil.copytree(mesh_dir, case / "constant" / "polyMesh")
        opt = case / "system" / "optimisationDict"
        text = re.sub(r"nIters \d+;", f"nIters {int(iterations)};", _text(opt))
        for f in (opt, opt.with_name(opt.name + ".gz")):
            f.unlink(missing_ok=True)
        opt.write_text(text)
        ctrl = case / "system" / "controlDict"
        ctext = re.sub(
            r"^endTime\s+\S+;", f"endTime         {int(cycles)};", _text(ctrl), flags=re.MULTILINE
        )
        for f in (ctrl, ctrl.with_name(ctrl.name + ".gz")):
            f.unlink(missing_ok=True)
        ctrl.write_text(ctext)
        t0 = time.perf_counter()
        run_program(["adjointOptimisationFoam"], case, log)
        (case / "wall_time").write_text(f"{time.perf_counter() - t0}\n")
    text = log.read_text(errors="replace")
    # per cycle: the primal's last "lift : v" before the adjoint solves start
    lift, vol = [], []
    for m in re.finditer(
        r"p1 solution (?:converged in \d+ iterations|reached max\. number of iterations \d+)", text
    ):
        head = text[: m.start()]
        hits = re.findall(r"\blift : ([-+0-9.eE]+)", head)
        vhits = re.findall(r"\bvol : ([-+0-9.eE]+)", head)
        if hits:
            lift.append(float(hits[-1]))
        vol.append(float(vhits[-1]) if vhits else 0.0)
    final = _final_wall(case)
    wall = (
        float((case / "wall_time").read_text()) if (case / "wall_time").is_file() else float("nan")
    )
    return {
        "lift": lift,
        "vol": vol,
        "flow_solves": len(lift),
        "adjoint_solves": 2 * len(lift),
        "wall_time": wall,
        "iterations": iterations,
        "cycles": cycles,
        "wall_xy": final,
    }


def _final_wall(case: Path):
    """The wall loop of the last mesh the tutorial wrote (``writeEachMesh``), or ``None``."""
    from shapeparam.io.foam import read_foam_file, read_polymesh

    from .chain import wall_loop
    from .naca import WALLS

    times = sorted(
        (float(d.name), d)
        for d in case.iterdir()
        if d.is_dir()
        and re.fullmatch(r"[0-9.]+", d.name)
        and float(d.name) > 0
        and any((d / "polyMesh").glob("points*"))
    )
    if not times:
        return None
    base = read_polymesh(case)
    _, pts = read_foam_file(next((times[-1][1] / "polyMesh").glob("points*")))
    return pts[wall_loop(base, WALLS), :2]

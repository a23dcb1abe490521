"""Reading what an adjointOptimisationFoam run wrote.

* objective values: ``optimisation/objective/0/<objective><adjoint solver>`` (iteration, value);
* force coefficients: the ``forceCoeffs`` function object's
  ``postProcessing/shapeparamForces/0/coefficient.dat`` (``forceCoeffs.dat`` in older versions);
* point sensitivities: the ``pointScalarField`` ``pointSensNormal<adjoint solver>…`` in the
  last time directory — with ``includeSurfaceArea true`` (see :mod:`.dicts`) the derivative
  :math:`s_p = \\partial J / \\partial x_p \\cdot n_p` for a normal displacement of each wall
  point — turned into vectors ``dJ/dx_p = s_p n_p`` with the wall's unit point normals.  The
  whole vector ``pointSensVec…`` (written with ``writeAllSurfaceFiles true``) can be read with
  :func:`read_point_vector`; its tangential part is not a derivative of the objective (measured:
  the chained gradient with it is 30-70 % off, docs/openfoam.md), so the normal part is the
  default.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from shapeparam.flow import FlowSolverError, log_tail
from shapeparam.io.foam import PolyTopology
from shapeparam.io.volume_mesh import VolumeMesh
from shapeparam.volume.quality import face_geometry

__all__ = [
    "iterations",
    "latest_time",
    "point_normals",
    "read_force_coefficients",
    "read_objective",
    "read_point_scalar",
    "read_point_vector",
]


def latest_time(case: Path) -> Path:
    """The time directory with the largest time (``0`` excluded)."""
    times = []
    for d in case.iterdir():
        if d.is_dir():
            try:
                t = float(d.name)
            except ValueError:
                continue
            if t > 0:
                times.append((t, d))
    if not times:
        raise FlowSolverError(f"no time directory was written in {case}", run_dir=case)
    return max(times)[1]


def read_objective(case: Path, objective: str, solver: str) -> float:
    """The last value of an objective written by its adjoint solver."""
    path = case / "optimisation" / "objective" / "0" / f"{objective}{solver}"
    if not path.is_file():
        raise FlowSolverError(
            f"objective {objective!r} was not written ({path} missing)", run_dir=case
        )
    rows = [
        ln.split() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")
    ]
    try:
        return float(rows[-1][1])
    except (IndexError, ValueError):
        raise FlowSolverError(f"cannot read the objective file {path}", run_dir=case) from None


def read_force_coefficients(
    case: Path, name: str = "shapeparamForces", at_iteration: int | None = None
) -> dict[str, float]:
    """Force coefficients (``Cd``, ``Cl``, ``Cm``, ...) at an iteration (default the last)."""
    root = case / "postProcessing" / name / "0"
    files = [root / "coefficient.dat", root / "forceCoeffs.dat"]
    path = next((f for f in files if f.is_file()), None)
    if path is None:
        return {}
    header, rows = None, []
    for ln in path.read_text().splitlines():
        if ln.startswith("#"):
            if "Time" in ln:
                header = ln.lstrip("#").split()
            continue
        if ln.strip():
            rows.append(ln.split())
    if not rows or header is None:
        return {}
    data = np.array(rows, dtype=float)
    i = -1
    if at_iteration is not None:
        hit = np.flatnonzero(data[:, 0] == at_iteration)
        if hit.size:
            i = int(hit[-1])
    return {h: float(v) for h, v in zip(header[1:], data[i, 1:])}


def read_point_scalar(case: Path, pattern: str) -> tuple[str, NDArray]:
    """A point scalar field ``(n,)`` from the last time directory whose name starts with
    ``pattern``."""
    name, vals = _read_point_field(case, pattern, "scalar")
    return name, vals


def read_point_vector(case: Path, pattern: str) -> tuple[str, NDArray]:
    """A point vector field ``(n, 3)`` from the last time directory whose name starts with
    ``pattern`` (e.g. ``pointSensVec<adjoint solver>``)."""
    name, vals = _read_point_field(case, pattern, "vector")
    return name, vals


def _read_point_field(case: Path, pattern: str, kind: str) -> tuple[str, NDArray]:
    t = latest_time(case)
    cands = sorted(p for p in t.iterdir() if p.name.startswith(pattern))
    if not cands:
        raise FlowSolverError(
            f"no field {pattern}* in {t} (did the adjoint solve run?)", run_dir=case
        )
    path = cands[0]
    data = path.read_bytes()
    if path.suffix == ".gz":
        import gzip

        data = gzip.decompress(data)
    m = re.search(rb"internalField\s+nonuniform\s+List<" + kind.encode() + rb">\s*(\d+)\s*\(", data)
    if m is None:
        raise FlowSolverError(
            f"cannot read {path}: no nonuniform List<{kind}> internalField", run_dir=case
        )
    n = int(m.group(1))
    if kind == "scalar":
        end = data.index(b")", m.end())
        vals = np.array(data[m.end() : end].split(), dtype=float)
        size = vals.size
    else:
        end = data.index(b")\n)", m.end()) + 1
        vals = np.array(data[m.end() : end].replace(b"(", b" ").replace(b")", b" ").split())
        vals = vals.astype(float)
        size = vals.size // 3
        if vals.size % 3:
            raise FlowSolverError(f"{path}: a vector with fewer than 3 components", run_dir=case)
        vals = vals.reshape(-1, 3)
    if size != n:
        raise FlowSolverError(f"{path}: {size} values for {n} points", run_dir=case)
    return path.name.split(".")[0], vals


def point_normals(mesh: VolumeMesh, patches: list[str]) -> tuple[NDArray, NDArray]:
    """Unit point normals of the wall points (area-weighted face normals, out of the fluid).

    Returns
    -------
    points : (k,) int ndarray
        Sorted mesh point indices of the patches.
    normals : (k, 3) ndarray
    """
    topo: PolyTopology = mesh.topology
    pts = np.asarray(mesh.points)
    _, areas = face_geometry(pts, topo)
    acc = np.zeros((mesh.n_points, 3))
    for name in patches:
        faces = topo.patch_faces(name)
        for f in faces:
            ids = topo.face_points[topo.face_offsets[f] : topo.face_offsets[f + 1]]
            acc[ids] += areas[f] / len(ids)
    idx = np.unique(np.concatenate([topo.patch_points(p) for p in patches]))
    nrm = acc[idx]
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    return idx, nrm


def iterations(log: Path) -> dict[str, tuple[int, bool]]:
    """Per solver in the log: (iterations, converged)."""
    out: dict[str, tuple[int, bool]] = {}
    text = log.read_text(errors="replace") if log.is_file() else ""
    for name, n in re.findall(r"(\w+) solution converged in (\d+) iterations", text):
        out[name] = (int(n), True)
    for name, n in re.findall(r"(\w+) solution reached max\. number of iterations (\d+)", text):
        out[name] = (int(n), False)
    return out


def check_finite(case: Path, log: Path, values: dict[str, float]) -> None:
    """A diverged run (non-finite objective) is an error carrying the log tail."""
    bad = [k for k, v in values.items() if not np.isfinite(v)]
    if bad:
        raise FlowSolverError(
            f"the run in {case} diverged: {', '.join(bad)} not finite",
            run_dir=case,
            log_tail=log_tail(log),
        )

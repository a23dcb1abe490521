"""Moving the volume mesh with OpenFOAM's own Laplacian mesh motion (``moveMesh``).

The E-SI sensitivities (``surfacePoints`` with ``includeMeshMovement true``, the default) add
the adjoint of a Laplace equation for the volume displacement to the surface integral: they are
the derivative of the objective when the wall points move and the volume follows
``laplacian(cellDisplacement) = 0``.  A lattice moves the volume differently, and on coarse
meshes the objective depends on how the interior moves (see ``docs/openfoam.md``); with
:func:`laplacian_points` the volume follows the wall as the adjoint assumes, while the wall
itself is still the lattice's.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shapeparam.errors import InputError
from shapeparam.io.foam import read_foam_file, write_polymesh
from shapeparam.io.volume_mesh import VolumeMesh

from . import env

__all__ = ["laplacian_points", "patch_mesh_points"]

_HEAD = (
    "FoamFile\n{{\n    version 2.0;\n    format ascii;\n    class {cls};\n    object {obj};\n}}\n"
)


def patch_mesh_points(mesh: VolumeMesh, patch: str) -> NDArray:
    """A patch's points in OpenFOAM's local order (first appearance in its faces).

    Returns
    -------
    (k,) int ndarray
    """
    topo = mesh.topology
    faces = topo.patch_faces(patch)
    if faces.size == 0:
        return np.zeros(0, dtype=np.int64)
    lo, hi = topo.face_offsets[faces[0]], topo.face_offsets[faces[-1] + 1]
    pts = topo.face_points[lo:hi]
    _, first = np.unique(pts, return_index=True)
    return pts[np.sort(first)]


def _vectors(v: NDArray) -> str:
    rows = "\n".join(f"({x!r} {y!r} {z!r})" for x, y, z in v.tolist())
    return f"nonuniform List<vector> {v.shape[0]}\n(\n{rows}\n)"


def laplacian_points(
    mesh: VolumeMesh,
    moved: ArrayLike,
    wall_patches: Sequence[str],
    *,
    steps: int = 6,
    work_dir: str | Path | None = None,
    timeout: float | None = 600,
) -> NDArray:
    """Mesh points whose wall points are those of ``moved`` and whose volume follows them by
    OpenFOAM's ``displacementLaplacian`` (uniform diffusivity, every other patch fixed).

    Parameters
    ----------
    mesh : VolumeMesh
        The baseline OpenFOAM mesh (topology needed).
    moved : (n, 3) array_like
        Points of a deformed mesh; only its ``wall_patches`` points are used.
    wall_patches : sequence of str
    steps : int
        Solves of the Laplace equation (each corrects the previous one's non-orthogonal
        part explicitly).
    work_dir : path, optional
        Where the ``moveMesh`` case is made (kept); default a temporary directory (removed).

    Returns
    -------
    (n, 3) ndarray
    """
    moved = np.asarray(moved, dtype=np.float64)
    base = np.asarray(mesh.points)
    if moved.shape != base.shape:
        raise InputError(f"`moved` must have shape {base.shape}, got {moved.shape}")
    topo = mesh.topology
    if topo is None:
        raise InputError("laplacian_points needs an OpenFOAM mesh (read_polymesh)")
    for p in wall_patches:
        if p not in topo.patches:
            raise InputError(f"no patch {p!r}; patches: {', '.join(topo.patches)}")
    tmp = None
    if work_dir is None:
        tmp = tempfile.mkdtemp(prefix="shapeparam-movemesh-")
        case = Path(tmp)
    else:
        case = Path(work_dir)
        if case.exists():
            shutil.rmtree(case)
        case.mkdir(parents=True)
    try:
        write_polymesh(case, mesh, overwrite=True)
        (case / "0").mkdir()
        (case / "system").mkdir(exist_ok=True)
        blocks = []
        for name, entry in topo.patches.items():
            if name in wall_patches:
                idx = patch_mesh_points(mesh, name)
                value = _vectors(moved[idx] - base[idx])
                blocks.append(
                    f"    {name}\n    {{\n        type fixedValue;\n        value {value};\n    }}"
                )
            elif entry.get("type") == "empty":
                blocks.append(f"    {name}\n    {{\n        type empty;\n    }}")
            else:
                blocks.append(
                    f"    {name}\n    {{\n        type fixedValue;\n        value uniform (0 0 0);\n    }}"
                )
        (case / "0" / "pointDisplacement").write_text(
            _HEAD.format(cls="pointVectorField", obj="pointDisplacement")
            + "dimensions [0 1 0 0 0 0 0];\ninternalField uniform (0 0 0);\nboundaryField\n{\n"
            + "\n".join(blocks)
            + "\n}\n"
        )
        (case / "constant" / "dynamicMeshDict").write_text(
            _HEAD.format(cls="dictionary", obj="dynamicMeshDict")
            + "dynamicFvMesh dynamicMotionSolverFvMesh;\n"
            + 'motionSolverLibs ("libfvMotionSolvers.so");\n'
            + "motionSolver displacementLaplacian;\nsolver displacementLaplacian;\n"
            + "displacementLaplacianCoeffs\n{\n    diffusivity uniform;\n}\n"
        )
        (case / "system" / "controlDict").write_text(
            _HEAD.format(cls="dictionary", obj="controlDict")
            + "application moveMesh;\nstartFrom startTime;\nstartTime 0;\nstopAt endTime;\n"
            + f"endTime {int(steps)};\ndeltaT 1;\nwriteControl timeStep;\n"
            + f"writeInterval {int(steps)};\nwriteFormat ascii;\nwritePrecision 17;\n"
            + "writeCompression off;\ntimeFormat general;\ntimePrecision 6;\n"
        )
        (case / "system" / "fvSchemes").write_text(
            _HEAD.format(cls="dictionary", obj="fvSchemes")
            + "ddtSchemes { default steadyState; }\ngradSchemes { default Gauss linear; }\n"
            + "divSchemes { default none; }\n"
            + "laplacianSchemes { default Gauss linear corrected; }\n"
            + "interpolationSchemes { default linear; }\nsnGradSchemes { default corrected; }\n"
        )
        (case / "system" / "fvSolution").write_text(
            _HEAD.format(cls="dictionary", obj="fvSolution")
            + 'solvers\n{\n    "cellDisplacement.*"\n    {\n        solver PCG;\n'
            + "        preconditioner DIC;\n        tolerance 1e-14;\n        relTol 0;\n"
            + "        maxIter 10000;\n    }\n}\n"
        )
        env.run_program(["moveMesh"], case, case / "log.moveMesh", timeout=timeout)
        out = case / str(int(steps)) / "polyMesh" / "points"
        if not out.is_file():
            raise InputError(f"moveMesh wrote no points ({out} missing)")
        _, pts = read_foam_file(out)
        pts = np.asarray(pts, dtype=np.float64)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    wall = np.unique(np.concatenate([patch_mesh_points(mesh, p) for p in wall_patches]))
    pts = pts.copy()
    pts[wall] = moved[wall]  # exactly the lattice's wall (moveMesh rounds to its precision)
    return pts

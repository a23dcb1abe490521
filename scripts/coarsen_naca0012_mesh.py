#!/usr/bin/env python
"""Write a coarsened copy of OpenFOAM's tutorial NACA 0012 mesh (a subset of its C-grid lines).

    python scripts/coarsen_naca0012_mesh.py OUT_CASE [--n-wall 100 --n-wake 24 --n-normal 27]
        [--source POLYMESH] [--overwrite]

The source is the installed tutorial mesh (``openfoam-examples``:
``incompressible/adjointOptimisationFoam/resources/meshes/naca0012``) unless ``--source`` names
another merged-wake C-grid.  The result is deterministic: the same options give the same files.
See :mod:`shapeparam_openfoam.coarsen`.
"""

from __future__ import annotations

import argparse
import sys

from shapeparam.errors import ShapeParamError
from shapeparam_openfoam.coarsen import write_coarse_tutorial_mesh


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="case directory to write (constant/polyMesh)")
    ap.add_argument("--source", default=None, help="fine polyMesh (default: the tutorial's)")
    ap.add_argument("--n-wall", type=int, default=100, help="cells along the wall (even)")
    ap.add_argument("--n-wake", type=int, default=24, help="cells along the wake, each side")
    ap.add_argument("--n-normal", type=int, default=27, help="cells from wall to farfield")
    ap.add_argument("--overwrite", action="store_true")
    a = ap.parse_args(argv)
    try:
        d = write_coarse_tutorial_mesh(
            a.out,
            a.source,
            overwrite=a.overwrite,
            n_wall=a.n_wall,
            n_wake=a.n_wake,
            n_normal=a.n_normal,
        )
    except ShapeParamError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(d)
    return 0


if __name__ == "__main__":
    sys.exit(main())

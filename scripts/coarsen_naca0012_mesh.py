#!/usr/bin/env python
"""Write a coarsened copy of OpenFOAM's tutorial NACA 0012 mesh (a subset of its C-grid lines).

    python scripts/coarsen_naca0012_mesh.py OUT_CASE [--n-wall 100 --n-wake 24 --n-normal 27]
        [--source POLYMESH] [--overwrite] [--figure PNG]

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
    ap.add_argument("--figure", default=None, help="PNG: the fine and the coarse grid lines")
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
    if a.figure:
        _figure(a.figure, a.source, d)
    return 0


def _figure(png: str, source, coarse_dir) -> None:
    """The fine and the coarse mesh's front-plane edges near the airfoil, side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from shapeparam.io.foam import read_polymesh
    from shapeparam_openfoam.coarsen import _front_quads
    from shapeparam_openfoam.mesh import tutorial_mesh_dir

    fine = read_polymesh(source or tutorial_mesh_dir())
    coarse = read_polymesh(coarse_dir)
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    for col, (mesh, title) in enumerate(((fine, "tutorial"), (coarse, "coarsened copy"))):
        quads, _ = _front_quads(mesh)
        xy = mesh.points[:, :2]
        segs = xy[quads[:, [0, 1, 1, 2, 2, 3, 3, 0]].reshape(-1, 2)]
        for row, (xlim, ylim) in enumerate((((-0.3, 1.6), (-0.5, 0.5)), ((-16, 16), (-16, 16)))):
            ax = axes[row, col]
            ax.add_collection(LineCollection(segs, linewidths=0.25, colors="k"))
            ax.set_xlim(*xlim)
            ax.set_ylim(*ylim)
            ax.set_aspect("equal")
            ax.set_title(f"{title}: {mesh.n_cells} cells" + (" (whole domain)" if row else ""))
    fig.tight_layout()
    fig.savefig(png, dpi=90)


if __name__ == "__main__":
    sys.exit(main())

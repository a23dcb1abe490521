"""Locality of the Laplacian and elastic energies on a NACA 0012, over two set-ups and two lattices.

The numbers quoted in docs/airfoil-study.md ("The claims, measured"):

    OPENBLAS_NUM_THREADS=1 python examples/airfoil_locality.py

``paper``: the documented set-up (upper pilot point at 40 % chord up 0.05; leading edge, both
trailing-edge vertices and the lower point at 40 % pinned).  ``lower60``: a lower-surface pilot
point at 60 % chord down 0.05 with only the leading and trailing edges pinned.  Printed: the
largest surface displacement as a multiple of the move and whether it is at the pilot point, the
far field (largest displacement beyond 0.3 chords, per unit move) and the mean displacement.
"""

import numpy as np

import shapeparam as sp
from shapeparam.airfoil import station
from shapeparam.demos.airfoil_study import far_field

foil = sp.airfoil.naca4("0012", n=201)


def setup(kind, energy, shape):
    m = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=shape), energy=energy)
    m.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    m.add(sp.PilotPoint(0), name="te-u")
    m.add(sp.PilotPoint(foil.n_points - 1), name="te-l")
    if kind == "paper":
        up, lo = station(foil, 0.4)
        m.add(sp.PilotPoint(lo), name="lo")
        p = m.add(sp.PilotPoint(up, components="y"), name="pilot")
        v = up
        t = foil.points[up, 1] + 0.05
    else:  # lower-surface pilot at 60 % chord, only LE and TE pinned
        up, lo = station(foil, 0.6)
        p = m.add(sp.PilotPoint(lo, components="y"), name="pilot")
        v = lo
        t = foil.points[lo, 1] - 0.05
    r = m.solve({p: t})
    u = r.points - foil.points
    mag = np.linalg.norm(u, axis=1)
    return (
        mag.max() / 0.05,
        int(np.argmax(mag)) == v,
        far_field(foil.points, u, foil.points[v]) / 0.05,
        mag.mean() / 0.05,
    )


for kind in ("paper", "lower60"):
    for shape in ((6, 4), (18, 10)):
        for e in ("laplacian", "elastic"):
            mx, at, ff, mean = setup(kind, e, shape)
            print(
                f"{kind:8s} {shape[0]}x{shape[1]:<3d} {e:10s} max/move {mx:.4f} "
                f"at-pilot {at} far {ff:.2f} mean {mean:.3f}",
                flush=True,
            )

"""shapeparam-igl: surface-based deformation for shapeparam, energies built with libigl.

The deformation parameters are the surface vertex displacements (``W = I``); the energy lives on
the surface (paper footnote d).

>>> import shapeparam as sp
>>> foil = sp.airfoil.naca4("0012", n=61)
>>> model = sp.ShapeModel(foil, deformer="surface", energy="biharmonic")
>>> top = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"))
>>> le = model.add(sp.PilotPoint(foil.nearest((0.0, 0.0))))
>>> bool(abs(model.solve({top: 0.08}).values[top.name][0] - 0.08) < 1e-12)
True
"""

from __future__ import annotations

__version__ = "0.1.0"

from .arap import ArapEnergy
from .deformer import IdentityEmbedding, SurfaceDeformer
from .energies import BiharmonicEnergy, HarmonicEnergy

__all__ = [
    "ArapEnergy",
    "BiharmonicEnergy",
    "HarmonicEnergy",
    "IdentityEmbedding",
    "SurfaceDeformer",
]

"""shapeparam-rbf: a radial-basis-function deformation backend for shapeparam.

>>> import shapeparam as sp
>>> foil = sp.airfoil.naca4("0012", n=61)
>>> model = sp.ShapeModel(foil, deformer="rbf", energy="rbf-bending",
...                       deformer_options={"grid_shape": (6, 4)})
>>> top = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"))
>>> le = model.add(sp.PilotPoint(foil.nearest((0.0, 0.0))))
>>> bool(abs(model.solve({top: 0.08}).values[top.name][0] - 0.08) < 1e-12)
True
"""

from __future__ import annotations

__version__ = "0.1.0"

from .deformer import RBFDeformer, RBFEmbedding
from .energies import BendingEnergy, CentreLaplacianEnergy
from .kernels import KERNELS, NAME_TO_MIN_DEGREE, Kernel

__all__ = [
    "KERNELS",
    "NAME_TO_MIN_DEGREE",
    "BendingEnergy",
    "CentreLaplacianEnergy",
    "Kernel",
    "RBFDeformer",
    "RBFEmbedding",
]

"""An example third-party shape parameter for shapeparam: the leading-edge radius.

>>> import shapeparam as sp
>>> from shapeparam_example_constraints import LeadingEdgeRadius
>>> foil = sp.airfoil.naca4("0012", n=201)
>>> model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(10, 5)), energy="elastic")
>>> te = model.add(sp.PilotPoint(0), name="te")
>>> r = model.add(LeadingEdgeRadius.at_leading_edge(foil), name="r_le")
>>> bool(abs(model.solve({r: 0.02}).values["r_le"][0] - 0.02) < 1e-10)
True
"""

from __future__ import annotations

__version__ = "0.1.0"

from .radius import LeadingEdgeRadius

__all__ = ["LeadingEdgeRadius"]

"""Pole transfer (the paper's Fig. 17): move the CAD control nodes by the lattice deformation.

Every pole of every face and edge goes through the same deformation; knots, degrees and
weights stay.  Where two faces share an edge their boundary poles coincide, so the model stays
watertight.  The price is the paper's own caveat: a B-spline whose poles are moved by a smooth
map is not that map applied to the surface, and the difference grows with the lattice's
resolution and shrinks with the CAD's (``docs/cad.md`` measures it).
"""

from __future__ import annotations

from typing import Any

from .deformed import DeformedCad, apply_to, as_point_map
from .model import CadModel
from .surface import BSplineCurve

__all__ = ["pole_transfer"]


def pole_transfer(model: CadModel, deformation: Any) -> DeformedCad:
    """Apply a deformation to the poles of every face and edge.

    Parameters
    ----------
    model : CadModel
    deformation : callable or ShapeModel
        See :func:`~shapeparam.cad.deformed.as_point_map`.  The poles must lie where the
        deformation is defined (inside a clamped lattice, or with its outside policy).

    Returns
    -------
    DeformedCad
    """
    f = as_point_map(deformation)
    surfaces = []
    for face in model.faces:
        s = face.surface
        P = apply_to(f, s.poles.reshape(-1, 3), f"face {face.index}'s poles").reshape(s.poles.shape)
        surfaces.append(s.with_poles(P))
    curves = []
    for edge in model.edges:
        c = edge.curve
        curves.append(
            None
            if c is None
            else BSplineCurve(
                apply_to(f, c.poles, f"edge {edge.index}'s poles"), c.knots, c.degree, c.weights
            )
        )
    return DeformedCad(model, surfaces, curves, f, method="pole transfer")

"""Geometric constraints the optimizer sees, with exact gradients (see :mod:`.base`)."""

from .area import EnclosedVolume, ProjectedArea
from .base import GeometricConstraint, selection
from .curvature import LeadingEdgeRadius, SectionCurvature
from .distance import PointSetDistance
from .parameter import ParameterValue
from .thickness import LoftedVolume, Thickness, ThicknessToChord, stations

__all__ = [
    "EnclosedVolume",
    "GeometricConstraint",
    "LeadingEdgeRadius",
    "LoftedVolume",
    "ParameterValue",
    "PointSetDistance",
    "ProjectedArea",
    "SectionCurvature",
    "Thickness",
    "ThicknessToChord",
    "selection",
    "stations",
]

r"""Any shape parameter as an optimizer-side constraint.

The built-in shape parameters (distance, angle, enclosed area, collinearity, …) are met by the
parameterization's solve when added to the model.  Wrapped here instead, the same function is
*reported* to the optimizer, with bounds — so both kinds of constraint can live on one case.
"""

from __future__ import annotations

import scipy.sparse as sps
from numpy.typing import NDArray

from ..core.parameter import ShapeParameter
from ..errors import InputError
from ..geometry import Geometry
from .base import GeometricConstraint, selection

__all__ = ["ParameterValue"]


class ParameterValue(GeometricConstraint):
    """The value of a shape parameter, as a geometric constraint.

    Parameters
    ----------
    parameter : ShapeParameter
        A parameter *not* in the model (it is bound to ``geometry`` here).
    geometry : Geometry
        The baseline of point set ``source``.
    scaled : bool
    source : str
    """

    def __init__(
        self,
        parameter: ShapeParameter,
        geometry: Geometry,
        *,
        scaled: bool = False,
        source: str = "surface",
    ) -> None:
        super().__init__(scaled=scaled)
        if not isinstance(parameter, ShapeParameter):
            raise InputError(f"expected a ShapeParameter, got {type(parameter)!r}")
        parameter.bind(geometry)
        self.parameter = parameter
        self.sources = [(source, selection(parameter.vertices, geometry.n_points))]

    @property
    def size(self) -> int:
        return int(self.parameter.size)

    def labels(self) -> list[str]:
        return list(self.parameter.labels())

    def raw_value(self, P: NDArray) -> NDArray:
        return self.parameter.value(P)

    def raw_jacobian(self, P: NDArray) -> sps.csr_array:
        return sps.csr_array(self.parameter.jacobian(P))

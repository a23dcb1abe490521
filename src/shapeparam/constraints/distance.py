r"""Distance between two vertices: :math:`f = |v_i - v_j|` (a scalar thickness).

With :math:`\rho = |v_i - v_j|` and :math:`u = (v_i - v_j)/\rho`,

.. math::  \partial f/\partial v_i = u^T = -\partial f/\partial v_j, \qquad
           \nabla^2 f = \frac{I - u u^T}{\rho} \otimes \begin{bmatrix} 1 & -1 \\ -1 & 1 \end{bmatrix}.

The linear :class:`~shapeparam.constraints.linear.RelativePosition` holds the difference *vector*;
this parameter holds only its length, so the two vertices may turn about each other.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from ..core.parameter import TargetDomain
from ..errors import InputError
from ..geometry import Geometry
from ._common import NonlinearParameter, describe_with

__all__ = ["Distance"]


class Distance(NonlinearParameter):
    """The Euclidean distance ``|v_i − v_j|`` between two vertices.

    Parameters
    ----------
    vertex_i, vertex_j : int
        Two distinct vertices (e.g. upper and lower surface at one chord station).
    name : str, optional

    Raises
    ------
    InputError
        The vertices are the same, or coincide on the baseline (no direction to differentiate).

    Examples
    --------
    >>> import numpy as np
    >>> from shapeparam.geometry import Geometry
    >>> p = Distance(0, 1)
    >>> p.bind(Geometry([[0.0, 0.0], [3.0, 4.0]]))
    >>> p.value(np.array([[0.0, 0.0], [3.0, 4.0]]))
    array([5.])
    """

    kind: ClassVar[str] = "distance"
    #: a distance is positive; at 0 it has no derivative (no direction between the vertices)
    target_domain = TargetDomain(
        0.0,
        open_lower=True,
        reason="a distance is positive, and at 0 it has no derivative; to make two vertices "
        "coincide use a RelativePosition (linear) instead",
    )

    def __init__(self, vertex_i: int, vertex_j: int, *, name: str | None = None) -> None:
        if int(vertex_i) == int(vertex_j):
            raise InputError(f"distance: the two vertices are the same ({vertex_i})")
        super().__init__(np.array([vertex_i, vertex_j]), name=name)

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[Distance]:
        """Instances for the plugin test kit (:mod:`shapeparam.testing`)."""
        n = geometry.n_points
        return [cls(n // 3, (2 * n) // 3), cls(0, n // 2)]

    @property
    def size(self) -> int:
        return 1

    def labels(self) -> list[str]:
        return ["length"]

    def _check_rest(self, geometry: Geometry, P: NDArray) -> None:
        if np.linalg.norm(P[0] - P[1]) <= 1e-12 * self.length_scale:
            i, j = self.vertices.tolist()
            raise InputError(f"{self.label}: vertices {i} and {j} coincide on the baseline")

    def _direction(self, P: NDArray) -> tuple[NDArray, float]:
        v = np.asarray(P[0] - P[1], dtype=np.float64)
        rho = float(np.linalg.norm(v))
        if rho <= 1e-300:
            i, j = self.vertices.tolist()
            raise self._degenerate(f"vertices {i} and {j} coincide; the distance has no gradient")
        return v / rho, rho

    def value(self, P: NDArray) -> NDArray:
        return np.array([float(np.linalg.norm(P[0] - P[1]))])

    def jacobian(self, P: NDArray) -> sps.csr_array:
        u, _ = self._direction(P)
        return sps.csr_array(np.concatenate([u, -u])[None, :])

    def hessian(self, P: NDArray, weights: NDArray) -> sps.csr_array:
        u, rho = self._direction(P)
        B = float(np.asarray(weights).reshape(-1)[0]) * (np.eye(u.size) - np.outer(u, u)) / rho
        return sps.csr_array(np.block([[B, -B], [-B, B]]))

    def describe(self) -> dict[str, Any]:
        i, j = self.vertices.tolist()
        return describe_with(self, vertex_i=i, vertex_j=j)

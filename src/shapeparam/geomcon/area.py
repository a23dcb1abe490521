r"""Whole-surface measures: enclosed volume and projected area.

Both read every vertex of a point set (``S = None`` in :attr:`GeometricConstraint.sources`:
the problem hands over the whole deformed set, and pulls the gradient back with one transpose
apply).

* :class:`EnclosedVolume` — the signed volume ``Σ a·(b×c)/6`` of a closed triangulation
  (area ``½ Σ (x_a y_b − x_b y_a)`` of a closed 2D polyline), sign fixed so the baseline is
  positive.
* :class:`ProjectedArea` — the area of the surface's shadow on the plane normal to ``axis``
  (length on the line normal to it in 2D): ``½ Σ |A_t · n|`` over a closed surface, whose
  elements' projections cover the shadow twice (``Σ |A_t · n|`` for an open one).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry
from .base import GeometricConstraint
from .kernels import signed_area, signed_volume
from .raycast import elements

__all__ = ["EnclosedVolume", "ProjectedArea"]


class EnclosedVolume(GeometricConstraint):
    """Volume enclosed by a closed triangulation (area of a closed polyline in 2D).

    Parameters
    ----------
    geometry : Geometry
        Connectivity (and baseline) of point set ``source``.
    scaled : bool
        Relative to the baseline (default True).
    source : str
    """

    def __init__(self, geometry: Geometry, *, scaled: bool = True, source: str = "surface") -> None:
        super().__init__(scaled=scaled)
        if geometry.dim == 2 and not geometry.closed:
            raise InputError(f"geometry {geometry.name!r} is an open polyline: no enclosed area")
        self._el = elements(geometry)
        self._n = geometry.n_points
        self._sign = 1.0
        self._sign = 1.0 if self._signed(geometry.points)[0] >= 0 else -1.0
        self.sources = [(source, None)]

    @property
    def size(self) -> int:
        return 1

    def labels(self) -> list[str]:
        return ["volume"]

    def _signed(self, P: NDArray) -> tuple[float, NDArray]:
        fn = signed_area if P.shape[1] == 2 else signed_volume
        v, g = fn(P, self._el)
        return self._sign * v, self._sign * g

    def raw_value(self, P: NDArray) -> NDArray:
        return np.array([self._signed(P)[0]])

    def raw_jacobian(self, P: NDArray) -> sps.csr_array:
        return sps.csr_array(self._signed(P)[1].reshape(1, -1))


class ProjectedArea(GeometricConstraint):
    """Projected (shadow) area along ``axis``.

    Parameters
    ----------
    geometry : Geometry
    axis : (d,) array_like
        Viewing direction (normalised), e.g. ``(0, 0, 1)`` for planform area, ``(1, 0, 0)``
        for frontal area.
    closed : bool, optional
        Halve the sum (default: ``geometry.closed`` in 2D, True in 3D).
    scaled : bool
    source : str

    Notes
    -----
    ``|·|`` is not differentiable where an element is seen edge-on; elsewhere the gradient is
    exact.
    """

    def __init__(
        self,
        geometry: Geometry,
        axis: ArrayLike,
        *,
        closed: bool | None = None,
        scaled: bool = False,
        source: str = "surface",
    ) -> None:
        super().__init__(scaled=scaled)
        n = np.asarray(axis, dtype=np.float64).reshape(-1)
        if n.size != geometry.dim or not np.isfinite(n).all() or np.linalg.norm(n) == 0:
            raise InputError(f"`axis` must be a nonzero {geometry.dim}D vector, got {axis!r}")
        self.axis = n / np.linalg.norm(n)
        self._el = elements(geometry)
        self._half = (geometry.closed if geometry.dim == 2 else True) if closed is None else closed
        self.sources = [(source, None)]

    @property
    def size(self) -> int:
        return 1

    def labels(self) -> list[str]:
        return ["area"]

    def _terms(self, P: NDArray) -> tuple[NDArray, NDArray]:
        """Projected element measures ``(m,)`` and their gradients ``(m, k, d)``."""
        el, n = self._el, self.axis
        if P.shape[1] == 2:
            e = P[el[:, 1]] - P[el[:, 0]]
            a = e[:, 0] * n[1] - e[:, 1] * n[0]
            ge = np.broadcast_to(np.array([n[1], -n[0]]), e.shape)
            return a, np.stack([-ge, ge], axis=1)
        a0, a1, a2 = P[el[:, 0]], P[el[:, 1]], P[el[:, 2]]
        e1, e2 = a1 - a0, a2 - a0
        a = 0.5 * np.cross(e1, e2) @ n
        g1 = 0.5 * np.cross(e2, n)  # d/d e1 of 0.5 (e1 × e2)·n
        g2 = 0.5 * np.cross(n, e1)
        return a, np.stack([-g1 - g2, g1, g2], axis=1)

    def raw_value(self, P: NDArray) -> NDArray:
        a, _ = self._terms(P)
        f = 0.5 if self._half else 1.0
        return np.array([f * np.abs(a).sum()])

    def raw_jacobian(self, P: NDArray) -> sps.csr_array:
        a, g = self._terms(P)
        f = 0.5 if self._half else 1.0
        grad = np.zeros_like(P)
        s = f * np.sign(a)[:, None, None] * g
        for k in range(self._el.shape[1]):
            np.add.at(grad, self._el[:, k], s[:, k])
        return sps.csr_array(grad.reshape(1, -1))

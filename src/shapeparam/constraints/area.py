r"""Area enclosed by a closed loop of vertices: a 2D polyline or a planar 3D section.

2D (shoelace; the loop closes from the last vertex back to the first):

.. math::  A = \tfrac{s}{2} \sum_i (x_i y_{i+1} - x_{i+1} y_i),

with the sign ``s = ±1`` fixed on the baseline so that ``A > 0`` whatever the loop's orientation.
``A`` is a quadratic form: its gradient is :math:`\tfrac{s}{2}(y_{i+1} - y_{i-1},\,
x_{i-1} - x_{i+1})` per vertex and its Hessian a constant.

3D: the vector area :math:`\mathbf a = \tfrac12 \sum_i v_i \times v_{i+1}` and :math:`A = |\mathbf
a|`.  For a planar loop ``A`` is its enclosed area, and it is invariant under rigid motions of
the section (a twisted wing section keeps its area).  With :math:`\hat a = \mathbf a / A`,

.. math::  \partial A / \partial v_i = \tfrac12\, \hat a \times (v_{i-1} - v_{i+1}), \qquad
           \nabla^2 A = \frac{G^T (I - \hat a \hat a^T) G}{A} + \tfrac12 \sum_i
           \bigl(e_i e_{i+1}^T - e_{i+1} e_i^T\bigr) \otimes (-[\hat a]_\times),

where :math:`G_i = \tfrac12 [v_{i-1} - v_{i+1}]_\times` is :math:`\partial \mathbf a/\partial v_i`.
Coordinates are taken relative to the loop's centroid (the area is translation invariant), which
keeps rounding at the level of the loop's own size.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..core.parameter import TargetDomain
from ..errors import InputError
from ..geometry import Geometry
from ._common import NonlinearParameter, describe_with, skew

__all__ = ["EnclosedArea"]


class EnclosedArea(NonlinearParameter):
    """The area enclosed by a closed loop of vertices (airfoil cross-section area).

    Parameters
    ----------
    loop : (k,) array_like of int
        At least 3 distinct vertices in loop order; the loop closes from the last to the first.
    planar_tol : float
        3D only: the baseline loop must lie within ``planar_tol`` times its size of its plane.
    name : str, optional

    Raises
    ------
    InputError
        Fewer than 3 or repeated vertices; zero area on the baseline; a 3D loop that is not
        planar on the baseline.

    Examples
    --------
    >>> import numpy as np
    >>> from shapeparam.geometry import Geometry
    >>> square = Geometry([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]], closed=True)
    >>> a = EnclosedArea([0, 1, 2, 3]); a.bind(square)
    >>> a.value(square.points)
    array([2.])
    """

    kind: ClassVar[str] = "enclosed-area"
    #: the area is measured with the baseline's orientation, so it is positive
    target_domain = TargetDomain(
        0.0,
        open_lower=True,
        reason="an area of zero or less turns the outline inside out (it would cross itself)",
    )

    def __init__(
        self, loop: ArrayLike, *, planar_tol: float = 1e-6, name: str | None = None
    ) -> None:
        super().__init__(loop, name=name)
        if self.vertices.size < 3:
            raise InputError(
                f"{self.label}: a loop needs at least 3 vertices, got {self.vertices.size}"
            )
        if np.unique(self.vertices).size != self.vertices.size:
            raise InputError(f"{self.label}: repeated vertex in `loop`")
        self.planar_tol = float(planar_tol)
        self._sign = 1.0

    @classmethod
    def of(
        cls, geometry: Geometry, section: str | None = None, *, name: str | None = None
    ) -> EnclosedArea:
        """The area of a whole closed 2D polyline, or of a named section loop.

        Parameters
        ----------
        geometry : Geometry
        section : str, optional
            A key of ``geometry.sections``; default all vertices of a closed 2D polyline.
        """
        if section is not None:
            if section not in geometry.sections:
                raise InputError(
                    f"no section {section!r}; sections: {', '.join(geometry.sections) or 'none'}"
                )
            return cls(geometry.sections[section], name=name)
        if geometry.dim != 2 or geometry.faces is not None or not geometry.closed:
            raise InputError("EnclosedArea.of needs a closed 2D polyline or a `section` name")
        return cls(np.arange(geometry.n_points), name=name)

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[EnclosedArea]:
        """Instances for the plugin test kit: the whole 2D loop, or a planar ring ``z = 0``."""
        if geometry.dim == 2:
            return [cls(np.arange(geometry.n_points))] if geometry.closed else []
        P = geometry.points
        ring = np.flatnonzero(np.abs(P[:, 2] - P[:, 2].mean()) < 1e-9 * np.ptp(P))
        if ring.size < 3:
            return []
        c = P[ring].mean(axis=0)
        return [cls(ring[np.argsort(np.arctan2(P[ring, 1] - c[1], P[ring, 0] - c[0]))])]

    @property
    def size(self) -> int:
        return 1

    def labels(self) -> list[str]:
        return ["area"]

    # ------------------------------------------------------------------ checks
    def _check_rest(self, geometry: Geometry, P: NDArray) -> None:
        self._require_dim(geometry, (2, 3))
        extent = float(np.max(P.max(axis=0) - P.min(axis=0)))
        if P.shape[1] == 2:
            signed = self._shoelace(P)
            if abs(signed) <= 1e-12 * extent**2:
                raise InputError(f"{self.label}: the loop encloses no area on the baseline")
            self._sign = 1.0 if signed > 0 else -1.0
            return
        a = self._vector_area(P)
        area = float(np.linalg.norm(a))
        if area <= 1e-12 * extent**2:
            raise InputError(f"{self.label}: the loop encloses no area on the baseline")
        off = np.abs((P - P.mean(axis=0)) @ (a / area))
        if off.max() > self.planar_tol * extent:
            v = int(self.vertices[int(np.argmax(off))])
            raise InputError(
                f"{self.label}: the 3D loop is not planar on the baseline (vertex {v} is "
                f"{off.max():.3g} off its plane, more than `planar_tol`={self.planar_tol:g} "
                "times its size)"
            )

    # ------------------------------------------------------------------ kernels
    @staticmethod
    def _shoelace(P: NDArray) -> float:
        Q = P - P.mean(axis=0)
        nxt = np.roll(Q, -1, axis=0)
        return 0.5 * float(np.sum(Q[:, 0] * nxt[:, 1] - nxt[:, 0] * Q[:, 1]))

    @staticmethod
    def _vector_area(P: NDArray) -> NDArray:
        Q = P - P.mean(axis=0)
        return 0.5 * np.cross(Q, np.roll(Q, -1, axis=0)).sum(axis=0)

    def _unit_area(self, P: NDArray) -> tuple[NDArray, float]:
        a = self._vector_area(P)
        area = float(np.linalg.norm(a))
        if area <= 1e-300:
            raise self._degenerate("the loop has collapsed to zero area")
        return a / area, area

    def value(self, P: NDArray) -> NDArray:
        P = np.asarray(P, dtype=np.float64)
        if P.shape[1] == 2:
            return np.array([self._sign * self._shoelace(P)])
        return np.array([float(np.linalg.norm(self._vector_area(P)))])

    def jacobian(self, P: NDArray) -> sps.csr_array:
        P = np.asarray(P, dtype=np.float64)
        Q = P - P.mean(axis=0)
        prev, nxt = np.roll(Q, 1, axis=0), np.roll(Q, -1, axis=0)
        if P.shape[1] == 2:
            g = 0.5 * self._sign * np.stack([nxt[:, 1] - prev[:, 1], prev[:, 0] - nxt[:, 0]], 1)
        else:
            ahat, _ = self._unit_area(P)
            g = 0.5 * np.cross(ahat, prev - nxt)
        return sps.csr_array(g.reshape(1, -1))

    def hessian(self, P: NDArray, weights: NDArray) -> sps.csr_array:
        P = np.asarray(P, dtype=np.float64)
        w = float(np.asarray(weights).reshape(-1)[0])
        k, d = P.shape
        i = np.arange(k)
        j = (i + 1) % k
        if d == 2:
            # A = s/2 Σ (x_i y_j − x_j y_i): ∂²A/∂x_i∂y_j = s/2, ∂²A/∂x_j∂y_i = −s/2
            c = 0.5 * self._sign * w
            rows = np.concatenate([2 * i, 2 * j + 1, 2 * j, 2 * i + 1])
            cols = np.concatenate([2 * j + 1, 2 * i, 2 * i + 1, 2 * j])
            vals = np.concatenate([np.full(k, c), np.full(k, c), np.full(k, -c), np.full(k, -c)])
            return sps.csr_array((vals, (rows, cols)), shape=(2 * k, 2 * k))
        Q = P - P.mean(axis=0)
        ahat, area = self._unit_area(P)
        G = 0.5 * skew(np.roll(Q, 1, axis=0) - np.roll(Q, -1, axis=0))  # (k, 3, 3)
        Gf = G.transpose(1, 0, 2).reshape(3, 3 * k)  # ∂a/∂V
        proj = np.eye(3) - np.outer(ahat, ahat)
        H = Gf.T @ (proj @ Gf) / area
        S = -0.5 * skew(ahat)  # block (i, i+1) of ∇²(â·a)
        for a_, b_ in ((i, j), (j, i)):
            blk = S if a_ is i else S.T
            for r in range(3):
                for c in range(3):
                    np.add.at(H, (3 * a_ + r, 3 * b_ + c), blk[r, c])
        return sps.csr_array(w * H)

    def describe(self) -> dict[str, Any]:
        return describe_with(self, loop=self.vertices.tolist(), planar_tol=self.planar_tol)

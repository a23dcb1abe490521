r"""The leading-edge radius: the radius of the circle through three vertices.

For vertices ``a``, ``b``, ``c`` (the leading-edge vertex ``b`` and its neighbours on the loop)
with side lengths ``l_ab``, ``l_bc``, ``l_ca`` and ``q = ‖(b − a) × (c − a)‖`` (twice the triangle
area), the circumradius is

.. math::  R = \frac{l_{ab}\, l_{bc}\, l_{ca}}{2 q} .

Its derivative follows from ``dl_ab/da = (a − b)/l_ab`` (and likewise for the other sides) and
``dq/du = v × n̂``, ``dq/dv = n̂ × u`` for ``u = b − a``, ``v = c − a``, ``n̂ = (u × v)/q``
(2D points are lifted to ``z = 0``).  The second derivative is left to the default of
:class:`~shapeparam.core.parameter.ShapeParameter` (central differences of this exact jacobian).

For a NACA 4-digit section of thickness ``t`` the exact leading-edge radius is ``1.1019 t²``
(chord 1); the discrete circumradius converges to it as the spacing at the nose is refined.

Examples
--------
>>> import numpy as np
>>> r = LeadingEdgeRadius(0, 1, 2)
>>> theta = np.array([0.3, 1.1, 2.0])
>>> P = 2.0 * np.stack([np.cos(theta), np.sin(theta)], axis=1) + [5.0, -1.0]
>>> round(float(r.value(P)[0]), 12)
2.0
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from shapeparam import Geometry, ShapeParameter
from shapeparam.errors import InputError

__all__ = ["LeadingEdgeRadius"]

#: three vertices closer to a line than this (relative to their size) have no circle
COLLINEAR_RTOL = 1e-9


def _lift(P: NDArray) -> NDArray:
    """``(3, d)`` points as ``(3, 3)`` (2D gets ``z = 0``)."""
    P = np.asarray(P, dtype=np.float64)
    if P.shape[1] == 3:
        return P
    return np.hstack([P, np.zeros((P.shape[0], 3 - P.shape[1]))])


class LeadingEdgeRadius(ShapeParameter):
    """Radius of the circle through vertices ``a``, ``b``, ``c`` (a nonlinear shape parameter).

    Parameters
    ----------
    before, vertex, after : int
        The leading-edge vertex and its neighbours on either side (any order works; the circle
        is the same).
    name : str, optional

    Raises
    ------
    InputError
        Repeated vertices, or (when added to a model) three vertices on one line.
    """

    kind: ClassVar[str] = "leading-edge-radius"
    linear: ClassVar[bool] = False

    def __init__(self, before: int, vertex: int, after: int, *, name: str | None = None) -> None:
        idx = np.array([before, vertex, after])
        if np.unique(idx).size != 3:
            raise InputError(
                f"leading-edge-radius: needs three distinct vertices, got {idx.tolist()}"
            )
        super().__init__(idx, name=name)

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def at_leading_edge(cls, geometry: Geometry, *, name: str | None = None) -> LeadingEdgeRadius:
        """The parameter at the leading edge of a 2D airfoil polyline.

        The leading edge is ``geometry.metadata["leading_edge"]`` if present (airfoils from
        :func:`shapeparam.airfoil.naca4`), else the vertex of smallest x; its neighbours are
        the previous and next vertices of the (closed) polyline.
        """
        n = geometry.n_points
        le = geometry.metadata.get("leading_edge")
        le = int(np.argmin(geometry.points[:, 0])) if le is None else int(le)
        if not 0 < le < n - 1 and not geometry.closed:
            raise InputError(f"leading-edge-radius: vertex {le} is an end of the open polyline")
        return cls((le - 1) % n, le, (le + 1) % n, name=name)

    @classmethod
    def of_section(
        cls, geometry: Geometry, section: str, *, name: str | None = None
    ) -> LeadingEdgeRadius:
        """The parameter at the leading edge (smallest x) of a named vertex loop, e.g. a wing section."""
        try:
            loop = np.asarray(geometry.sections[section])
        except KeyError:
            raise InputError(
                f"leading-edge-radius: no section {section!r}; sections: "
                f"{', '.join(geometry.sections) or 'none'}"
            ) from None
        if loop.size < 3:
            raise InputError(f"leading-edge-radius: section {section!r} has fewer than 3 vertices")
        k = int(np.argmin(geometry.points[loop, 0]))
        m = loop.size
        return cls(int(loop[(k - 1) % m]), int(loop[k]), int(loop[(k + 1) % m]), name=name)

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[LeadingEdgeRadius]:
        """Instances for :mod:`shapeparam.testing`: the nose of an airfoil, a face of a surface."""
        if geometry.faces is None:
            return [cls.at_leading_edge(geometry)]
        a, b, c = (int(v) for v in geometry.faces[len(geometry.faces) // 3])
        return [cls(a, b, c)]

    # ------------------------------------------------------------------ the function
    def _bind(self, geometry: Geometry) -> None:
        P = _lift(geometry.points[self.vertices])
        size = float(np.ptp(P, axis=0).max())
        q = float(np.linalg.norm(np.cross(P[1] - P[0], P[2] - P[0])))
        if q <= COLLINEAR_RTOL * size**2:
            raise InputError(
                f"{self.label}: vertices {self.vertices.tolist()} are on one line, "
                "so no circle passes through them"
            )

    @property
    def size(self) -> int:
        return 1

    def labels(self) -> list[str]:
        return ["r"]

    def value(self, P: NDArray) -> NDArray:
        a, b, c = _lift(P)
        q = np.linalg.norm(np.cross(b - a, c - a))
        lengths = np.linalg.norm(a - b) * np.linalg.norm(b - c) * np.linalg.norm(c - a)
        return np.array([lengths / (2.0 * q)])

    def jacobian(self, P: NDArray) -> NDArray:
        d = np.asarray(P).shape[1]
        a, b, c = _lift(P)
        u, v = b - a, c - a
        n = np.cross(u, v)
        q = np.linalg.norm(n)
        nh = n / q
        lab, lbc, lca = np.linalg.norm(a - b), np.linalg.norm(b - c), np.linalg.norm(c - a)
        p = lab * lbc * lca
        # dp: each side length contributes (product of the other two) × its unit vector
        dp_a = lbc * (lca * (a - b) / lab + lab * (a - c) / lca)
        dp_b = lca * (lbc * (b - a) / lab + lab * (b - c) / lbc)
        dp_c = lab * (lca * (c - b) / lbc + lbc * (c - a) / lca)
        dq_b = np.cross(v, nh)
        dq_c = np.cross(nh, u)
        dq_a = -(dq_b + dq_c)
        grads = [
            dp / (2 * q) - p * dq / (2 * q * q)
            for dp, dq in ((dp_a, dq_a), (dp_b, dq_b), (dp_c, dq_c))
        ]
        return np.concatenate([g[:d] for g in grads])[None, :]

    def __repr__(self) -> str:
        return f"<LeadingEdgeRadius {self.name or ''} vertices={self.vertices.tolist()}>"

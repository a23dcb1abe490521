r"""Angle between two vertex-defined directions (trailing-edge wedge, dihedral of a line).

The directions are :math:`u = v_j - v_i` and :math:`w = v_l - v_k` (or a fixed vector ``w``).
The angle is :math:`\theta = \operatorname{atan2}(s, c)`, with

* 2D: :math:`s = u \times w` (scalar), :math:`c = u\cdot w` — signed, counter-clockwise from
  ``u`` to ``w``;
* 3D with an ``axis`` :math:`n`: :math:`s = n\cdot(u\times w)`, :math:`c = u^T(I - nn^T)w` — the
  signed angle between the projections on the plane normal to ``n`` (dihedral, sweep, twist);
* 3D without axis: :math:`s = |u\times w|`, :math:`c = u\cdot w` — unsigned, in :math:`[0, \pi]`,
  not differentiable where the directions are parallel, so that is refused.

Derivatives follow from those of ``s`` and ``c`` through

.. math::  \nabla\theta = \frac{c\,\nabla s - s\,\nabla c}{\rho^2}, \quad
           \nabla^2\theta = \frac{c\,\nabla^2 s - s\,\nabla^2 c}{\rho^2}
           + \frac{(s^2 - c^2)(\nabla s\nabla c^T + \nabla c\nabla s^T)
                   - 2sc\,(\nabla s\nabla s^T - \nabla c\nabla c^T)}{\rho^4},

with :math:`\rho^2 = s^2 + c^2`, and the linear map from vertices to ``(u, w)``.  Signed angles
are reported on the branch centred on their baseline value, so a target near ±π does not wrap.
Values are in radians.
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

__all__ = ["Angle"]


def _pair(pair: ArrayLike, what: str) -> tuple[int, int]:
    arr = np.asarray(pair)
    if arr.dtype.kind not in "iu" or arr.shape != (2,):
        raise InputError(
            f"angle: `{what}` must be a pair of vertex indices (from, to), got {pair!r}"
        )
    i, j = (int(x) for x in arr)
    if i == j:
        raise InputError(f"angle: `{what}` joins vertex {i} to itself; no direction")
    return i, j


def _vector(v: ArrayLike, what: str) -> NDArray:
    arr = np.asarray(v, dtype=np.float64).ravel()
    if arr.size not in (2, 3) or not np.isfinite(arr).all() or not np.any(arr):
        raise InputError(f"angle: `{what}` must be a finite non-zero 2- or 3-vector, got {v!r}")
    return arr


class Angle(NonlinearParameter):
    """The angle from direction ``u = v_j − v_i`` to ``w = v_l − v_k`` (or to a fixed vector).

    Parameters
    ----------
    first : (i, j) pair of int
        ``u`` points from vertex ``i`` to vertex ``j``.
    second : (k, l) pair of int, optional
        ``w`` points from ``k`` to ``l``.  Vertices may be shared with ``first`` (a wedge angle
        at a trailing-edge vertex: ``first=(te, up), second=(te, lo)``).
    direction : (d,) array_like, optional
        A fixed ``w`` instead of ``second`` (e.g. the horizontal, for a dihedral angle).
    axis : (3,) array_like, optional
        3D only: measure the signed angle about this axis, between the projections of ``u``
        and ``w`` on its normal plane.  Without it a 3D angle is unsigned.
    name : str, optional

    Raises
    ------
    InputError
        Bad pairs, both or neither of ``second``/``direction``, an axis in 2D, a zero-length
        direction on the baseline, or (unsigned 3D) parallel directions on the baseline.

    Examples
    --------
    >>> import numpy as np
    >>> from shapeparam.geometry import Geometry
    >>> g = Geometry([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> a = Angle((0, 1), (0, 2)); a.bind(g)
    >>> float(a.value(g.points[a.vertices])[0]) == np.pi / 2
    True
    """

    kind: ClassVar[str] = "angle"

    def __init__(
        self,
        first: ArrayLike,
        second: ArrayLike | None = None,
        *,
        direction: ArrayLike | None = None,
        axis: ArrayLike | None = None,
        name: str | None = None,
    ) -> None:
        i, j = _pair(first, "first")
        if (second is None) == (direction is None):
            raise InputError("angle: give exactly one of `second` (a vertex pair) and `direction`")
        pairs = [i, j]
        if second is not None:
            k, l_ = _pair(second, "second")
            pairs += [k, l_]
        verts, inverse = np.unique(np.array(pairs), return_inverse=True)
        super().__init__(verts, name=name)
        self.first = (i, j)
        self.second = None if second is None else (pairs[2], pairs[3])
        self.direction = None if direction is None else _vector(direction, "direction")
        self.axis = None
        if axis is not None:
            ax = _vector(axis, "axis")
            if ax.size != 3:
                raise InputError(f"angle: `axis` must be a 3-vector, got {axis!r}")
            self.axis = ax / np.linalg.norm(ax)
        self._pos = inverse  # positions in `vertices` of i, j (, k, l)
        self._ref = 0.0
        self._M: NDArray | None = None

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[Angle]:
        """Instances for the plugin test kit (a wedge, and a dihedral-like 3D angle)."""
        n = geometry.n_points
        a, b, c = 0, n // 3, (2 * n) // 3
        if geometry.dim == 2:
            return [cls((0, 3), (n - 1, n - 4)), cls((b, c), direction=(1.0, 0.0))]
        lo, hi = geometry.bounds
        mid = 0.5 * (lo + hi)
        i = geometry.nearest(mid + [0.5 * (hi[0] - lo[0]), 0, 0])
        j = geometry.nearest(mid + [0, 0.5 * (hi[1] - lo[1]), 0])
        k = geometry.nearest(mid + [0, 0, 0.5 * (hi[2] - lo[2])])
        return [
            cls((i, j), (i, k)),
            cls((i, j), (k, a if a not in (i, j, k) else c), axis=(0.0, 0.0, 1.0)),
        ]

    @property
    def size(self) -> int:
        return 1

    def labels(self) -> list[str]:
        return ["rad"]

    @property
    def signed(self) -> bool:
        """Whether the angle is signed (2D, or 3D about an axis)."""
        return self.dim == 2 or self.axis is not None

    # ------------------------------------------------------------------ binding
    def _check_rest(self, geometry: Geometry, P: NDArray) -> None:
        d = geometry.dim
        if self.axis is not None and d != 3:
            raise InputError(f"{self.label}: `axis` only applies to a 3D geometry")
        if self.direction is not None and self.direction.size != d:
            raise InputError(
                f"{self.label}: `direction` has {self.direction.size} entries for a {d}D geometry"
            )
        k = self.vertices.size
        M = np.zeros((2 * d, k * d))
        eye = np.eye(d)
        i, j = self._pos[0], self._pos[1]
        M[:d, j * d : (j + 1) * d] += eye
        M[:d, i * d : (i + 1) * d] -= eye
        if self.second is not None:
            kk, ll = self._pos[2], self._pos[3]
            M[d:, ll * d : (ll + 1) * d] += eye
            M[d:, kk * d : (kk + 1) * d] -= eye
        self._M = M
        u, w = self._directions(P)
        for vec, what in ((u, "first"), (w, "second")):
            seen = vec if self.axis is None else vec - (vec @ self.axis) * self.axis
            ref = (
                self.length_scale
                if (what == "first" or self.direction is None)
                else float(np.linalg.norm(vec))
            )
            if np.linalg.norm(seen) <= 1e-12 * ref:
                extra = " (it is parallel to `axis`)" if self.axis is not None else ""
                raise InputError(
                    f"{self.label}: the {what} direction has zero length on the baseline{extra}"
                )
        s, c = self._sin_cos(u, w)
        if not self.signed and s <= 1e-6 * np.hypot(s, c):
            raise InputError(
                f"{self.label}: the two directions are parallel on the baseline; an unsigned 3D "
                "angle is not differentiable at 0 or pi, give an `axis` for a signed angle"
            )
        self._ref = float(np.arctan2(s, c))
        if not self.signed:
            self.target_domain = TargetDomain(
                0.0,
                np.pi,
                open_lower=True,
                open_upper=True,
                reason="an unsigned 3D angle lies strictly between 0 and pi (no derivative at "
                "either end); give an `axis` for a signed angle",
            )

    # ------------------------------------------------------------------ kernels
    def _directions(self, P: NDArray) -> tuple[NDArray, NDArray]:
        y = self._M @ np.asarray(P, dtype=np.float64).reshape(-1)
        d = P.shape[1]
        u, w = y[:d], y[d:]
        if self.direction is not None:
            w = self.direction
        return u, w

    def _sc(self, u: NDArray, w: NDArray):
        """``s, c`` and their gradients ``(2d,)`` and Hessians ``(2d, 2d)`` in ``(u, w)``."""
        d = u.size
        z = np.zeros((d, d))
        if d == 2:
            s = u[0] * w[1] - u[1] * w[0]
            ds = np.array([w[1], -w[0], -u[1], u[0]])
            R = np.array([[0.0, 1.0], [-1.0, 0.0]])
            hs = np.block([[z, R], [R.T, z]])
            Pi = np.eye(2)
        elif self.axis is not None:
            n = self.axis
            s = n @ np.cross(u, w)
            ds = np.concatenate([np.cross(w, n), np.cross(n, u)])
            S = -skew(n)
            hs = np.block([[z, S], [S.T, z]])
            Pi = np.eye(3) - np.outer(n, n)
        else:
            q = np.cross(u, w)
            s = float(np.linalg.norm(q))
            if s <= 1e-14 * np.linalg.norm(u) * np.linalg.norm(w):
                raise self._degenerate(
                    "the two directions have become parallel; the unsigned "
                    "angle is not differentiable there (give an `axis`)"
                )
            qh = q / s
            Q = np.concatenate([-skew(w), skew(u)], axis=1)  # ∂q/∂(u, w)
            ds = Q.T @ qh
            S = -skew(qh)
            hs = Q.T @ (np.eye(3) - np.outer(qh, qh)) @ Q / s + np.block([[z, S], [S.T, z]])
            Pi = np.eye(3)
        c = u @ Pi @ w
        dc = np.concatenate([Pi @ w, Pi @ u])
        hc = np.block([[z, Pi], [Pi, z]])
        return float(s), float(c), ds, dc, hs, hc

    def _theta_derivatives(self, P: NDArray, order: int):
        u, w = self._directions(P)
        s, c, ds, dc, hs, hc = self._sc(u, w)
        rho2 = s * s + c * c
        if rho2 <= 1e-300:
            raise self._degenerate("a direction has zero length; the angle is undefined")
        grad = (c * ds - s * dc) / rho2
        if order == 1:
            return grad, None
        H = (c * hs - s * hc) / rho2
        H += (
            (s * s - c * c) * (np.outer(ds, dc) + np.outer(dc, ds))
            - 2 * s * c * (np.outer(ds, ds) - np.outer(dc, dc))
        ) / rho2**2
        return grad, H

    def _sin_cos(self, u: NDArray, w: NDArray) -> tuple[float, float]:
        """``s, c`` with ``θ = atan2(s, c)`` (see the module docstring)."""
        if u.size == 2:
            return float(u[0] * w[1] - u[1] * w[0]), float(u @ w)
        if self.axis is not None:
            n = self.axis
            return float(n @ np.cross(u, w)), float(u @ w - (u @ n) * (w @ n))
        return float(np.linalg.norm(np.cross(u, w))), float(u @ w)

    def value(self, P: NDArray) -> NDArray:
        theta = float(np.arctan2(*self._sin_cos(*self._directions(P))))
        if self.signed:
            theta = self._ref + float(np.mod(theta - self._ref + np.pi, 2 * np.pi) - np.pi)
        return np.array([theta])

    def jacobian(self, P: NDArray) -> sps.csr_array:
        grad, _ = self._theta_derivatives(P, 1)
        return sps.csr_array((grad @ self._M)[None, :])

    def hessian(self, P: NDArray, weights: NDArray) -> sps.csr_array:
        _, H = self._theta_derivatives(P, 2)  # a fixed `direction` has zero rows in M
        w = float(np.asarray(weights).reshape(-1)[0])
        return sps.csr_array(w * (self._M.T @ H @ self._M))

    def describe(self) -> dict[str, Any]:
        extra: dict[str, Any] = {"first": list(self.first)}
        if self.second is not None:
            extra["second"] = list(self.second)
        if self.direction is not None:
            extra["direction"] = self.direction.tolist()
        if self.axis is not None:
            extra["axis"] = self.axis.tolist()
        return describe_with(self, **extra)

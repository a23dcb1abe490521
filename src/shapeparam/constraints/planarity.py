r"""Planarity of a set of 3D vertices (a wing section stays planar while it moves).

Three *anchor* vertices ``a, b, c`` of the set, chosen on the baseline to span the largest
triangle, define the plane: :math:`N = (b - a)\times(c - a)`, :math:`\hat n = N/|N|`.  The
residuals are the signed distances of the other vertices from it,

.. math::  r_i = \hat n \cdot (p_i - a),

``k − 3`` values for ``k`` vertices, vanishing exactly when the set is planar (target 0; a scalar
target is broadcast).  The plane itself may move and turn; to hold a section *in its baseline
plane* use the linear parameters instead (a :class:`~shapeparam.constraints.linear.
LinearConstraint` on the normal components).

For a weighted sum :math:`h = \hat n\cdot q`, :math:`q = \sum_i w_i (p_i - a)`, with
:math:`\nu = |N|` and :math:`\Pi = I - \hat n\hat n^T`:

.. math::  \frac{\partial h}{\partial N} = \frac{\Pi q}{\nu},\quad
           \frac{\partial^2 h}{\partial N\,\partial q} = \frac{\Pi}{\nu},\quad
           \frac{\partial^2 h}{\partial N^2} = -\frac{q\hat n^T + \hat n q^T
           + (q\cdot\hat n)(I - 3\hat n\hat n^T)}{\nu^2},

chained with :math:`\partial N/\partial(a, b, c) = [\,[c-b]_\times, [a-c]_\times, [b-a]_\times]`
and the bilinear second derivative of :math:`\mu\cdot N`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry
from ._common import ResidualParameter, describe_with, skew

__all__ = ["Planarity", "anchor_triangle"]


def anchor_triangle(P: NDArray) -> tuple[int, int, int]:
    """Three rows of ``P`` ``(k, 3)`` spanning a large triangle (greedy, ``O(k)``)."""
    c0 = P.mean(axis=0)
    a = int(np.argmax(((P - c0) ** 2).sum(axis=1)))
    b = int(np.argmax(((P - P[a]) ** 2).sum(axis=1)))
    c = int(np.argmax((np.cross(P[b] - P[a], P - P[a]) ** 2).sum(axis=1)))
    return a, b, c


class Planarity(ResidualParameter):
    """Distances of a vertex set from the plane through three of its vertices.

    Parameters
    ----------
    vertices : (k,) array_like of int
        At least 4 distinct vertices (e.g. ``geometry.sections["tip"]``).
    name : str, optional

    Raises
    ------
    InputError
        Fewer than 4 or repeated vertices, a 2D geometry, or vertices that are all on one line
        on the baseline (no plane).
    """

    kind: ClassVar[str] = "planarity"

    def __init__(self, vertices: ArrayLike, *, name: str | None = None) -> None:
        super().__init__(vertices, name=name)
        k = self.vertices.size
        if k < 4:
            raise InputError(f"{self.label}: needs at least 4 vertices, got {k}")
        if np.unique(self.vertices).size != k:
            raise InputError(f"{self.label}: repeated vertex in `vertices`")
        self._anchors: tuple[int, int, int] | None = None
        self._others: NDArray | None = None

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[Planarity]:
        """Instances for the plugin test kit (3D only)."""
        if geometry.dim != 3:
            return []
        n = geometry.n_points
        return [cls([0, n // 5, (2 * n) // 5, (3 * n) // 5, (4 * n) // 5])]

    @property
    def size(self) -> int:
        return self.vertices.size - 3

    @property
    def anchors(self) -> list[int]:
        """The three vertices (global indices) that define the plane."""
        if self._anchors is None:
            raise InputError(f"{self.label} is not bound to a geometry yet (add it to a model)")
        return [int(self.vertices[i]) for i in self._anchors]

    def labels(self) -> list[str]:
        if self._others is None:
            raise InputError(f"{self.label} is not bound to a geometry yet (add it to a model)")
        return [f"v{int(self.vertices[i])}" for i in self._others]

    def _check_rest(self, geometry: Geometry, P: NDArray) -> None:
        self._require_dim(geometry, (3,))
        a, b, c = anchor_triangle(P)
        N = np.cross(P[b] - P[a], P[c] - P[a])
        extent = float(np.max(P.max(axis=0) - P.min(axis=0)))
        if len({a, b, c}) < 3 or np.linalg.norm(N) <= 1e-10 * extent**2:
            raise InputError(
                f"{self.label}: the vertices are collinear on the baseline; they span no plane"
            )
        self._anchors = (a, b, c)
        self._others = np.setdiff1d(np.arange(self.vertices.size), [a, b, c])

    def _plane(self, P: NDArray) -> tuple[NDArray, NDArray, float]:
        P = np.asarray(P, dtype=np.float64)
        a, b, c = (P[i] for i in self._anchors)
        N = np.cross(b - a, c - a)
        nu = float(np.linalg.norm(N))
        if nu <= 1e-300:
            raise self._degenerate("the anchor vertices have become collinear; no plane")
        return P, N / nu, nu

    def value(self, P: NDArray) -> NDArray:
        P, n, _ = self._plane(P)
        return (P[self._others] - P[self._anchors[0]]) @ n

    def _G(self, P: NDArray) -> NDArray:
        """``∂N/∂(a, b, c)`` ``(3, 9)``."""
        a, b, c = (P[i] for i in self._anchors)
        return np.concatenate([skew(c - b), skew(a - c), skew(b - a)], axis=1)

    def _anchor_cols(self) -> NDArray:
        return (np.array(self._anchors)[:, None] * 3 + np.arange(3)).ravel()

    def jacobian(self, P: NDArray) -> sps.csr_array:
        P, n, nu = self._plane(P)
        a = self._anchors[0]
        Q = P[self._others] - P[a]  # (r, 3)
        r = Q.shape[0]
        Pi = np.eye(3) - np.outer(n, n)
        mu = Q @ Pi / nu  # (r, 3): ∂r_i/∂N
        ga = mu @ self._G(P)  # (r, 9) through N
        ga[:, 0:3] -= n  # through q = p_i − a
        rows = np.concatenate([np.repeat(np.arange(r), 3), np.repeat(np.arange(r), 9)])
        cols = np.concatenate(
            [(self._others[:, None] * 3 + np.arange(3)).ravel(), np.tile(self._anchor_cols(), r)]
        )
        vals = np.concatenate([np.tile(n, r), ga.ravel()])
        return sps.csr_array((vals, (rows, cols)), shape=(r, 3 * self.vertices.size))

    def hessian(self, P: NDArray, weights: NDArray) -> sps.csr_array:
        P, n, nu = self._plane(P)
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
        k = self.vertices.size
        a = self._anchors[0]
        q = w @ (P[self._others] - P[a])
        Pi = np.eye(3) - np.outer(n, n)
        mu = Pi @ q / nu
        qn = float(q @ n)
        HNN = -(np.outer(q, n) + np.outer(n, q) + qn * (np.eye(3) - 3 * np.outer(n, n))) / nu**2
        HNq = Pi / nu
        # ∂N/∂V (3, 3k) and ∂q/∂V (3, 3k)
        G = np.zeros((3, 3 * k))
        G[:, self._anchor_cols()] = self._G(P)
        Qm = np.zeros((3, 3 * k))
        for i, wi in zip(self._others, w):
            Qm[:, 3 * i : 3 * i + 3] += wi * np.eye(3)
        Qm[:, 3 * a : 3 * a + 3] -= w.sum() * np.eye(3)
        Gs, Qs = sps.csr_array(G), sps.csr_array(Qm)
        H = Gs.T @ sps.csr_array(HNN @ G + HNq @ Qm) + Qs.T @ sps.csr_array(HNq @ G)
        # second derivative of μ·N (μ fixed): blocks −[μ]× at (a,b), (b,c), (c,a)
        S = -skew(mu)
        ia, ib, ic = self._anchors
        rows, cols, vals = [], [], []
        for p, qq in ((ia, ib), (ib, ic), (ic, ia)):
            for blk, (x, y) in ((S, (p, qq)), (S.T, (qq, p))):
                rr, cc = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
                rows.append((3 * x + rr).ravel())
                cols.append((3 * y + cc).ravel())
                vals.append(blk.ravel())
        H = H + sps.csr_array(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(3 * k, 3 * k),
        )
        return sps.csr_array(H)

    def describe(self) -> dict[str, Any]:
        return describe_with(self, vertices=self.vertices.tolist())

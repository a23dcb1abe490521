r"""Collinearity of a chain of vertices (a straight leading or trailing edge).

The chain :math:`v_0, v_1, \dots, v_{k-1}` is straight when every interior vertex lies on the
line through the end vertices.  With :math:`L = v_{k-1} - v_0` and :math:`d_i = v_i - v_0`, the
residuals are the offsets of the interior vertices from that line:

* 2D — one per interior vertex, the signed distance :math:`r_i = (L \times d_i)/|L|`;
* 3D — two per interior vertex, the perpendicular offset :math:`\Pi d_i`,
  :math:`\Pi = I - LL^T/L^TL`, in a frame :math:`(n_1, n_2)` normal to the *baseline* line:
  :math:`r_i = [n_1\; n_2]^T \Pi d_i`.

So the parameter has ``(k − 2)`` values in 2D and ``2 (k − 2)`` in 3D, and **target 0** (a scalar
target is broadcast) asks for a straight chain; they vanish exactly when the chain is straight.
Each residual is a length, well conditioned whatever the number of vertices.  In 3D
:math:`|r_i| = |\Pi d_i| \cos\phi` at worst, with :math:`\phi` the angle the line has turned from
its baseline direction; beyond 87° the frame is refused (rebase the model).  Nonzero targets
prescribe the offsets (a bowed edge) in the same frame.

For a weighted sum :math:`\omega \cdot \Pi d` (3D) with :math:`\alpha = \omega\cdot L`,
:math:`\beta = L\cdot d`, :math:`s = L\cdot L`, the Hessian blocks in ``(d, L)`` are
:math:`H_{dd} = 0`, :math:`H_{dL} = -(\alpha I + L\omega^T)/s + 2\alpha LL^T/s^2` and
:math:`H_{LL} = -\nabla^2_L(\alpha\beta/s)`; they are mapped to the vertices by
:math:`d = v_i - v_0`, :math:`L = v_{k-1} - v_0`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry
from ._common import ResidualParameter, assemble_blocks, describe_with

__all__ = ["Collinearity", "normal_frame"]

#: refuse the 3D frame once the line has turned this close to 90° from its baseline direction
MIN_COS = 0.05


def normal_frame(e: NDArray) -> NDArray:
    """Two orthonormal vectors ``(3, 2)`` normal to the unit vector ``e`` ``(3,)``."""
    helper = np.eye(3)[int(np.argmin(np.abs(e)))]
    n1 = helper - (helper @ e) * e
    n1 /= np.linalg.norm(n1)
    return np.stack([n1, np.cross(e, n1)], axis=1)


class Collinearity(ResidualParameter):
    """Straightness of a chain of vertices: offsets of its interior vertices from the end line.

    Parameters
    ----------
    chain : (k,) array_like of int
        At least 3 distinct vertices, in order along the edge; the ends define the line.
    name : str, optional

    Notes
    -----
    Add it with ``target=0`` to make the chain straight (the default target, the current
    offsets, keeps the chain as it is).

    Raises
    ------
    InputError
        Fewer than 3 or repeated vertices, or end vertices that coincide on the baseline.

    Examples
    --------
    >>> import numpy as np
    >>> from shapeparam.geometry import Geometry
    >>> g = Geometry([[0.0, 0.0], [1.0, 0.1], [2.0, 0.0]])
    >>> c = Collinearity([0, 1, 2]); c.bind(g)
    >>> c.value(g.points)
    array([0.1])
    """

    kind: ClassVar[str] = "collinearity"

    def __init__(self, chain: ArrayLike, *, name: str | None = None) -> None:
        super().__init__(chain, name=name)
        k = self.vertices.size
        if k < 3:
            raise InputError(f"{self.label}: a chain needs at least 3 vertices, got {k}")
        if np.unique(self.vertices).size != k:
            raise InputError(f"{self.label}: repeated vertex in `chain`")
        self._frame: NDArray | None = None  # (3, 2), 3D
        self._e0: NDArray | None = None

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[Collinearity]:
        """Instances for the plugin test kit: a few chains of scattered vertices."""
        n = geometry.n_points
        return [cls([0, n // 4, n // 2]), cls([1, n // 5, n // 3, (3 * n) // 5])]

    @property
    def size(self) -> int:
        return (self.vertices.size - 2) * (self._require_bound() - 1)

    def labels(self) -> list[str]:
        inner = self.vertices[1:-1].tolist()
        if self._require_bound() == 2:
            return [f"v{v}" for v in inner]
        return [f"v{v}.{n}" for v in inner for n in ("n1", "n2")]

    def _check_rest(self, geometry: Geometry, P: NDArray) -> None:
        self._require_dim(geometry, (2, 3))
        L = P[-1] - P[0]
        ell = float(np.linalg.norm(L))
        if ell <= 1e-12 * self.length_scale:
            a, b = int(self.vertices[0]), int(self.vertices[-1])
            raise InputError(
                f"{self.label}: the end vertices {a} and {b} coincide on the "
                "baseline; there is no line"
            )
        if geometry.dim == 3:
            self._e0 = L / ell
            self._frame = normal_frame(self._e0)

    # ------------------------------------------------------------------ kernels
    def _parts(self, P: NDArray) -> tuple[NDArray, NDArray, float]:
        P = np.asarray(P, dtype=np.float64)
        L = P[-1] - P[0]
        s = float(L @ L)
        if s <= 1e-300:
            raise self._degenerate("the end vertices coincide; the line is undefined")
        if P.shape[1] == 3 and (L @ self._e0) <= MIN_COS * np.sqrt(s):
            raise self._degenerate(
                "the line has turned nearly 90 degrees from its baseline "
                "direction; rebase the model to re-frame it"
            )
        return P[1:-1] - P[0], L, s

    def value(self, P: NDArray) -> NDArray:
        D, L, s = self._parts(P)
        if P.shape[1] == 2:
            return (L[0] * D[:, 1] - L[1] * D[:, 0]) / np.sqrt(s)
        perp = D - np.outer(D @ L, L) / s
        return (perp @ self._frame).reshape(-1)

    def _to_vertices(self, gd: NDArray, gL: NDArray) -> NDArray:
        """Per-row gradients in (d_i, L) ``(r, d)`` each → ``(r, 3, d)`` on (v_0, v_i, v_last)."""
        return np.stack([-gd - gL, gd, gL], axis=1)

    def _elements(self) -> NDArray:
        k = self.vertices.size
        inner = np.arange(1, k - 1)
        return np.stack([np.zeros_like(inner), inner, np.full_like(inner, k - 1)], axis=1)

    def jacobian(self, P: NDArray) -> sps.csr_array:
        D, L, s = self._parts(P)
        m, d = D.shape
        ell = np.sqrt(s)
        if d == 2:
            c = L[0] * D[:, 1] - L[1] * D[:, 0]
            gd = np.broadcast_to(np.array([-L[1], L[0]]) / ell, (m, 2))
            gL = -np.stack([-D[:, 1], D[:, 0]], axis=1) / ell - np.outer(c, L) / ell**3
            elems = self._elements()
        else:
            beta = D @ L  # (m,)
            N = self._frame  # (3, 2)
            nL = N.T @ L  # (2,)
            Pi = np.eye(3) - np.outer(L, L) / s
            gd = np.repeat((N.T @ Pi)[None], m, axis=0).reshape(2 * m, 3)
            gL = (
                -beta[:, None, None] / s * N.T[None]
                - nL[None, :, None] * D[:, None, :] / s
                + 2 * beta[:, None, None] * nL[None, :, None] * L[None, None, :] / s**2
            )
            gL = gL.reshape(2 * m, 3)
            elems = np.repeat(self._elements(), 2, axis=0)
        g = self._to_vertices(gd, gL)  # (rows, 3, d)
        rows = np.repeat(np.arange(g.shape[0]), 3 * d)
        cols = (elems[:, :, None] * d + np.arange(d)).ravel()
        return sps.csr_array((g.ravel(), (rows, cols)), shape=(g.shape[0], self.vertices.size * d))

    def hessian(self, P: NDArray, weights: NDArray) -> sps.csr_array:
        D, L, s = self._parts(P)
        m, d = D.shape
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
        eye = np.eye(d)
        LL = np.outer(L, L)
        if d == 2:
            ell = np.sqrt(s)
            c = L[0] * D[:, 1] - L[1] * D[:, 0]
            Lp = np.array([-L[1], L[0]])
            Dp = np.stack([-D[:, 1], D[:, 0]], axis=1)
            Rp = np.array([[0.0, -1.0], [1.0, 0.0]])
            HdL = np.broadcast_to(Rp / ell - np.outer(Lp, L) / ell**3, (m, 2, 2))
            HLL = (
                (Dp[:, :, None] * L[None, None, :] + L[None, :, None] * Dp[:, None, :]) / ell**3
                - c[:, None, None] * eye / ell**3
                + 3 * c[:, None, None] * LL / ell**5
            )
            HdL = w[:, None, None] * HdL
            HLL = w[:, None, None] * HLL
        else:
            om = w.reshape(m, 2) @ self._frame.T  # (m, 3) weighted frame vectors
            alpha = om @ L
            beta = D @ L
            a3, b3 = alpha[:, None, None], beta[:, None, None]
            HdL = -(a3 * eye + L[None, :, None] * om[:, None, :]) / s + 2 * a3 * LL / s**2
            X = b3 * om[:, :, None] + a3 * D[:, :, None]  # (m, 3, 1): βω + αd
            Xv = X[..., 0]
            HLL = -(
                (om[:, :, None] * D[:, None, :] + D[:, :, None] * om[:, None, :]) / s
                - 2 * Xv[:, :, None] * L[None, None, :] / s**2
                - 2 * L[None, :, None] * Xv[:, None, :] / s**2
                - 2 * a3 * b3 * eye / s**2
                + 8 * a3 * b3 * LL / s**3
            )
        Z = np.zeros((m, d, d))
        Hy = np.concatenate(
            [
                np.concatenate([Z, HdL], axis=2),
                np.concatenate([HdL.transpose(0, 2, 1), HLL], axis=2),
            ],
            axis=1,
        )
        M = np.block([[-eye, eye, 0 * eye], [-eye, 0 * eye, eye]])  # (a, p, b) -> (d, L)
        blocks = np.einsum("ki,mkl,lj->mij", M, Hy, M)
        return assemble_blocks(self._elements(), blocks, self.vertices.size)

    def describe(self) -> dict[str, Any]:
        return describe_with(self, chain=self.vertices.tolist())

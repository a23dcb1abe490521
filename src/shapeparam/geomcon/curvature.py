r"""Leading-edge radius and section curvature, from the circle through three points.

The radius of the circle through ``p0, p1, p2`` is the inverse of the Menger curvature
``κ = 2 |u × v| / (|u| |v| |w|)`` (:func:`~shapeparam.geomcon.kernels.menger`).

* :class:`LeadingEdgeRadius` — per span station, the circle through the leading-edge hit (a
  line from the leading reference point against the chord direction) and the upper and lower
  hits through the same point along the thickness direction (pyGeo's
  ``addLERadiusConstraints``).
* :class:`SectionCurvature` — the discrete curvature of a vertex chain (an airfoil, a wing
  section loop): per interior vertex, or its integral ``Σ κ_i² h_i`` with ``h_i`` half the
  length of the two adjacent edges.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry
from .base import GeometricConstraint, selection
from .kernels import menger, scatter
from .raycast import hit_matrix
from .thickness import _direction, stations

__all__ = ["LeadingEdgeRadius", "SectionCurvature"]


class LeadingEdgeRadius(GeometricConstraint):
    """Leading-edge radius at ``n_span`` stations.

    Parameters
    ----------
    geometry : Geometry
    leading, trailing : (k, d) array_like
        Reference lines; the leading one slightly *inside* the leading edge (so that lines
        through it meet the surface above, below and ahead).
    n_span : int
    direction : (d,) array_like, optional
        Thickness direction (default the last axis).
    scaled : bool
        Relative to the baseline (default True).
    source : str
    """

    def __init__(
        self,
        geometry: Geometry,
        leading: ArrayLike,
        trailing: ArrayLike,
        *,
        n_span: int = 1,
        direction: ArrayLike | None = None,
        scaled: bool = True,
        source: str = "surface",
    ) -> None:
        super().__init__(scaled=scaled)
        dim = geometry.dim
        d = _direction(direction, dim)
        _, le, te = stations(leading, trailing, n_chord=1, n_span=n_span, dim=dim)
        blocks = []
        for j in range(le.shape[0]):
            chord = te[j] - le[j]
            if np.linalg.norm(chord) == 0:
                raise InputError(f"span station {j}: leading and trailing points coincide")
            S_le, _ = hit_matrix(
                geometry, le[j], chord, side="backward", what=f"leading-edge station {j} (ahead)"
            )
            S_ul, _ = hit_matrix(geometry, le[j], d, side="both", what=f"leading-edge station {j}")
            blocks.append(sps.vstack([S_ul[[0]], S_le, S_ul[[1]]]))
        self.n_span = le.shape[0]
        self.sources = [(source, sps.csr_array(sps.vstack(blocks, format="csr")))]

    @property
    def size(self) -> int:
        return self.n_span

    def labels(self) -> list[str]:
        return [f"s{j}" for j in range(self.n_span)]

    def _triples(self) -> NDArray:
        return np.arange(3 * self.n_span).reshape(-1, 3)

    def raw_value(self, P: NDArray) -> NDArray:
        t = self._triples()
        return 1.0 / menger(P[t[:, 0]], P[t[:, 1]], P[t[:, 2]])[0]

    def raw_jacobian(self, P: NDArray) -> sps.csr_array:
        t = self._triples()
        k, g = menger(P[t[:, 0]], P[t[:, 1]], P[t[:, 2]])
        return scatter(-g / (k**2)[:, None, None], t, P.shape[0])


class SectionCurvature(GeometricConstraint):
    """Discrete curvature along a chain of surface vertices.

    Parameters
    ----------
    geometry : Geometry
    vertices : (k,) array_like of int
        The chain, in order (e.g. ``geometry.sections["station-3"]`` or all vertices of an
        airfoil).
    closed : bool
        Whether the chain is a loop.
    aggregate : {"none", "integral"}
        Per-vertex curvature ``κ_i`` (``k - 2`` values, ``k`` for a loop) or one value
        ``Σ κ_i² h_i``.
    scaled : bool
    source : str
    """

    def __init__(
        self,
        geometry: Geometry,
        vertices: ArrayLike,
        *,
        closed: bool = False,
        aggregate: str = "none",
        scaled: bool = False,
        source: str = "surface",
    ) -> None:
        super().__init__(scaled=scaled)
        if aggregate not in ("none", "integral"):
            raise InputError(f"`aggregate` must be 'none' or 'integral', got {aggregate!r}")
        v = np.asarray(vertices, dtype=np.int64).reshape(-1)
        if v.size < 3:
            raise InputError("a section needs at least 3 vertices")
        self.sources = [(source, selection(v, geometry.n_points))]
        k = v.size
        mid = np.arange(k) if closed else np.arange(1, k - 1)
        self._t = np.stack([(mid - 1) % k, mid, (mid + 1) % k], axis=1)
        self.aggregate = aggregate

    @property
    def size(self) -> int:
        return 1 if self.aggregate == "integral" else int(self._t.shape[0])

    def _parts(self, P: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        t = self._t
        p0, p1, p2 = P[t[:, 0]], P[t[:, 1]], P[t[:, 2]]
        k, gk = menger(p0, p1, p2)
        u, w = p1 - p0, p2 - p1
        lu, lw = np.linalg.norm(u, axis=1), np.linalg.norm(w, axis=1)
        h = 0.5 * (lu + lw)
        uh, wh = u / lu[:, None], w / lw[:, None]
        gh = 0.5 * np.stack([-uh, uh - wh, wh], axis=1)
        return k, gk, h, gh

    def raw_value(self, P: NDArray) -> NDArray:
        k, _, h, _ = self._parts(P)
        return np.array([np.sum(k**2 * h)]) if self.aggregate == "integral" else k

    def raw_jacobian(self, P: NDArray) -> sps.csr_array:
        k, gk, h, gh = self._parts(P)
        if self.aggregate == "none":
            return scatter(gk, self._t, P.shape[0])
        g = 2.0 * (k * h)[:, None, None] * gk + (k**2)[:, None, None] * gh
        return scatter(g, self._t, P.shape[0], row=np.zeros(len(k), dtype=np.int64), n_rows=1)

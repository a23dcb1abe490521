r"""Thickness, thickness-to-chord and lofted volume on a grid of chord/span stations.

Stations lie on a grid between a *leading* and a *trailing* reference line (pyGeo's ``leList``
and ``teList``; a point each in 2D): ``n_span`` stations along the lines, ``n_chord`` between
them.  Through each station a line along ``direction`` (default the thickness axis, ``y`` in 2D,
``z`` in 3D) meets the surface above and below (:func:`~shapeparam.geomcon.raycast.hit_matrix`);
the two hits are fixed barycentric combinations of surface vertices, carried by the deformation.

* :class:`Thickness` — ``t_s = ‖u_s − l_s‖`` per station.
* :class:`ThicknessToChord` — ``t_s / c`` with the chord ``c = ‖LE − TE‖`` between the surface
  hits of the chord line ahead of and behind the reference points at that span station.
* :class:`LoftedVolume` — the volume (area in 2D) of the cells spanned by the station pairs:
  hexahedra with triangulated faces in 3D, quadrilaterals in 2D (pyGeo's ``addVolumeConstraint``).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry
from .base import GeometricConstraint
from .kernels import distance, scatter, signed_area, signed_volume
from .raycast import hit_matrix

__all__ = ["LoftedVolume", "Thickness", "ThicknessToChord", "stations"]

# Outward-oriented triangles of a unit cube: corners 0-3 the lower ring (l00, l10, l11, l01),
# 4-7 the upper ring (u00, u10, u11, u01).
_HEX_TRIS = np.array(
    [
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ]
)


def _polyline(points: ArrayLike, dim: int, name: str) -> NDArray:
    arr = np.asarray(points, dtype=np.float64)
    arr = arr.reshape(1, -1) if arr.ndim == 1 else arr
    if arr.ndim != 2 or arr.shape[1] != dim or not np.isfinite(arr).all():
        raise InputError(f"`{name}` must be finite {dim}D points, got shape {np.shape(points)}")
    return arr


def _along(line: NDArray, s: NDArray) -> NDArray:
    if len(line) == 1:
        return np.repeat(line, s.size, axis=0)
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(seg)]) / max(seg.sum(), 1e-300)
    return np.stack([np.interp(s, u, line[:, j]) for j in range(line.shape[1])], axis=1)


def stations(
    leading: ArrayLike, trailing: ArrayLike, *, n_chord: int, n_span: int = 1, dim: int = 3
) -> tuple[NDArray, NDArray, NDArray]:
    """The station grid.

    Parameters
    ----------
    leading, trailing : (k, d) array_like
        Reference polylines (one point each for a single span station, and in 2D).
    n_chord, n_span : int
        Stations per span station and span stations (``n_span`` needs polylines of ≥ 2
        points when > 1).
    dim : int

    Returns
    -------
    grid : (n_span * n_chord, d) ndarray
        Span major.
    le, te : (n_span, d) ndarray
        Reference points of each span station.
    """
    n_chord, n_span = int(n_chord), int(n_span)
    if n_chord < 1 or n_span < 1:
        raise InputError(f"`n_chord` and `n_span` must be >= 1, got {n_chord}, {n_span}")
    le = _polyline(leading, dim, "leading")
    te = _polyline(trailing, dim, "trailing")
    if n_span > 1 and (len(le) < 2 or len(te) < 2):
        raise InputError("`n_span` > 1 needs leading and trailing polylines of >= 2 points")
    s = np.linspace(0.0, 1.0, n_span) if n_span > 1 else np.zeros(1)
    L, T = _along(le, s), _along(te, s)
    c = np.linspace(0.0, 1.0, n_chord) if n_chord > 1 else np.array([0.5])
    grid = L[:, None, :] + c[None, :, None] * (T - L)[:, None, :]
    return grid.reshape(-1, dim), L, T


def _direction(direction: ArrayLike | None, dim: int) -> NDArray:
    if direction is None:
        d = np.zeros(dim)
        d[-1] = 1.0
        return d
    d = np.asarray(direction, dtype=np.float64).reshape(-1)
    if d.size != dim or not np.isfinite(d).all() or np.linalg.norm(d) == 0:
        raise InputError(f"`direction` must be a nonzero {dim}D vector, got {direction!r}")
    return d / np.linalg.norm(d)


class _StationConstraint(GeometricConstraint):
    """Shared set-up: the station grid and the up/down hits on the surface."""

    def __init__(
        self,
        geometry: Geometry,
        leading: ArrayLike,
        trailing: ArrayLike,
        *,
        n_chord: int,
        n_span: int = 1,
        direction: ArrayLike | None = None,
        scaled: bool = True,
        source: str = "surface",
    ) -> None:
        super().__init__(scaled=scaled)
        if not isinstance(geometry, Geometry):
            raise InputError(f"`geometry` must be a Geometry, got {type(geometry)!r}")
        dim = geometry.dim
        self.direction = _direction(direction, dim)
        self.grid, self.le, self.te = stations(
            leading, trailing, n_chord=n_chord, n_span=n_span, dim=dim
        )
        self.n_chord, self.n_span = int(n_chord), int(n_span)
        S, self.hits = hit_matrix(geometry, self.grid, self.direction, what="station")
        self.sources = [(source, S)]
        self.geometry = geometry
        self.source = source

    @property
    def n_stations(self) -> int:
        """Number of stations ``n_span * n_chord``."""
        return int(self.grid.shape[0])

    def labels(self) -> list[str]:
        return [f"s{j}c{i}" for j in range(self.n_span) for i in range(self.n_chord)]

    def _pairs(self, P: NDArray) -> tuple[NDArray, NDArray]:
        m = self.n_stations
        return P[0 : 2 * m : 2], P[1 : 2 * m : 2]


class Thickness(_StationConstraint):
    """Thickness at each station, measured along ``direction`` (pyGeo's
    ``addThicknessConstraints1D/2D``).

    Parameters
    ----------
    geometry : Geometry
        The baseline surface the stations are projected onto.
    leading, trailing : (k, d) array_like
        Reference lines (inside the surface, so that lines through the stations meet it above
        and below).
    n_chord, n_span : int
    direction : (d,) array_like, optional
        Projection direction; default the last axis.
    scaled : bool
        Values relative to the baseline (default True, as pyGeo).
    source : str
        Point set the stations are projected onto (default the model surface).

    Raises
    ------
    InputError
        A station whose line misses the surface (the message names it).
    """

    @property
    def size(self) -> int:
        return self.n_stations

    def raw_value(self, P: NDArray) -> NDArray:
        up, lo = self._pairs(P)
        return distance(up, lo)[0]

    def raw_jacobian(self, P: NDArray) -> sps.csr_array:
        up, lo = self._pairs(P)
        m = self.n_stations
        _, g = distance(up, lo)
        idx = np.stack([2 * np.arange(m), 2 * np.arange(m) + 1], axis=1)
        return scatter(g, idx, P.shape[0])


class ThicknessToChord(_StationConstraint):
    """Thickness over chord at each station.  The chord is the distance between the leading
    and trailing edges of the span station: the surface hits of the chord line (leading to
    trailing reference point) ahead of the leading and behind the trailing reference point.

    Parameters are those of :class:`Thickness` (``scaled`` defaults to False here: a ``t/c``
    bound is usually absolute).
    """

    def __init__(
        self,
        geometry: Geometry,
        leading: ArrayLike,
        trailing: ArrayLike,
        *,
        n_chord: int,
        n_span: int = 1,
        direction: ArrayLike | None = None,
        scaled: bool = False,
        source: str = "surface",
    ) -> None:
        super().__init__(
            geometry,
            leading,
            trailing,
            n_chord=n_chord,
            n_span=n_span,
            direction=direction,
            scaled=scaled,
            source=source,
        )
        les, tes = [], []
        for j in range(self.n_span):
            chord = self.te[j] - self.le[j]
            les.append(
                hit_matrix(
                    geometry, self.le[j], chord, side="backward", what=f"leading-edge point {j}"
                )[0]
            )
            tes.append(
                hit_matrix(
                    geometry, self.te[j], chord, side="forward", what=f"trailing-edge point {j}"
                )[0]
            )
        S = self.sources[0][1]
        self.sources = [(source, sps.csr_array(sps.vstack([S, *les, *tes], format="csr")))]

    @property
    def size(self) -> int:
        return self.n_stations

    def _ends(self, P: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        m, ns = self.n_stations, self.n_span
        span = np.repeat(np.arange(ns), self.n_chord)
        return 2 * m + span, 2 * m + ns + span, span

    def raw_value(self, P: NDArray) -> NDArray:
        up, lo = self._pairs(P)
        i_le, i_te, _ = self._ends(P)
        return distance(up, lo)[0] / distance(P[i_le], P[i_te])[0]

    def raw_jacobian(self, P: NDArray) -> sps.csr_array:
        up, lo = self._pairs(P)
        m = self.n_stations
        i_le, i_te, _ = self._ends(P)
        t, gt = distance(up, lo)
        c, gc = distance(P[i_le], P[i_te])
        g = np.concatenate([gt / c[:, None, None], -(t / c**2)[:, None, None] * gc], axis=1)
        idx = np.stack([2 * np.arange(m), 2 * np.arange(m) + 1, i_le, i_te], axis=1)
        return scatter(g, idx, P.shape[0])


class LoftedVolume(_StationConstraint):
    """Volume enclosed by the station grid (area in 2D): the cells between consecutive
    stations, each bounded by the upper and lower hits (pyGeo's ``addVolumeConstraint``).

    Needs ``n_chord >= 2`` (and ``n_span >= 2`` in 3D).  Parameters as :class:`Thickness`.
    """

    def __init__(
        self,
        geometry: Geometry,
        leading: ArrayLike,
        trailing: ArrayLike,
        *,
        n_chord: int,
        n_span: int = 1,
        direction: ArrayLike | None = None,
        scaled: bool = True,
        source: str = "surface",
    ) -> None:
        if int(n_chord) < 2 or (geometry.dim == 3 and int(n_span) < 2):
            raise InputError("a lofted volume needs n_chord >= 2 (and n_span >= 2 in 3D)")
        super().__init__(
            geometry,
            leading,
            trailing,
            n_chord=n_chord,
            n_span=n_span,
            direction=direction,
            scaled=scaled,
            source=source,
        )
        nc, ns = self.n_chord, self.n_span
        up = lambda j, i: 2 * (j * nc + i)
        lo = lambda j, i: 2 * (j * nc + i) + 1
        if geometry.dim == 2:
            loops = [[lo(0, i), lo(0, i + 1), up(0, i + 1), up(0, i)] for i in range(nc - 1)]
            self._cells = np.array([[q[k], q[(k + 1) % 4]] for q in loops for k in range(4)])
        else:
            tris = []
            for j in range(ns - 1):
                for i in range(nc - 1):
                    corners = np.array(
                        [
                            lo(j, i),
                            lo(j, i + 1),
                            lo(j + 1, i + 1),
                            lo(j + 1, i),
                            up(j, i),
                            up(j, i + 1),
                            up(j + 1, i + 1),
                            up(j + 1, i),
                        ]
                    )
                    tris.append(corners[_HEX_TRIS])
            self._cells = np.concatenate(tris)
        self._sign = 1.0
        self._sign = 1.0 if self._signed(self.hits)[0] >= 0 else -1.0

    @property
    def size(self) -> int:
        return 1

    def labels(self) -> list[str]:
        return ["volume"]

    def _signed(self, P: NDArray) -> tuple[float, NDArray]:
        fn = signed_area if P.shape[1] == 2 else signed_volume
        v, g = fn(P, self._cells)
        return self._sign * v, self._sign * g

    def raw_value(self, P: NDArray) -> NDArray:
        return np.array([self._signed(P)[0]])

    def raw_jacobian(self, P: NDArray) -> sps.csr_array:
        return sps.csr_array(self._signed(P)[1].reshape(1, -1))

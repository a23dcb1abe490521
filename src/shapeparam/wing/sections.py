r"""Airfoil section loops of a wing surface, and representative vertex subsets of them.

A :class:`Section` is an ordered loop of surface vertices that forms one airfoil section, with its
leading- and trailing-edge vertices.  Sections come from

* :func:`station_section` — a loop the geometry already knows (``sections["station-<k>"]`` of
  :func:`shapeparam.wing.baseline.straight_wing`), chosen by index, name or span position;
* :func:`slice_section` — any triangulation cut by a plane: the slice polyline is computed with
  trimesh and each of its points is replaced by the nearest surface vertex (consecutive repeats
  dropped), which gives a loop of vertices on, or next to, the plane.

:meth:`Section.representative` picks the few vertices a rigid section group pins (paper §5.A:
8–10 per section): the leading and trailing edges and vertices near fixed chord fractions on
both sides.

The chord is the segment leading edge → trailing edge; the leading edge is the loop vertex
farthest upstream (smallest coordinate along ``chord_axis``, default ``x``) and the trailing
edge the loop vertex farthest from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry

__all__ = [
    "DEFAULT_FRACTIONS",
    "Section",
    "section_from_loop",
    "slice_section",
    "station_section",
]

#: chord fractions of the representative vertices on each side (with LE and TE: 10 vertices)
DEFAULT_FRACTIONS = (0.08, 0.3, 0.55, 0.8)


@dataclass(frozen=True)
class Section:
    """One airfoil section loop of a surface.

    Attributes
    ----------
    name : str
    loop : (k,) int ndarray
        Vertex indices in loop order.
    leading_edge, trailing_edge : int
        Positions *in the loop* of the leading- and trailing-edge vertices.
    """

    name: str
    loop: NDArray
    leading_edge: int
    trailing_edge: int

    @property
    def vertices(self) -> NDArray:
        """Alias of :attr:`loop`."""
        return self.loop

    @property
    def le_vertex(self) -> int:
        """Surface vertex index of the leading edge."""
        return int(self.loop[self.leading_edge])

    @property
    def te_vertex(self) -> int:
        """Surface vertex index of the trailing edge."""
        return int(self.loop[self.trailing_edge])

    def chord(self, points: NDArray) -> float:
        """Chord length on surface ``points`` ``(n, 3)``."""
        return float(np.linalg.norm(points[self.te_vertex] - points[self.le_vertex]))

    def chord_point(self, points: NDArray, fraction: float = 0.25) -> NDArray:
        """The point ``(3,)`` at ``fraction`` of the chord (0.25: the quarter chord)."""
        le, te = points[self.le_vertex], points[self.te_vertex]
        return le + float(fraction) * (te - le)

    def sides(self) -> tuple[NDArray, NDArray]:
        """The two sides as loop positions, each from the leading to the trailing edge.

        The first side is the one that leaves the leading edge in loop order (for the
        baseline wing: the lower side); both include the two edge vertices.
        """
        k = self.loop.size
        le, te = self.leading_edge, self.trailing_edge
        fwd = (le + np.arange(k)) % k
        stop = int(np.flatnonzero(fwd == te)[0])
        a = fwd[: stop + 1]
        bwd = (le - np.arange(k)) % k
        stop = int(np.flatnonzero(bwd == te)[0])
        b = bwd[: stop + 1]
        return a, b

    def representative(
        self,
        points: NDArray,
        n: int | str = 10,
        *,
        fractions: ArrayLike | None = None,
    ) -> NDArray:
        """A representative subset of the loop's vertices (surface indices, loop order).

        Parameters
        ----------
        points : (n, 3) ndarray
            Surface coordinates.
        n : int or "all"
            How many vertices (>= 4): leading and trailing edge, and ``(n - 2) / 2`` per side
            at cosine-spaced chord fractions (the odd one on the first side); ``"all"`` returns
            the whole loop.
        fractions : sequence of float, optional
            Chord fractions in (0, 1) used on *both* sides instead (then ``n`` is ignored).

        Returns
        -------
        (k,) int ndarray
            Distinct vertex indices in loop order.
        """
        if isinstance(n, str):
            if n != "all":
                raise InputError(f"`n` must be an integer or 'all', got {n!r}")
            return self.loop.copy()
        if fractions is not None:
            fr = np.asarray(fractions, dtype=np.float64).ravel()
            if fr.size == 0 or (fr <= 0).any() or (fr >= 1).any():
                raise InputError(f"`fractions` must lie strictly inside (0, 1), got {fr.tolist()}")
            per_side = (fr, fr)
        else:
            n = int(n)
            if n < 4:
                raise InputError(f"`n` must be at least 4 (edges plus one per side), got {n}")
            if n == 10:
                per_side = (np.array(DEFAULT_FRACTIONS),) * 2
            else:
                m = n - 2
                na, nb = (m + 1) // 2, m // 2
                per_side = (_cosine_fractions(na), _cosine_fractions(nb))
        le, te = points[self.le_vertex], points[self.te_vertex]
        axis = te - le
        length2 = float(axis @ axis)
        if length2 == 0.0:
            raise InputError(f"section {self.name!r} has a zero chord")
        chosen = {self.leading_edge, self.trailing_edge}
        for side, fr in zip(self.sides(), per_side):
            inner = side[1:-1]
            if inner.size == 0:
                continue
            u = (points[self.loop[inner]] - le) @ axis / length2
            for f in fr:
                order = np.argsort(np.abs(u - f))
                for j in order:
                    if int(inner[j]) not in chosen:
                        chosen.add(int(inner[j]))
                        break
        pos = np.array(sorted(chosen), dtype=np.int64)
        return self.loop[pos]


def _cosine_fractions(k: int) -> NDArray:
    if k <= 0:
        return np.zeros(0)
    t = (np.arange(k) + 0.5) / k
    return 0.5 * (1.0 - np.cos(np.pi * t))


def section_from_loop(
    geometry: Geometry, loop: ArrayLike, *, name: str = "section", chord_axis: ArrayLike = (1, 0, 0)
) -> Section:
    """Make a :class:`Section` from an ordered vertex loop, finding its leading/trailing edge.

    Parameters
    ----------
    geometry : Geometry
        The surface the indices refer to.
    loop : (k,) array_like of int
        Ordered loop, k >= 4.
    name : str
    chord_axis : (3,) array_like
        Streamwise direction: the leading edge is the loop vertex with the smallest coordinate
        along it.

    Raises
    ------
    InputError
        Too few vertices, repeated or out-of-range indices.
    """
    idx = geometry.check_vertices(loop, what=f"section {name!r}")
    if idx.size < 4:
        raise InputError(f"section {name!r} needs at least 4 vertices, got {idx.size}")
    if np.unique(idx).size != idx.size:
        raise InputError(f"section {name!r} has a repeated vertex")
    ax = np.asarray(chord_axis, dtype=np.float64).ravel()
    if ax.shape != (geometry.dim,) or not np.linalg.norm(ax) > 0:
        raise InputError(f"`chord_axis` must be a nonzero {geometry.dim}-vector, got {ax.tolist()}")
    P = geometry.points[idx]
    le = int(np.argmin(P @ ax))
    te = int(np.argmax(((P - P[le]) ** 2).sum(axis=1)))
    return Section(name=name, loop=idx, leading_edge=le, trailing_edge=te)


def station_section(geometry: Geometry, station: float | str) -> Section:
    """A section loop the geometry already knows.

    Parameters
    ----------
    geometry : Geometry
        A wing from :func:`~shapeparam.wing.baseline.straight_wing` (or any geometry with
        ``sections["station-<k>"]``; a float needs ``metadata["span_stations"]``).
    station : int, float or str
        Station index ``k``, span position ``y`` (the nearest station), or a section name.

    Returns
    -------
    Section
        Named ``"station-<k>"`` (or the given name).

    Raises
    ------
    InputError
        No such station.
    """
    if isinstance(station, str):
        key = station
    elif isinstance(station, (int, np.integer)):
        key = f"station-{int(station)}"
    else:
        y = float(station)
        stations = geometry.metadata.get("span_stations")
        if stations is None:
            raise InputError("`station` given as a span position needs metadata['span_stations']")
        key = f"station-{int(np.argmin(np.abs(np.asarray(stations) - y)))}"
    if key not in geometry.sections:
        raise InputError(
            f"no section {key!r} in geometry {geometry.name!r} "
            f"({len(geometry.sections)} sections known)"
        )
    meta = geometry.metadata
    loop = geometry.sections[key]
    if "leading_edge" in meta and "trailing_edge" in meta and loop.size == meta.get("n_chord"):
        return Section(key, loop.copy(), int(meta["leading_edge"]), int(meta["trailing_edge"]))
    return section_from_loop(geometry, loop, name=key)


def slice_section(
    geometry: Geometry,
    origin: ArrayLike,
    normal: ArrayLike = (0, 1, 0),
    *,
    name: str = "slice",
    chord_axis: ArrayLike = (1, 0, 0),
) -> Section:
    """The section loop of a triangulation nearest to a plane.

    The plane cuts the surface (trimesh); among the closed slice curves the one passing
    nearest to ``origin`` is kept, and each of its points is replaced by the nearest surface
    vertex.  A plane through vertices is moved by ``1e-9`` of the model size along its normal
    first, so a plane through a station of the baseline wing returns exactly that station.

    Parameters
    ----------
    geometry : Geometry
        A 3D triangulation.
    origin : (3,) array_like
        A point of the plane.
    normal : (3,) array_like
        Plane normal (spanwise for a wing section).
    name : str
    chord_axis : (3,) array_like
        See :func:`section_from_loop`.

    Returns
    -------
    Section

    Raises
    ------
    InputError
        Not a triangulation, or the plane misses the surface.
    """
    if geometry.faces is None or geometry.dim != 3:
        raise InputError("slice_section needs a 3D triangulation")
    o = np.asarray(origin, dtype=np.float64).ravel()
    nrm = np.asarray(normal, dtype=np.float64).ravel()
    if o.shape != (3,) or nrm.shape != (3,) or not np.linalg.norm(nrm) > 0:
        raise InputError("`origin` and `normal` must be 3-vectors, the normal nonzero")
    nrm = nrm / np.linalg.norm(nrm)
    pts = geometry.points
    scale = float(np.max(geometry.bounds[1] - geometry.bounds[0]))
    dist = (pts - o) @ nrm
    if np.abs(dist).min() < 1e-12 * scale:
        o = o + 1e-9 * scale * nrm
    mesh = geometry.to_trimesh()
    path = mesh.section(plane_origin=o, plane_normal=nrm)
    if path is None:
        raise InputError(
            f"the plane through {o.tolist()} with normal {nrm.tolist()} misses "
            f"geometry {geometry.name!r}"
        )
    curves = [np.asarray(c) for c in path.discrete]
    best = min(curves, key=lambda c: float(np.min(np.linalg.norm(c - o, axis=1))))
    from scipy.spatial import cKDTree

    nearest = cKDTree(pts).query(best)[1]
    loop: list[int] = []
    seen: set[int] = set()
    for v in nearest.tolist():
        if v not in seen:
            seen.add(v)
            loop.append(v)
    return section_from_loop(
        geometry, np.array(loop, dtype=np.int64), name=name, chord_axis=chord_axis
    )

r"""Geometric selections used by parameterization files: vertices by position, chord stations,
section loops and straight lines of vertices.

A parameterization file rarely knows vertex numbers (they change when a mesh is regenerated);
it names *places*: the vertex nearest to a point, the upper and lower vertex at 30 % chord of a
section, the loop cut by a plane, the vertices along a segment.  These functions turn such places
into vertex indices of one geometry.

Airfoils (2D)
    A closed polyline in Selig order (upper trailing edge → leading edge → lower trailing edge,
    what :func:`shapeparam.io.read_airfoil` returns).  Its two *sides* run from the leading edge
    (the vertex of smallest ``x``) to each end of the loop; the *upper* one is the side with the
    larger mean ``y``.  A chord station ``f`` is the abscissa ``x_le + f (x_max − x_le)``, and
    its vertices come from :func:`shapeparam.airfoil.station`.
Wing sections (3D)
    A :class:`~shapeparam.wing.sections.Section` — a loop named in ``geometry.sections`` or the
    loop a plane cuts (:func:`~shapeparam.wing.sections.slice_section`).  Its sides run from the
    leading to the trailing edge; a chord station ``f`` is the vertex of each side whose
    projection on the chord is nearest to ``f``; the upper side has the larger mean coordinate
    along ``up`` (default ``z``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry

__all__ = [
    "SIDES",
    "airfoil_geometry",
    "airfoil_sides",
    "chord_station",
    "section_station",
    "vertices_along",
    "wing_section",
]

#: names of the two sides of a section
SIDES = ("upper", "lower")


def airfoil_sides(geometry: Geometry) -> tuple[NDArray, NDArray]:
    """Upper and lower side of a 2D airfoil, each from the leading to the trailing edge.

    Uses ``geometry.sections["upper"]``/``["lower"]`` when present (airfoils made by
    :func:`shapeparam.airfoil.naca4`), else splits a Selig-ordered loop at its leading edge.

    Returns
    -------
    upper, lower : (k,) int ndarray
        Vertex indices, leading edge first.

    Raises
    ------
    InputError
        Not a 2D geometry, or a leading edge at an end of the loop.
    """
    if geometry.dim != 2:
        raise InputError(f"geometry {geometry.name!r} is {geometry.dim}D; airfoil sides are 2D")
    secs = geometry.sections
    if "upper" in secs and "lower" in secs:
        return np.asarray(secs["upper"]), np.asarray(secs["lower"])
    x = geometry.points[:, 0]
    le = int(np.argmin(x))
    n = geometry.n_points
    if le in (0, n - 1):
        raise InputError(
            f"geometry {geometry.name!r}: the leading edge (smallest x) is vertex {le}, an end of "
            "the loop; an airfoil must run upper trailing edge -> leading edge -> lower trailing "
            "edge (Selig order)"
        )
    a = np.arange(le, -1, -1, dtype=np.int64)
    b = np.arange(le, n, dtype=np.int64)
    y = geometry.points[:, 1]
    return (a, b) if y[a].mean() >= y[b].mean() else (b, a)


def airfoil_geometry(geometry: Geometry) -> Geometry:
    """``geometry`` with ``sections["upper"]``/``["lower"]`` (see :func:`airfoil_sides`)."""
    if "upper" in geometry.sections and "lower" in geometry.sections:
        return geometry
    upper, lower = airfoil_sides(geometry)
    return Geometry(
        geometry.points,
        closed=geometry.closed,
        name=geometry.name,
        sections={**geometry.sections, "upper": upper, "lower": lower},
        metadata=geometry.metadata,
    )


def chord_station(geometry: Geometry, fraction: float) -> tuple[int, int]:
    """Upper and lower vertex of a 2D airfoil at chord fraction ``fraction``.

    Parameters
    ----------
    geometry : Geometry
        A 2D airfoil (see the module docstring).
    fraction : float
        Chord fraction in [0, 1]: 0 the leading edge, 1 the trailing edge.

    Returns
    -------
    (int, int)
        Vertex indices (upper, lower), from :func:`shapeparam.airfoil.station`.
    """
    from ..airfoil import station

    f = float(fraction)
    if not 0.0 <= f <= 1.0:
        raise InputError(f"chord station {fraction!r} must lie in [0, 1]")
    foil = airfoil_geometry(geometry)
    upper, _ = airfoil_sides(foil)
    x = foil.points[:, 0]
    x_le = float(x[upper[0]])
    return station(foil, x_le + f * (float(x.max()) - x_le))


def wing_section(
    geometry: Geometry,
    *,
    section: str | None = None,
    plane: tuple[ArrayLike, ArrayLike] | None = None,
    chord_axis: ArrayLike = (1, 0, 0),
    name: str = "section",
) -> Any:
    """A 3D section loop: one named in ``geometry.sections`` or the one a plane cuts.

    Parameters
    ----------
    geometry : Geometry
        A 3D triangulation.
    section : str, optional
        Name of a loop in ``geometry.sections``.
    plane : (origin, normal), optional
        A cutting plane (:func:`shapeparam.wing.sections.slice_section`).
    chord_axis : (3,) array_like
        Streamwise direction: the leading edge has the smallest coordinate along it.
    name : str
        Name given to a sliced section.

    Returns
    -------
    shapeparam.wing.sections.Section
    """
    from ..wing.sections import section_from_loop, slice_section, station_section

    if (section is None) == (plane is None):
        raise InputError("give exactly one of `section` (a section name) and `plane`")
    if section is not None:
        if section not in geometry.sections:
            raise InputError(
                f"geometry {geometry.name!r} has no section {section!r}; "
                f"sections: {', '.join(sorted(geometry.sections)) or 'none'}"
            )
        if np.allclose(np.asarray(chord_axis, dtype=float), (1, 0, 0)):
            return station_section(geometry, section)
        return section_from_loop(
            geometry, geometry.sections[section], name=section, chord_axis=chord_axis
        )
    origin, normal = plane
    return slice_section(geometry, origin, normal, name=name, chord_axis=chord_axis)


def section_station(
    geometry: Geometry, sec: Any, fraction: float, *, up: ArrayLike = (0, 0, 1)
) -> tuple[int, int]:
    """Upper and lower vertex of a 3D section at chord fraction ``fraction``.

    Parameters
    ----------
    geometry : Geometry
        The surface the section belongs to.
    sec : shapeparam.wing.sections.Section
    fraction : float
        Chord fraction in [0, 1].
    up : (3,) array_like
        Direction that tells the upper side from the lower one.

    Returns
    -------
    (int, int)
        Vertex indices (upper, lower).
    """
    f = float(fraction)
    if not 0.0 <= f <= 1.0:
        raise InputError(f"chord station {fraction!r} must lie in [0, 1]")
    pts = geometry.points
    le, te = pts[sec.le_vertex], pts[sec.te_vertex]
    axis = te - le
    length2 = float(axis @ axis)
    if length2 == 0.0:
        raise InputError(f"section {sec.name!r} has a zero chord")
    upv = np.asarray(up, dtype=np.float64).ravel()
    picks, heights = [], []
    for side in sec.sides():
        verts = sec.loop[side]
        u = (pts[verts] - le) @ axis / length2
        picks.append(int(verts[int(np.argmin(np.abs(u - f)))]))
        inner = verts[1:-1] if verts.size > 2 else verts
        heights.append(float((pts[inner] @ upv).mean()))
    if picks[0] == picks[1]:
        raise InputError(
            f"section {sec.name!r}: chord station {f} falls on one vertex "
            f"({picks[0]}) of both sides; choose a station away from the edges"
        )
    return (picks[0], picks[1]) if heights[0] >= heights[1] else (picks[1], picks[0])


def vertices_along(
    geometry: Geometry,
    start: Sequence[float],
    end: Sequence[float],
    *,
    tolerance: float | None = None,
) -> NDArray:
    """Vertices on the segment ``start → end``, in order along it.

    The ends are the vertices nearest to ``start`` and ``end``; in between, every vertex within
    ``tolerance`` of the segment between them (default ``1e-5`` times the geometry's size).

    Returns
    -------
    (k,) int ndarray
        At least 2 distinct vertices, ordered from ``start`` to ``end``.

    Raises
    ------
    InputError
        Both ends land on the same vertex.
    """
    pts = geometry.points
    i0, i1 = geometry.nearest(start), geometry.nearest(end)
    if i0 == i1:
        raise InputError(f"the segment {list(start)} -> {list(end)} starts and ends at vertex {i0}")
    size = float(np.max(geometry.bounds[1] - geometry.bounds[0]))
    tol = 1e-5 * size if tolerance is None else float(tolerance)
    a, b = pts[i0], pts[i1]
    axis = b - a
    t = (pts - a) @ axis / float(axis @ axis)
    dist = np.linalg.norm(pts - a - np.outer(t, axis), axis=1)
    inside = (dist <= tol) & (t > 0.0) & (t < 1.0)
    inside[[i0, i1]] = False
    middle = np.flatnonzero(inside)
    middle = middle[np.argsort(t[middle], kind="stable")]
    return np.concatenate([[i0], middle, [i1]]).astype(np.int64)

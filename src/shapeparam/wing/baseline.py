r"""The baseline wing: a straight, untwisted wing lofted from NACA 4-digit sections.

The wing is a closed, watertight triangulation generated in code (no data files).  Frame: ``x``
chordwise (leading edge at ``x = 0``), ``y`` spanwise (root at ``y = 0``, tip at the semispan),
``z`` up.  Every spanwise station ``k`` is one airfoil *section loop* of ``2 m`` vertices with a
sharp (closed) trailing edge,

.. code-block:: text

    loop[0]        trailing edge
    loop[1..m-1]   upper surface, trailing edge -> leading edge
    loop[m]        leading edge
    loop[m+1..]    lower surface, leading edge -> trailing edge

upper and lower vertices share the same cosine-spaced chord stations, so the root and tip caps
are closed by a ladder of triangles between ``loop[i]`` and ``loop[2m - i]`` without extra
vertices.  ``geometry.sections["station-<k>"]`` holds the loop's vertex indices (in the order
above), and ``geometry.metadata`` the span stations, chords and loop layout.

With the defaults (85 stations of 100 vertices) the wing has 8,500 vertices, the size of the
paper's §5.A baseline.

Examples
--------
>>> wing = straight_wing(n_span=5, n_chord=20)
>>> wing.n_points, len(wing.sections)
(100, 5)
>>> wing.to_trimesh().is_watertight
True
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..airfoil import naca4_surface
from ..errors import InputError
from ..geometry import Geometry

__all__ = ["SURFACE_FORMATS", "section_loop", "straight_wing", "write_surface"]

#: file suffixes :func:`write_surface` understands (through trimesh)
SURFACE_FORMATS = (".stl", ".obj", ".ply")


def section_loop(code: str, n_chord: int) -> NDArray:
    """A unit-chord NACA 4-digit section as a closed loop of ``n_chord`` 2D points.

    Parameters
    ----------
    code : str
        Four digits, e.g. ``"0012"``.
    n_chord : int
        Even number of vertices per loop, >= 8 (``m = n_chord // 2`` chord stations per side).

    Returns
    -------
    (n_chord, 2) ndarray
        ``(x, z)`` in the loop order of the module docstring; closed trailing edge at ``(1, 0)``,
        leading edge ``(0, 0)`` at index ``n_chord // 2``.
    """
    n_chord = int(n_chord)
    if n_chord < 8 or n_chord % 2:
        raise InputError(f"`n_chord` must be an even number >= 8, got {n_chord}")
    m = n_chord // 2
    x = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, m + 1)))  # LE (0) .. TE (m)
    upper, lower = naca4_surface(code, x, closed_te=True)
    upper[0] = lower[0] = 0.0  # exact leading edge
    upper[-1] = lower[-1] = (1.0, 0.0)  # exact, shared trailing edge
    loop = np.concatenate([upper[::-1][:-1], lower[:-1]])  # TE, upper .. , LE, lower ..
    return loop


def _side_faces(n_span: int, n_chord: int) -> NDArray:
    """Quads between consecutive loops, split into triangles, outward normals."""
    k = np.arange(n_span - 1)[:, None]
    i = np.arange(n_chord)[None, :]
    a = k * n_chord + i
    b = k * n_chord + (i + 1) % n_chord
    c = a + n_chord
    e = b + n_chord
    tri1 = np.stack([a, e, b], axis=-1).reshape(-1, 3)
    tri2 = np.stack([a, c, e], axis=-1).reshape(-1, 3)
    return np.concatenate([tri1, tri2])


def _cap_faces(start: int, n_chord: int, *, outward_minus_y: bool) -> NDArray:
    """Ladder triangulation of one section loop (upper ``i`` paired with lower ``2m - i``)."""
    m = n_chord // 2
    up = lambda i: start + i
    lo = lambda i: start + (n_chord - i) % n_chord
    faces = [(up(m), up(m - 1), lo(m - 1))]  # leading-edge triangle
    for i in range(m - 1, 1, -1):
        faces.append((up(i), up(i - 1), lo(i - 1)))
        faces.append((up(i), lo(i - 1), lo(i)))
    faces.append((up(1), up(0), lo(1)))  # trailing-edge triangle
    f = np.array(faces, dtype=np.int64)
    return f[:, ::-1] if outward_minus_y else f


def straight_wing(
    code: str = "0012",
    *,
    semispan: float = 5.0,
    chord: float = 1.0,
    n_span: int = 85,
    n_chord: int = 100,
    spacing: str = "uniform",
    name: str | None = None,
) -> Geometry:
    """A straight, untwisted, closed wing lofted from one NACA 4-digit section.

    Parameters
    ----------
    code : str
        NACA 4-digit section, e.g. ``"0012"``.
    semispan : float
        Root-to-tip length along ``y`` (> 0), in the units of ``chord``.
    chord : float
        Chord of every section (> 0).
    n_span : int
        Number of spanwise stations (section loops), >= 2.
    n_chord : int
        Vertices per section loop (even, >= 8).
    spacing : {"uniform", "cosine"}
        Spanwise distribution of the stations (``"cosine"`` clusters them at root and tip).
    name : str, optional
        Geometry name; default ``"wing-naca<code>"``.

    Returns
    -------
    Geometry
        ``n_span * n_chord`` vertices, closed by root and tip caps (watertight, outward
        normals).  ``sections["station-<k>"]`` are the loops; ``metadata`` has ``code``,
        ``semispan``, ``chord``, ``span_stations`` ``(n_span,)``, ``chords`` ``(n_span,)``,
        ``n_chord``, ``leading_edge`` and ``trailing_edge`` (positions in a loop),
        ``quarter_chord`` (the ``x`` of the quarter-chord line).

    Raises
    ------
    InputError
        A bad section code, a nonpositive size or resolution.
    """
    semispan = float(semispan)
    chord = float(chord)
    if not (np.isfinite(semispan) and semispan > 0):
        raise InputError(f"`semispan` must be positive, got {semispan}")
    if not (np.isfinite(chord) and chord > 0):
        raise InputError(f"`chord` must be positive, got {chord}")
    n_span = int(n_span)
    if n_span < 2:
        raise InputError(f"`n_span` must be at least 2, got {n_span}")
    if spacing == "uniform":
        eta = np.linspace(0.0, 1.0, n_span)
    elif spacing == "cosine":
        eta = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, n_span)))
    else:
        raise InputError(f"`spacing` must be 'uniform' or 'cosine', got {spacing!r}")
    loop = section_loop(code, n_chord) * chord
    stations = eta * semispan
    pts = np.empty((n_span, n_chord, 3))
    pts[:, :, 0] = loop[None, :, 0]
    pts[:, :, 1] = stations[:, None]
    pts[:, :, 2] = loop[None, :, 1]
    faces = np.concatenate(
        [
            _side_faces(n_span, n_chord),
            _cap_faces(0, n_chord, outward_minus_y=True),
            _cap_faces((n_span - 1) * n_chord, n_chord, outward_minus_y=False),
        ]
    )
    sections = {f"station-{k}": np.arange(k * n_chord, (k + 1) * n_chord) for k in range(n_span)}
    metadata = {
        "code": str(code),
        "semispan": semispan,
        "chord": chord,
        "span_stations": stations,
        "chords": np.full(n_span, chord),
        "n_chord": int(n_chord),
        "leading_edge": int(n_chord // 2),
        "trailing_edge": 0,
        "quarter_chord": 0.25 * chord,
    }
    return Geometry(
        pts.reshape(-1, 3),
        faces=faces,
        sections=sections,
        name=name or f"wing-naca{code}",
        metadata=metadata,
    )


def write_surface(geometry: Geometry, path: str | os.PathLike[str], **options: Any) -> Path:
    """Write a 3D triangulated geometry to STL, OBJ or PLY (by suffix) through trimesh.

    A thin front of :func:`shapeparam.io.write_trimesh` (atomic, vertex order kept, no merging),
    so a deformed surface written here lines up vertex by vertex with the baseline.

    Parameters
    ----------
    geometry : Geometry
        A 3D geometry with faces.
    path : path-like
        Destination; the suffix picks the format (``.stl``, ``.obj``, ``.ply``).
    **options
        ``ascii``, ``overwrite``: see :func:`shapeparam.io.write_trimesh`.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    InputError
        Not a 3D triangulation, or an unknown suffix.
    FileFormatError
        The file cannot be written.
    """
    p = Path(path)
    if p.suffix.lower() not in SURFACE_FORMATS:
        raise InputError(f"`path` {str(p)!r}: unknown surface format; use one of {SURFACE_FORMATS}")
    from ..io.mesh import write_trimesh

    return write_trimesh(p, geometry, **options)

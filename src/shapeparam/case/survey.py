r"""What a geometry file holds: size, bounds, watertightness, components, and a starting lattice.

:func:`survey` summarises a :class:`~shapeparam.geometry.Geometry` as a JSON-able dict (what
``shapeparam inspect`` prints); :func:`suggest_lattice` proposes a lattice for a first
parameterization file.

The suggested lattice puts ``points`` control points along the longest axis of the padded
bounding box and spaces the other axes alike, with at least 4 per axis (a cubic B-spline needs
4 to be cubic):

.. math::  h = \frac{L_{max}}{points - 1}, \qquad n_a = \max\Big(4,\; \mathrm{round}\big(L_a / h\big) + 1\Big),

where ``L_a = e_a + 2 p e_max`` is the extent ``e_a`` of axis ``a`` plus the padding margin on both
sides (``p`` a fraction of the largest extent ``e_max``, as in
:meth:`shapeparam.Lattice.around`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..geometry import Geometry

__all__ = ["suggest_lattice", "survey"]


def suggest_lattice(geometry: Geometry, *, points: int = 8, padding: float = 0.1) -> dict[str, Any]:
    """A lattice shape for a first parameterization of ``geometry``.

    Parameters
    ----------
    geometry : Geometry
    points : int
        Control points along the longest axis (>= 4).
    padding : float
        Margin around the geometry, a fraction of its largest extent (>= 0).

    Returns
    -------
    dict
        ``shape`` (list of d int), ``padding``, ``spacing`` (the control spacing ``h``) and
        ``toml``: the ``[deformer]`` table to paste into a parameterization file.

    Examples
    --------
    >>> from shapeparam.airfoil import naca4
    >>> suggest_lattice(naca4("0012", n=101), points=10)["shape"]
    [10, 4]
    """
    if int(points) < 4:
        raise InputError(f"`points` must be at least 4, got {points}")
    if not padding >= 0:
        raise InputError(f"`padding` must be nonnegative, got {padding}")
    b = geometry.bounds
    extent = b[1] - b[0]
    emax = float(extent.max())
    if emax == 0.0:
        raise InputError(f"geometry {geometry.name!r} has zero extent")
    lengths = extent + 2.0 * padding * emax
    h = float(lengths.max()) / (int(points) - 1)
    shape = [max(4, round(float(L) / h) + 1) for L in lengths]
    toml = (
        f'[deformer]\nname = "lattice"\nshape = [{", ".join(map(str, shape))}]\n'
        f"padding = {padding!r}\n"
    )
    return {"shape": shape, "padding": float(padding), "spacing": h, "toml": toml}


def _polyline(geometry: Geometry) -> dict[str, Any]:
    P = geometry.points
    edges = geometry.edges
    seg = np.linalg.norm(P[edges[:, 1]] - P[edges[:, 0]], axis=1)
    out: dict[str, Any] = {
        "segments": len(edges),
        "closed": bool(geometry.closed),
        "length": float(seg.sum()),
        "zero_length_segments": int((seg == 0).sum()),
    }
    if geometry.closed:
        x, y = P[:, 0], P[:, 1]
        area = 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        out["enclosed_area"] = abs(area)
        out["orientation"] = "counter-clockwise" if area > 0 else "clockwise"
    out["watertight"] = bool(geometry.closed)
    return out


def _surface(geometry: Geometry) -> dict[str, Any]:
    mesh = geometry.to_trimesh()
    areas = mesh.area_faces
    out: dict[str, Any] = {
        "faces": len(geometry.faces),
        "area": float(areas.sum()),
        "degenerate_faces": int(
            (areas <= 1e-14 * max(float(areas.max(initial=0.0)), 1e-300)).sum()
        ),
        "watertight": bool(mesh.is_watertight),
        "winding_consistent": bool(mesh.is_winding_consistent),
        "pieces": int(mesh.body_count),
    }
    if out["watertight"] and out["winding_consistent"]:
        out["volume"] = float(mesh.volume)
    if geometry.components is not None:
        ids, counts = np.unique(geometry.components, return_counts=True)
        out["component_ids"] = {str(int(i)): int(c) for i, c in zip(ids, counts)}
    return out


def survey(geometry: Geometry, *, points: int = 8, padding: float = 0.1) -> dict[str, Any]:
    """A JSON-able summary of a geometry.

    Parameters
    ----------
    geometry : Geometry
    points, padding
        Passed to :func:`suggest_lattice`.

    Returns
    -------
    dict
        ``name``, ``format``, ``dim``, ``vertices``, ``bounds`` (``min``, ``max``, ``extent``),
        ``duplicate_vertices``, ``sections`` (name → size), then for triangulations ``faces``,
        ``area``, ``degenerate_faces``, ``watertight``, ``winding_consistent``, ``pieces``
        (connected components), ``volume`` (when closed) and ``component_ids`` (face count per
        component id); for polylines ``segments``, ``closed``, ``length``, ``enclosed_area``,
        ``orientation``; and ``lattice``: the suggestion of :func:`suggest_lattice`.
    """
    b = geometry.bounds
    unique = np.unique(geometry.points, axis=0).shape[0]
    out: dict[str, Any] = {
        "name": geometry.name,
        "format": geometry.metadata.get("format"),
        "dim": geometry.dim,
        "vertices": geometry.n_points,
        "bounds": {"min": b[0].tolist(), "max": b[1].tolist(), "extent": (b[1] - b[0]).tolist()},
        "duplicate_vertices": int(geometry.n_points - unique),
        "sections": {k: len(v) for k, v in geometry.sections.items()},
    }
    if geometry.faces is not None and geometry.dim == 3:
        out.update(_surface(geometry))
    elif geometry.dim == 2:
        out.update(_polyline(geometry))
    out["lattice"] = suggest_lattice(geometry, points=points, padding=padding)
    return out

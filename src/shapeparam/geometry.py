"""Discrete geometry: a point set with optional connectivity.

A :class:`Geometry` is what the engine deforms: the vertices of a triangulation in 3D, or of a
polyline (an airfoil) in 2D.  It is a small immutable value object; a deformation returns a new
geometry with the same connectivity (:meth:`Geometry.with_points`).

Conventions
-----------
* ``points`` is a float64 ``(n, d)`` array, ``d`` = 2 or 3.
* ``faces`` is an ``(m, 3)`` int array of triangles (3D surfaces), or ``None``.
* ``closed`` marks a 2D polyline whose last vertex connects back to the first.
* ``sections`` maps a name to an int array of vertex indices, ordered along a loop (airfoil
  section loops of a wing, for instance).
* ``components`` is an optional ``(m,)`` int array of per-face component ids (Cart3D style).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError

__all__ = ["Geometry", "as_points"]


def as_points(points: ArrayLike, *, name: str = "points", dim: int | None = None) -> NDArray:
    """Validate and convert an array of points.

    Parameters
    ----------
    points : (n, d) array_like
        Coordinates.
    name : str
        Name used in error messages.
    dim : int, optional
        Required dimension ``d``; ``None`` accepts 2 or 3.

    Returns
    -------
    (n, d) float64 ndarray
        A C-contiguous copy.

    Raises
    ------
    InputError
        Wrong shape, wrong dimension, or a non-finite coordinate (the first bad vertex is named).
    """
    arr = np.array(points, dtype=np.float64, copy=True, order="C")
    if arr.ndim != 2:
        raise InputError(f"`{name}` must be an (n, d) array, got shape {arr.shape}")
    d = arr.shape[1]
    if dim is None and d not in (2, 3):
        raise InputError(f"`{name}` must have 2 or 3 columns, got {d}")
    if dim is not None and d != dim:
        raise InputError(f"`{name}` must have {dim} columns (dimension {dim}), got {d}")
    if arr.size:
        hi, lo = float(arr.max()), float(arr.min())  # NaN propagates through both
        if np.isfinite(hi) and np.isfinite(lo) and max(hi, -lo) <= COORDINATE_LIMIT:
            return arr
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"`{name}` has a non-finite coordinate at vertex {i}: {arr[i].tolist()}")
    huge = (np.abs(arr) > COORDINATE_LIMIT).any(axis=1)
    if huge.any():
        i = int(np.flatnonzero(huge)[0])
        raise InputError(
            f"`{name}` has a coordinate beyond ±{COORDINATE_LIMIT:g} at vertex {i}: "
            f"{arr[i].tolist()} (areas and volumes would overflow; rescale the geometry)"
        )
    return arr


#: Largest coordinate magnitude accepted: areas (``x²``) and volumes (``x³``) of the geometry,
#: and the squares inside their derivatives, must stay finite in double precision.
COORDINATE_LIMIT = 1e50


@dataclass(frozen=True, eq=False)
class Geometry:
    """A discrete surface (3D triangulation) or curve (2D polyline).

    Parameters
    ----------
    points : (n, d) array_like
        Vertex coordinates, d = 2 or 3.
    faces : (m, 3) array_like of int, optional
        Triangles, for 3D surfaces.
    closed : bool
        For 2D polylines: whether the last vertex connects back to the first.
    sections : mapping of str to (k,) array_like of int, optional
        Named vertex loops (e.g. airfoil sections of a wing).
    components : (m,) array_like of int, optional
        Per-face component ids.
    name : str
        A label used in reports and file names.
    metadata : mapping, optional
        Free-form data carried along (e.g. chord stations of a generated wing).

    Examples
    --------
    >>> g = Geometry([[0.0, 0.0], [1.0, 0.0], [0.5, 0.2]], closed=True)
    >>> g.nearest((0.9, 0.1))
    1
    """

    points: NDArray
    faces: NDArray | None = None
    closed: bool = False
    sections: Mapping[str, NDArray] = field(default_factory=dict)
    components: NDArray | None = None
    name: str = "geometry"
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        pts = as_points(self.points)
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)
        n = pts.shape[0]
        if self.faces is not None:
            faces = np.array(self.faces, dtype=np.int64, copy=True)
            if faces.ndim != 2 or faces.shape[1] != 3:
                raise InputError(f"`faces` must be an (m, 3) int array, got shape {faces.shape}")
            if faces.size and (faces.min() < 0 or faces.max() >= n):
                bad = int(np.flatnonzero((faces < 0).any(1) | (faces >= n).any(1))[0])
                raise InputError(
                    f"face {bad} references vertex {faces[bad].tolist()} outside 0..{n - 1}"
                )
            faces.setflags(write=False)
            object.__setattr__(self, "faces", faces)
        secs = {}
        for key, idx in dict(self.sections).items():
            arr = np.array(idx, dtype=np.int64, copy=True).ravel()
            if arr.size and (arr.min() < 0 or arr.max() >= n):
                raise InputError(f"section {key!r} references a vertex outside 0..{n - 1}")
            arr.setflags(write=False)
            secs[str(key)] = arr
        object.__setattr__(self, "sections", secs)
        if self.components is not None:
            comp = np.array(self.components, dtype=np.int64, copy=True).ravel()
            m = 0 if self.faces is None else len(self.faces)
            if comp.shape[0] != m:
                raise InputError(f"`components` has {comp.shape[0]} entries for {m} faces")
            comp.setflags(write=False)
            object.__setattr__(self, "components", comp)
        object.__setattr__(self, "metadata", dict(self.metadata))

    # ------------------------------------------------------------------ basic properties
    @property
    def dim(self) -> int:
        """Spatial dimension d (2 or 3)."""
        return int(self.points.shape[1])

    @property
    def n_points(self) -> int:
        """Number of vertices n."""
        return int(self.points.shape[0])

    def __len__(self) -> int:
        return self.n_points

    @cached_property
    def bounds(self) -> NDArray:
        """(2, d) array: minimum and maximum corner of the bounding box (read-only)."""
        b = np.stack([self.points.min(axis=0), self.points.max(axis=0)])
        b.setflags(write=False)
        return b

    @property
    def edges(self) -> NDArray:
        """(e, 2) int array of polyline segments (2D) or unique triangle edges (3D)."""
        n = self.n_points
        if self.faces is None:
            i = np.arange(n - (0 if self.closed else 1))
            return np.stack([i, (i + 1) % n], axis=1)
        e = np.concatenate([self.faces[:, [0, 1]], self.faces[:, [1, 2]], self.faces[:, [2, 0]]])
        return np.unique(np.sort(e, axis=1), axis=0)

    # ------------------------------------------------------------------ queries
    def nearest(self, point: ArrayLike) -> int:
        """Index of the vertex nearest to ``point``.

        Parameters
        ----------
        point : (d,) array_like
            Query coordinates.

        Returns
        -------
        int
            Vertex index.
        """
        q = np.asarray(point, dtype=np.float64).ravel()
        if q.shape[0] != self.dim:
            raise InputError(f"`point` must have {self.dim} coordinates, got {q.shape[0]}")
        return int(np.argmin(((self.points - q) ** 2).sum(axis=1)))

    def nearest_many(self, points: ArrayLike) -> NDArray:
        """Indices ``(k,)`` of the vertices nearest to each of ``points`` ``(k, d)``."""
        q = as_points(points, name="points", dim=self.dim)
        from scipy.spatial import cKDTree

        return cKDTree(self.points).query(q)[1].astype(np.int64)

    def check_vertices(self, vertices: ArrayLike, *, what: str = "parameter") -> NDArray:
        """Validate vertex indices against this geometry.

        Returns
        -------
        (k,) int64 ndarray
        """
        idx = np.asarray(vertices)
        if idx.dtype.kind not in "iu":
            raise InputError(f"{what}: vertex indices must be integers, got {idx.dtype}")
        idx = idx.astype(np.int64).ravel()
        bad = (idx < 0) | (idx >= self.n_points)
        if bad.any():
            raise InputError(
                f"{what}: vertex {int(idx[bad][0])} is out of range 0..{self.n_points - 1}"
            )
        return idx

    # ------------------------------------------------------------------ derived geometry
    def with_points(self, points: ArrayLike, *, name: str | None = None) -> Geometry:
        """A geometry with the same connectivity and new coordinates ``(n, d)``."""
        pts = as_points(points, dim=self.dim)
        if pts.shape[0] != self.n_points:
            raise InputError(
                f"`points` has {pts.shape[0]} vertices, the geometry has {self.n_points}"
            )
        return Geometry(
            pts,
            faces=self.faces,
            closed=self.closed,
            sections=self.sections,
            components=self.components,
            name=self.name if name is None else name,
            metadata=self.metadata,
        )

    def to_trimesh(self) -> Any:
        """A :class:`trimesh.Trimesh` (3D surfaces only; no processing, vertex order kept)."""
        if self.faces is None or self.dim != 3:
            raise InputError("to_trimesh needs a 3D geometry with faces")
        import trimesh

        return trimesh.Trimesh(np.array(self.points), np.array(self.faces), process=False)

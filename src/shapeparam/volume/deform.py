r"""Deforming a volume mesh with the deformation of a shape model.

Every mesh point is embedded in the deformer once (:meth:`Deformer.embed`); a deformation
``D`` then moves the mesh by ``W_mesh D`` — the same map that moves the surface, so the surface
is just another point set of it and its sensitivities stay exact.

Points outside a lattice stay still.  For the motion to be smooth across the lattice boundary the
outer control layers are *frozen* (their displacement set to zero): with one frozen layer the
displacement is continuous at the box faces, with two (the default) its first derivatives are
too (a clamped cubic B-spline's value and slope at an end depend only on the two end controls).
The surface must then not depend on a frozen control — :meth:`MeshDeformation.check_surface`
raises if it does — so that freezing changes nothing on the surface.

A lattice that acts on some coordinates only (a 2D lattice in the ``x, y`` plane of an extruded
OpenFOAM mesh) is given ``coordinates=(0, 1)``; the other coordinates are left as they are.

For large meshes ``chunk`` embeds and moves the points in pieces (memory ``O(chunk)`` for the
basis instead of ``O(n)``; each :meth:`apply` re-embeds).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.deformer import CompositeDeformer, Deformer, Embedding
from ..errors import EmbeddingError, InputError
from ..io.volume_mesh import VolumeMesh

__all__ = ["MeshDeformation", "frozen_controls", "tolerant_deformer"]


def frozen_controls(deformer: Deformer, layers: int) -> NDArray:
    """Mask ``(n_control,)`` of the controls on the outer ``layers`` layers of every lattice.

    Deformers that are not lattices have no layers and freeze nothing.
    """
    from ..lattice.lattice import Lattice

    if layers < 0:
        raise InputError(f"`freeze_layers` must be >= 0, got {layers}")
    masks = []
    for part in deformer.parts:
        if isinstance(part, Lattice) and layers > 0:
            grid = np.zeros(part.shape, dtype=bool)
            for axis, n in enumerate(part.shape):
                if 2 * layers >= n:
                    raise InputError(
                        f"cannot freeze {layers} outer layer(s) of a lattice with {n} control "
                        f"points along axis {axis}: nothing would be left to move"
                    )
                sl = [slice(None)] * part.dim
                sl[axis] = slice(0, layers)
                grid[tuple(sl)] = True
                sl[axis] = slice(n - layers, n)
                grid[tuple(sl)] = True
            masks.append(grid.ravel())
        else:
            masks.append(np.zeros(part.n_control, dtype=bool))
    return np.concatenate(masks)


def tolerant_deformer(deformer: Deformer) -> Deformer:
    """The same deformer, but leaving points outside its lattices unmoved (``outside="ignore"``)."""
    from ..lattice.lattice import Lattice

    def relax(part: Deformer) -> Deformer:
        if isinstance(part, Lattice) and part.outside == "error":
            return Lattice(
                part.origin,
                part.lengths,
                part.shape,
                rotation=part.rotation,
                convention=part.convention,
                outside="ignore",
            )
        return part

    if isinstance(deformer, CompositeDeformer):
        return CompositeDeformer([relax(p) for p in deformer.parts])
    return relax(deformer)


class MeshDeformation:
    """A volume mesh embedded in a deformer.

    Parameters
    ----------
    deformer : Deformer
        The shape model's deformer (lattices are relaxed to leave outside points unmoved).
    mesh : VolumeMesh
    freeze_layers : int
        Outer control layers of each lattice held at zero displacement (0, 1 or 2; default 2).
    coordinates : sequence of int, optional
        Mesh coordinates the deformer acts on (default all ``d``; ``(0, 1)`` for a 2D lattice on
        a 3D mesh).
    chunk : int, optional
        Embed and move this many points at a time (streaming; nothing is kept between calls).

    Attributes
    ----------
    frozen : (n_control,) bool ndarray
        The frozen controls.
    """

    def __init__(
        self,
        deformer: Deformer,
        mesh: VolumeMesh,
        *,
        freeze_layers: int = 2,
        coordinates: Sequence[int] | None = None,
        chunk: int | None = None,
    ) -> None:
        self.mesh = mesh
        self.deformer = tolerant_deformer(deformer)
        coords = (
            tuple(range(mesh.dim)) if coordinates is None else tuple(int(c) for c in coordinates)
        )
        if len(coords) != self.deformer.dim or any(c < 0 or c >= mesh.dim for c in coords):
            raise InputError(
                f"`coordinates` {coords} must pick {self.deformer.dim} of the mesh's "
                f"{mesh.dim} coordinates"
            )
        self.coordinates = coords
        self.frozen = frozen_controls(self.deformer, freeze_layers)
        self.freeze_layers = int(freeze_layers)
        if chunk is not None and chunk < 1:
            raise InputError(f"`chunk` must be positive, got {chunk}")
        self.chunk = chunk
        self._embedding: Embedding | None = None
        if chunk is None:
            self._embedding = self.deformer.embed(self._local(np.asarray(mesh.points)))

    # ------------------------------------------------------------------ helpers
    def _local(self, pts: NDArray) -> NDArray:
        return np.ascontiguousarray(pts[:, self.coordinates])

    def _masked(self, D: ArrayLike) -> NDArray:
        arr = self.deformer.check_parameters(D).copy()
        arr[self.frozen] = 0.0
        return arr

    @property
    def embedding(self) -> Embedding:
        """The embedding of all mesh points (built on first use when streaming)."""
        if self._embedding is None:
            self._embedding = self.deformer.embed(self._local(np.asarray(self.mesh.points)))
        return self._embedding

    # ------------------------------------------------------------------ API
    def check_surface(self, points: ArrayLike) -> None:
        """Refuse a surface that a frozen control moves (freezing would change it).

        Parameters
        ----------
        points : (k, d) array_like
            Surface points in the deformer's coordinates.

        Raises
        ------
        EmbeddingError
            A surface point depends on a frozen control, or lies outside every lattice: the
            lattice does not enclose the surface with room for the frozen layers.
        """
        pts = np.asarray(points, dtype=np.float64)
        W = self.deformer.basis(pts)
        if self.frozen.any():
            touch = np.asarray(abs(W[:, np.flatnonzero(self.frozen)]).sum(axis=1)).ravel()
            if (touch > 0).any():
                i = int(np.flatnonzero(touch > 0)[0])
                raise EmbeddingError(
                    f"surface point {i} at {pts[i].tolist()} is moved by a frozen outer control "
                    f"layer ({int((touch > 0).sum())} of {len(pts)} surface points are): the "
                    f"lattice does not enclose the surface with {self.freeze_layers} free "
                    "layer(s) to spare; enlarge the lattice or freeze fewer layers"
                )
        rowsum = np.asarray(W.sum(axis=1)).ravel()
        if (rowsum < 0.5).any():
            i = int(np.flatnonzero(rowsum < 0.5)[0])
            raise EmbeddingError(f"surface point {i} at {pts[i].tolist()} is outside the lattice")

    def displacement(self, D: ArrayLike) -> NDArray:
        """Displacement of every mesh point ``(n, mesh.dim)`` (zero in untouched coordinates)."""
        Dm = self._masked(D)
        n = self.mesh.n_points
        out = np.zeros((n, self.mesh.dim))
        if self.chunk is None:
            out[:, self.coordinates] = self.embedding.displacement(Dm)
            return out
        pts = np.asarray(self.mesh.points)
        for a in range(0, n, self.chunk):
            b = min(n, a + self.chunk)
            emb = self.deformer.embed(self._local(pts[a:b]))
            out[a:b, self.coordinates] = emb.displacement(Dm)
        return out

    def apply(self, D: ArrayLike) -> NDArray:
        """Deformed mesh points ``(n, mesh.dim)``."""
        return np.asarray(self.mesh.points) + self.displacement(D)

    def deformed(self, D: ArrayLike) -> VolumeMesh:
        """The deformed mesh (same topology, markers and source)."""
        return self.mesh.with_points(self.apply(D))

    def apply_transpose(self, G: ArrayLike) -> NDArray:
        """Pull a per-point field ``G`` ``(n, mesh.dim)`` back to the controls ``(n_control, d)``.

        The vector–Jacobian product of :meth:`apply`: for ``dJ/dx`` on the mesh points it gives
        ``dJ/dD`` (zero on frozen controls).
        """
        g = np.asarray(G, dtype=np.float64)
        if g.shape != (self.mesh.n_points, self.mesh.dim):
            raise InputError(
                f"`G` must have shape {(self.mesh.n_points, self.mesh.dim)}, got {g.shape}"
            )
        gl = self._local(g)
        if self.chunk is None:
            out = np.asarray(self.embedding.apply_transpose(gl))
        else:
            out = np.zeros((self.deformer.n_control, self.deformer.dim))
            pts = np.asarray(self.mesh.points)
            for a in range(0, self.mesh.n_points, self.chunk):
                b = min(self.mesh.n_points, a + self.chunk)
                out += self.deformer.embed(self._local(pts[a:b])).apply_transpose(gl[a:b])
        out = out.copy()
        out[self.frozen] = 0.0
        return out

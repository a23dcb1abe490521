r"""The surface deformer: the parameters are the vertex displacements themselves.

For the model's own surface ``W = I``: ``T = T0 + D`` with ``D`` ``(n, d)``, one control per
vertex.  The energy (:mod:`shapeparam_igl.energies`) then lives on the surface — the paper's
"surface-based deformation" (footnote d).  Every shape parameter works unchanged, because they
only ever see vertex positions.

Other point sets
----------------
A point set that is not the rest surface itself is embedded by the *piecewise-linear extension* of
the vertex displacements: each point is attached to its closest point on the surface (a triangle
in 3D, a segment for a polyline) with that point's barycentric weights, so its row of ``W`` has
three (two) nonzeros summing to one.  Only points on the surface, within ``max_distance``, can be
embedded this way; others raise :class:`~shapeparam.errors.EmbeddingError` naming the first one.
(A surface displacement field does not define a deformation of the space around it: use a
volumetric backend — lattice or RBF — to move a volume mesh.)

Cost
----
The constrained system has ``d n + m`` unknowns (``n`` surface vertices, ``m`` parameter
values), so it grows with the surface resolution, unlike a lattice's ``d n_ctrl + m``.  The model
solves it with the sparse KKT factorization above ``shapeparam.core.solver.DENSE_LIMIT`` unknowns
and reuses the factorization across target changes when the problem is linear.
"""

from __future__ import annotations

from typing import Any, ClassVar

import igl
import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from shapeparam.core.deformer import Deformer, Embedding
from shapeparam.errors import EmbeddingError, InputError
from shapeparam.geometry import Geometry, as_points

from .operators import polyline_operators, spokes, triangle_operators

__all__ = ["IdentityEmbedding", "SurfaceDeformer"]

#: default ``max_distance`` as a fraction of the surface's largest extent
ON_SURFACE_RTOL = 1e-6


class SurfaceDeformer(Deformer):
    """Surface-based deformation: one control per vertex, ``W = I`` on the surface.

    Parameters
    ----------
    geometry : Geometry
        A triangulated surface (``faces``), or a polyline (no faces: consecutive vertices are
        joined, and the last to the first if ``closed``).
    max_distance : float, optional
        How far from the surface a point of another point set may be to be embedded by the
        piecewise-linear extension; default ``1e-6`` times the largest extent.

    Raises
    ------
    InputError
        Fewer than two vertices, a degenerate face or segment, a vertex in no face.

    Attributes
    ----------
    reproduces_affine : bool
        True: ``W = I`` on the surface and the barycentric extension reproduces affine maps.
    supported_dims : tuple of int
        ``(2, 3)``.
    """

    name: ClassVar[str] = "surface"
    option_names: ClassVar[tuple[str, ...]] = ("max_distance",)
    reproduces_affine: ClassVar[bool] = True
    supported_dims: ClassVar[tuple[int, ...]] = (2, 3)

    def __init__(self, geometry: Geometry, *, max_distance: float | None = None) -> None:
        if not isinstance(geometry, Geometry):
            raise InputError(f"`geometry` must be a shapeparam Geometry, got {type(geometry)!r}")
        if geometry.n_points < 2:
            raise InputError("the surface backend needs at least two vertices")
        self._points = np.array(geometry.points)
        self._points.setflags(write=False)
        self._faces = None if geometry.faces is None else np.array(geometry.faces)
        self._edges = None if self._faces is not None else np.asarray(geometry.edges)
        if self._faces is not None:
            self._S, self._mass = triangle_operators(self._points, self._faces)
        else:
            self._S, self._mass = polyline_operators(self._points, self._edges)
        size = max(float(np.ptp(self._points, axis=0).max()), 1e-300)
        if max_distance is not None and not (np.isfinite(max_distance) and max_distance >= 0):
            raise InputError(f"`max_distance` must be a nonnegative number, got {max_distance!r}")
        self._max_distance = ON_SURFACE_RTOL * size if max_distance is None else float(max_distance)
        self._spokes: tuple[NDArray, NDArray] | None = None

    @classmethod
    def for_geometry(cls, geometry: Geometry, **options: Any) -> SurfaceDeformer:
        """The surface deformer of ``geometry`` (options: ``max_distance``)."""
        deformer = cls(geometry, **options)
        deformer.recipe = dict(options)
        return deformer

    @property
    def max_distance(self) -> float:
        """How far from the surface an embedded point may be."""
        return self._max_distance

    # ------------------------------------------------------------------ properties
    @property
    def dim(self) -> int:
        return int(self._points.shape[1])

    @property
    def n_control(self) -> int:
        return int(self._points.shape[0])

    @property
    def control_points(self) -> NDArray:
        """The rest vertices ``(n, d)``."""
        return self._points

    @property
    def faces(self) -> NDArray | None:
        """Triangles ``(f, 3)``, or ``None`` for a polyline."""
        return self._faces

    @property
    def stiffness(self) -> sps.csr_array:
        """Scalar stiffness (minus the cotangent Laplacian) ``(n, n)``, PSD."""
        return self._S

    @property
    def mass(self) -> NDArray:
        """Lumped vertex masses ``(n,)`` (Voronoi areas or half segment lengths)."""
        return self._mass

    @property
    def spokes(self) -> tuple[NDArray, NDArray]:
        """Undirected edges ``(e, 2)`` and their stiffness weights ``(e,)``."""
        if self._spokes is None:
            self._spokes = spokes(self._S)
        return self._spokes

    # ------------------------------------------------------------------ basis
    def _is_rest(self, pts: NDArray) -> bool:
        return pts.shape == self._points.shape and bool(np.array_equal(pts, self._points))

    def basis(self, points: ArrayLike) -> sps.csr_array:
        """``W`` ``(k, n)``: the identity for the rest surface, else barycentric rows.

        Raises
        ------
        EmbeddingError
            A point farther than ``max_distance`` from the surface.
        """
        pts = as_points(points, dim=self.dim)
        if self._is_rest(pts):
            return sps.csr_array(sps.identity(self.n_control, format="csr"))
        return self._barycentric(pts)

    def embed(self, points: ArrayLike) -> Embedding:
        pts = as_points(points, dim=self.dim)
        if self._is_rest(pts):
            return IdentityEmbedding(pts)
        return Embedding(pts, self._barycentric(pts))

    def _barycentric(self, pts: NDArray) -> sps.csr_array:
        if self._faces is not None:
            idx, weights, dist = _closest_on_triangles(pts, self._points, self._faces)
        else:
            idx, weights, dist = _closest_on_segments(pts, self._points, self._edges)
        far = np.flatnonzero(dist > self._max_distance)
        if far.size:
            i = int(far[0])
            raise EmbeddingError(
                f"point {i} {pts[i].tolist()} is {dist[i]:.3g} from the surface (more than "
                f"`max_distance` = {self._max_distance:.3g}): the surface backend only embeds points "
                "on the surface; use a volumetric backend (lattice, rbf) for the space around it"
            )
        k = idx.shape[1]
        rows = np.repeat(np.arange(pts.shape[0]), k)
        W = sps.csr_array(
            (weights.ravel(), (rows, idx.ravel())), shape=(pts.shape[0], self.n_control)
        )
        W.sum_duplicates()
        return W

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "dim": self.dim,
            "n_control": self.n_control,
            "kind": "triangles" if self._faces is not None else "polyline",
        }

    def __repr__(self) -> str:
        kind = "triangles" if self._faces is not None else "polyline"
        return f"<SurfaceDeformer {kind} n={self.n_control} d={self.dim}>"


class IdentityEmbedding(Embedding):
    """The rest surface in its own surface deformer: ``W = I``, applied without a product."""

    def __init__(self, points: NDArray) -> None:
        super().__init__(points)

    def _compute_basis(self) -> sps.csr_array:
        return sps.csr_array(sps.identity(self.n_points, format="csr"))

    @property
    def n_control(self) -> int:
        return self.n_points

    def displacement(self, D: NDArray) -> NDArray:
        return np.array(D, dtype=np.float64).reshape(self.points.shape)

    def apply_transpose(self, G: NDArray) -> NDArray:
        return np.array(G, dtype=np.float64)

    def rows(self, vertices: ArrayLike) -> sps.csr_array:
        idx = np.asarray(vertices, dtype=np.int64).ravel()
        return sps.csr_array(
            (np.ones(idx.size), (np.arange(idx.size), idx)), shape=(idx.size, self.n_points)
        )


def _closest_on_triangles(pts: NDArray, V: NDArray, F: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Closest triangle, its barycentric weights ``(k, 3)`` and the distance, per point."""
    d = V.shape[1]
    if d == 2:  # libigl's distance query is 3D: lift the planar mesh
        V3 = np.hstack([V, np.zeros((V.shape[0], 1))])
        P3 = np.hstack([pts, np.zeros((pts.shape[0], 1))])
    else:
        V3, P3 = V, pts
    sq, face, closest = igl.point_mesh_squared_distance(
        np.ascontiguousarray(P3), np.ascontiguousarray(V3), np.ascontiguousarray(F, dtype=np.int64)
    )
    face = np.asarray(face, dtype=np.int64)
    tri = F[face]
    bary = igl.barycentric_coordinates(
        np.ascontiguousarray(closest), V3[tri[:, 0]], V3[tri[:, 1]], V3[tri[:, 2]]
    )
    bary = np.asarray(bary)
    bary[np.abs(bary) < 1e-14] = 0.0
    bary /= bary.sum(axis=1, keepdims=True)
    return tri, bary, np.sqrt(np.maximum(np.asarray(sq), 0.0))


def _closest_on_segments(
    pts: NDArray, V: NDArray, E: NDArray, k: int = 8
) -> tuple[NDArray, NDArray, NDArray]:
    """Closest segment (among the ``k`` with the nearest midpoints), its weights ``(k, 2)``."""
    a, b = V[E[:, 0]], V[E[:, 1]]
    k = min(k, E.shape[0])
    _, cand = cKDTree(0.5 * (a + b)).query(pts, k=k)
    cand = cand.reshape(pts.shape[0], k)
    ab = b[cand] - a[cand]  # (n, k, d)
    t = np.einsum("nkd,nkd->nk", pts[:, None] - a[cand], ab) / np.einsum("nkd,nkd->nk", ab, ab)
    t = np.clip(t, 0.0, 1.0)
    proj = a[cand] + t[..., None] * ab
    dist = np.linalg.norm(pts[:, None] - proj, axis=2)
    best = np.argmin(dist, axis=1)
    rows = np.arange(pts.shape[0])
    seg = cand[rows, best]
    tb = t[rows, best]
    tb[tb < 1e-14] = 0.0
    tb[tb > 1 - 1e-14] = 1.0
    return E[seg], np.stack([1.0 - tb, tb], axis=1), dist[rows, best]

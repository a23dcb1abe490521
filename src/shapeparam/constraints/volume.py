r"""Volume enclosed by a closed, consistently oriented triangulation (divergence theorem).

.. math::  V = \frac{s}{6} \sum_{f = (a, b, c)} a \cdot (b \times c),

with the sign ``s = ±1`` fixed on the baseline so that ``V > 0`` whichever way the faces are
oriented.  ``V`` is a cubic polynomial of the vertices:

.. math::  \frac{\partial V}{\partial a} = \frac{s}{6} \sum_{f \ni a} b \times c, \qquad
           \frac{\partial^2 V}{\partial a\, \partial b} = -\frac{s}{6} \sum_{f = (a, b, c)}
           [c]_\times \quad (\text{and cyclically}),

so the Hessian has one skew 3×3 block per directed edge.  The formula is only the enclosed volume
when every edge is shared by exactly two faces that traverse it in opposite directions; the
parameter checks this on binding and names the first offending edge.  For a closed surface ``V``
is translation invariant, so coordinates are taken relative to the centroid of the vertices,
which keeps the rounding error at the level of the body's own size (1e-15 relative).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry
from ._common import NonlinearParameter, assemble_blocks, describe_with, scatter_gradient, skew
from .surface_area import local_faces

__all__ = ["EnclosedVolume", "check_closed"]


def check_closed(faces: NDArray, what: str) -> None:
    """Check that triangles form a closed, manifold, consistently oriented surface.

    Every undirected edge must be used by exactly two faces, once in each direction.

    Parameters
    ----------
    faces : (m, 3) int ndarray
    what : str
        The parameter's label, for messages.

    Raises
    ------
    InputError
        Naming the first edge that is a boundary edge (open surface), is shared by more than two
        faces (non-manifold), or is traversed twice in the same direction (inconsistent
        orientation).
    """
    m = faces.shape[0]
    tails = faces.ravel()
    heads = faces[:, [1, 2, 0]].ravel()
    owner = np.repeat(np.arange(m), 3)
    n = int(faces.max()) + 1
    lo, hi = np.minimum(tails, heads), np.maximum(tails, heads)
    undirected = lo * n + hi
    keys, inverse, counts = np.unique(undirected, return_inverse=True, return_counts=True)
    bad = np.flatnonzero(counts != 2)
    if bad.size:
        e = int(bad[0])
        a, b = divmod(int(keys[e]), n)
        users = owner[inverse == e].tolist()
        if counts[e] == 1:
            raise InputError(f"{what}: the surface is open: edge ({a}, {b}) belongs to face "
                             f"{users[0]} only; the enclosed volume needs a closed surface")
        raise InputError(f"{what}: the surface is non-manifold: edge ({a}, {b}) is shared by "
                         f"{counts[e]} faces {users}")
    directed = tails * n + heads
    dkeys, dinv, dcounts = np.unique(directed, return_inverse=True, return_counts=True)
    twice = np.flatnonzero(dcounts > 1)
    if twice.size:
        e = int(twice[0])
        a, b = divmod(int(dkeys[e]), n)
        users = owner[dinv == e].tolist()
        raise InputError(f"{what}: inconsistent orientation: faces {users} both traverse edge "
                         f"{a} -> {b}; orient all faces the same way (outward or inward)")


class EnclosedVolume(NonlinearParameter):
    """The volume enclosed by a closed triangulation (one or several closed shells).

    Parameters
    ----------
    faces : (m, 3) array_like of int
        Triangles in the geometry's vertex numbering, forming a closed oriented surface.
    name : str, optional

    Raises
    ------
    InputError
        An open, non-manifold or inconsistently oriented surface (on binding, naming the edge),
        a zero volume on the baseline, or a 2D geometry.

    Examples
    --------
    >>> import trimesh
    >>> from shapeparam.geometry import Geometry
    >>> box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    >>> g = Geometry(box.vertices, faces=box.faces)
    >>> v = EnclosedVolume.of(g); v.bind(g)
    >>> round(float(v.value(g.points[v.vertices])[0]), 12)
    6.0
    """

    kind: ClassVar[str] = "volume"

    def __init__(self, faces: ArrayLike, *, name: str | None = None) -> None:
        faces_g, verts, local = local_faces(faces, name or self.kind)
        super().__init__(verts, name=name)
        self.faces = faces_g
        self._local = local
        self._sign = 1.0

    @classmethod
    def of(cls, geometry: Geometry, *, name: str | None = None) -> EnclosedVolume:
        """The volume enclosed by all of ``geometry``'s faces."""
        if geometry.faces is None:
            raise InputError("EnclosedVolume.of needs a geometry with faces")
        return cls(geometry.faces, name=name)

    @property
    def size(self) -> int:
        return 1

    def labels(self) -> list[str]:
        return ["volume"]

    def _check_rest(self, geometry: Geometry, P: NDArray) -> None:
        self._require_dim(geometry, (3,))
        check_closed(self.faces, self.label)
        self._sign = 1.0
        v = float(self._signed(P))
        extent = float(np.max(P.max(axis=0) - P.min(axis=0)))
        if abs(v) <= 1e-12 * extent**3:
            raise InputError(f"{self.label}: the surface encloses no volume on the baseline")
        self._sign = 1.0 if v > 0 else -1.0

    def _corners(self, P: NDArray) -> NDArray:
        P = np.asarray(P, dtype=np.float64)
        return (P - P.mean(axis=0))[self._local]  # (m, 3 corners, 3)

    def _signed(self, P: NDArray) -> float:
        X = self._corners(P)
        return float(np.einsum("ij,ij->", X[:, 0], np.cross(X[:, 1], X[:, 2]))) / 6.0

    def value(self, P: NDArray) -> NDArray:
        return np.array([self._sign * self._signed(P)])

    def jacobian(self, P: NDArray) -> sps.csr_array:
        X = self._corners(P)
        a, b, c = X[:, 0], X[:, 1], X[:, 2]
        g = np.stack([np.cross(b, c), np.cross(c, a), np.cross(a, b)], axis=1)
        row = scatter_gradient(self._local, g, self.vertices.size) * (self._sign / 6.0)
        return sps.csr_array(row[None, :])

    def hessian(self, P: NDArray, weights: NDArray) -> sps.csr_array:
        w = float(np.asarray(weights).reshape(-1)[0]) * self._sign / 6.0
        X = self._corners(P)
        H = np.zeros((X.shape[0], 9, 9))
        # ∂²(a·(b×c))/∂a∂b = −[c]×, ∂b∂c = −[a]×, ∂c∂a = −[b]×; transposes below the diagonal
        for p, q, r in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
            S = -w * skew(X[:, r])
            H[:, 3 * p:3 * p + 3, 3 * q:3 * q + 3] = S
            H[:, 3 * q:3 * q + 3, 3 * p:3 * p + 3] = -S
        return assemble_blocks(self._local, H, self.vertices.size)

    def describe(self) -> dict[str, Any]:
        return describe_with(self, faces=self.faces.tolist())

r"""Surface area of a triangulation, or of a subset of its faces: :math:`A = \sum_f \tfrac12 |N_f|`.

For a face ``(a, b, c)`` let :math:`N = (b-a)\times(c-a) = a\times b + b\times c + c\times a` and
:math:`\hat n = N/|N|`.  Then :math:`\partial N/\partial(a, b, c) = G = [\,[c-b]_\times,\;
[a-c]_\times,\; [b-a]_\times\,]` and

.. math::  \nabla A_f = \tfrac12 G^T \hat n
           = \tfrac12 \bigl((b-c)\times\hat n,\; (c-a)\times\hat n,\; (a-b)\times\hat n\bigr),

.. math::  \nabla^2 A_f = \tfrac12 \Bigl( \frac{G^T (I - \hat n \hat n^T) G}{|N|}
           + \nabla^2 (\hat n \cdot N)\big|_{\hat n\ \text{fixed}} \Bigr),

the last term having blocks :math:`-[\hat n]_\times` at ``(a, b), (b, c), (c, a)`` and their
transposes.  Values, gradients and Hessians are vectorised over faces.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..core.parameter import TargetDomain
from ..errors import InputError
from ..geometry import Geometry
from ._common import NonlinearParameter, assemble_blocks, describe_with, scatter_gradient, skew

__all__ = ["SurfaceArea", "local_faces"]


def local_faces(faces: ArrayLike, what: str) -> tuple[NDArray, NDArray, NDArray]:
    """Validate triangles and renumber them on the vertices they use.

    Returns
    -------
    faces : (m, 3) int64 ndarray
        The faces in global numbering.
    vertices : (k,) int64 ndarray
        Sorted unique vertices used.
    local : (m, 3) int64 ndarray
        The faces in positions of ``vertices``.
    """
    arr = np.asarray(faces)
    if arr.dtype.kind not in "iu":
        raise InputError(f"{what}: `faces` must be integers, got {arr.dtype}")
    arr = arr.astype(np.int64)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0:
        raise InputError(f"{what}: `faces` must be a non-empty (m, 3) array, got shape {arr.shape}")
    rep = (arr[:, 0] == arr[:, 1]) | (arr[:, 1] == arr[:, 2]) | (arr[:, 2] == arr[:, 0])
    if rep.any():
        f = int(np.flatnonzero(rep)[0])
        raise InputError(f"{what}: face {f} {arr[f].tolist()} repeats a vertex")
    verts, inverse = np.unique(arr, return_inverse=True)
    return arr, verts, inverse.reshape(arr.shape)


def face_normals(P: NDArray, local: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Corners ``(m, 3, 3)``, area vectors ``N`` ``(m, 3)`` and their lengths ``(m,)``."""
    X = P[local]
    N = np.cross(X[:, 1] - X[:, 0], X[:, 2] - X[:, 0])
    return X, N, np.linalg.norm(N, axis=1)


class SurfaceArea(NonlinearParameter):
    """The area of a set of triangles (a whole surface or a patch of it).

    Parameters
    ----------
    faces : (m, 3) array_like of int
        Triangles in the geometry's vertex numbering.
    name : str, optional

    Raises
    ------
    InputError
        A face repeating a vertex, a face of zero area on the baseline, a 2D geometry.
    """

    kind: ClassVar[str] = "surface-area"
    target_domain = TargetDomain(0.0, open_lower=True, reason="a surface area is positive")

    def __init__(self, faces: ArrayLike, *, name: str | None = None) -> None:
        faces_g, verts, local = local_faces(faces, name or self.kind)
        super().__init__(verts, name=name)
        self.faces = faces_g
        self._local = local

    @classmethod
    def of(
        cls, geometry: Geometry, faces: ArrayLike | None = None, *, name: str | None = None
    ) -> SurfaceArea:
        """The area of ``geometry``'s triangles, or of the faces with indices ``faces``."""
        if geometry.faces is None:
            raise InputError("SurfaceArea.of needs a geometry with faces")
        sel = geometry.faces if faces is None else geometry.faces[np.asarray(faces, dtype=np.int64)]
        return cls(sel, name=name)

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[SurfaceArea]:
        """Instances for the plugin test kit: a patch and the whole surface (3D only)."""
        if geometry.dim != 3 or geometry.faces is None:
            return []
        return [cls(geometry.faces[:12]), cls(geometry.faces)]

    @property
    def size(self) -> int:
        return 1

    def labels(self) -> list[str]:
        return ["area"]

    def _check_rest(self, geometry: Geometry, P: NDArray) -> None:
        self._require_dim(geometry, (3,))
        _, _, nn = face_normals(P, self._local)
        tiny = nn <= 1e-14 * self.length_scale**2
        if tiny.any():
            f = int(np.flatnonzero(tiny)[0])
            raise InputError(
                f"{self.label}: face {self.faces[f].tolist()} has zero area on the baseline"
            )

    def _normals(self, P: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        X, N, nn = face_normals(np.asarray(P, dtype=np.float64), self._local)
        if (nn <= 1e-300).any():
            f = int(np.flatnonzero(nn <= 1e-300)[0])
            raise self._degenerate(f"face {self.faces[f].tolist()} has collapsed to zero area")
        return X, N / nn[:, None], nn

    def value(self, P: NDArray) -> NDArray:
        _, _, nn = face_normals(np.asarray(P, dtype=np.float64), self._local)
        return np.array([0.5 * float(nn.sum())])

    def jacobian(self, P: NDArray) -> sps.csr_array:
        X, n, _ = self._normals(P)
        a, b, c = X[:, 0], X[:, 1], X[:, 2]
        g = 0.5 * np.stack([np.cross(b - c, n), np.cross(c - a, n), np.cross(a - b, n)], axis=1)
        return sps.csr_array(scatter_gradient(self._local, g, self.vertices.size)[None, :])

    def hessian(self, P: NDArray, weights: NDArray) -> sps.csr_array:
        w = float(np.asarray(weights).reshape(-1)[0])
        X, n, nn = self._normals(P)
        a, b, c = X[:, 0], X[:, 1], X[:, 2]
        G = np.concatenate([skew(c - b), skew(a - c), skew(b - a)], axis=2)  # (m, 3, 9)
        proj = np.eye(3) - n[:, :, None] * n[:, None, :]
        H = np.einsum("mki,mkl,mlj->mij", G, proj, G) / nn[:, None, None]
        S = -skew(n)  # ∇²(n̂·N) block (a, b) = (b, c) = (c, a)
        for p, q in ((0, 1), (1, 2), (2, 0)):
            H[:, 3 * p : 3 * p + 3, 3 * q : 3 * q + 3] += S
            H[:, 3 * q : 3 * q + 3, 3 * p : 3 * p + 3] -= S
        return assemble_blocks(self._local, 0.5 * w * H, self.vertices.size)

    def describe(self) -> dict[str, Any]:
        return describe_with(self, faces=self.faces.tolist())

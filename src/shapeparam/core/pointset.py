r"""Point sets: any points moved by the same deformation as the surface.

A CFD surface or volume mesh, the poles of a CAD patch, the nodes of a structural model or a
probe line: each is embedded once in the deformer (:meth:`Deformer.embed`) and then follows the
control displacements ``D`` through its own basis rows,

.. math::  P(D) = P_0 + W_P D, \qquad \frac{dP}{dD} = W_P \otimes I_d .

A :class:`PointSet` is a thin, public object over that :class:`~shapeparam.core.deformer.Embedding`:
applying it costs its own product only, and its derivatives (``jacobian``, ``jvp``, ``vjp``) are
exact because the map is linear.  Points outside a clamped lattice follow the lattice's
``outside`` policy (raise, stay put or extrapolate), decided when the set is embedded.

Examples
--------
>>> import numpy as np, shapeparam as sp
>>> lat = sp.Lattice(origin=(0.0, 0.0), lengths=(1.0, 1.0), shape=(4, 4))
>>> probe = PointSet.embed("probe", lat, [[0.5, 0.5], [0.25, 0.75]])
>>> D = np.zeros((lat.n_control, 2)); D[:, 1] = 0.1
>>> bool(np.allclose(probe.apply(D), [[0.5, 0.6], [0.25, 0.85]]))
True
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .deformer import Deformer, Embedding, expand_basis

__all__ = ["PointSet"]


class PointSet:
    """A named set of points embedded in a deformer.

    Parameters
    ----------
    name : str
        The set's name (unique within its owner).
    embedding : Embedding
        The points at rest and their basis rows ``W_P`` ``(n, n_control)``.
    dim : int
        Spatial dimension d.
    """

    def __init__(self, name: str, embedding: Embedding, dim: int) -> None:
        if not isinstance(name, str) or not name:
            raise InputError(f"a point set name must be a non-empty string, got {name!r}")
        if not isinstance(embedding, Embedding):
            raise InputError(f"point set {name!r}: expected an Embedding, got {type(embedding)!r}")
        self.name = name
        self.embedding = embedding
        self.dim = int(dim)
        self._jacobian: sps.csr_array | None = None

    @classmethod
    def embed(cls, name: str, deformer: Deformer, points: ArrayLike) -> PointSet:
        """Embed ``points`` ``(n, d)`` (rest configuration) in ``deformer`` as a point set.

        Raises
        ------
        EmbeddingError
            A point the deformer cannot embed (outside a clamped lattice with
            ``outside="error"``); the message names the point set and the point.
        InputError
            Points of the wrong dimension or non-finite.
        """
        from ..errors import EmbeddingError

        try:
            emb = deformer.embed(points)
        except EmbeddingError as exc:
            raise EmbeddingError(f"point set {name!r}: {exc}") from exc
        except InputError as exc:
            raise InputError(f"point set {name!r}: {exc}") from exc
        return cls(name, emb, deformer.dim)

    # ------------------------------------------------------------------ sizes
    @property
    def points0(self) -> NDArray:
        """Rest coordinates ``P_0`` ``(n, d)``."""
        return self.embedding.points

    @property
    def n_points(self) -> int:
        """Number of points n."""
        return self.embedding.n_points

    @property
    def n_dof(self) -> int:
        """Number of scalar deformation parameters ``n_control * d`` (columns of the jacobian)."""
        return self.embedding.n_control * self.dim

    def _D(self, D: ArrayLike, what: str = "D") -> NDArray:
        arr = np.asarray(D, dtype=np.float64)
        n_c = self.embedding.n_control
        if arr.ndim == 1 and arr.size == n_c * self.dim:
            arr = arr.reshape(n_c, self.dim)
        if arr.shape != (n_c, self.dim):
            raise InputError(
                f"point set {self.name!r}: `{what}` must have shape {(n_c, self.dim)} "
                f"or ({n_c * self.dim},), got {arr.shape}"
            )
        return arr

    # ------------------------------------------------------------------ maps
    def apply(self, D: ArrayLike) -> NDArray:
        """Deformed coordinates ``P_0 + W_P D`` ``(n, d)`` for ``D`` ``(n_control, d)``."""
        return self.embedding.apply(self._D(D))

    def jvp(self, dD: ArrayLike) -> NDArray:
        """Jacobian–vector product: the points' motion ``W_P dD`` ``(n, d)`` for a control
        direction ``dD`` ``(n_control, d)`` (or flat)."""
        return np.asarray(self.embedding.displacement(self._D(dD, "dD")))

    def vjp(self, G: ArrayLike) -> NDArray:
        """Vector–Jacobian product ``W_Pᵀ G`` ``(n_control, d)`` of a per-point field ``G``
        ``(n, d)`` (e.g. ``dJ/dP`` from an adjoint solver)."""
        arr = np.asarray(G, dtype=np.float64)
        if arr.shape != (self.n_points, self.dim):
            raise InputError(
                f"point set {self.name!r}: the field must have shape "
                f"{(self.n_points, self.dim)}, got {arr.shape}"
            )
        return np.asarray(self.embedding.apply_transpose(arr))

    def jacobian(self) -> sps.csr_array:
        """``dP/dD = W_P ⊗ I_d`` ``(n d, n_control d)`` sparse; row ``i d + j`` is coordinate
        ``j`` of point ``i`` (built on first use and kept: the map is linear)."""
        if self._jacobian is None:
            self._jacobian = expand_basis(self.embedding.basis, self.dim)
        return self._jacobian

    def fields(self, dD: ArrayLike) -> NDArray:
        """Many directions at once: ``(W_P ⊗ I_d) dD`` ``(n d, p)`` for ``dD`` ``(n_control d, p)``
        columns, through the embedding's fast product."""
        arr = np.asarray(dD, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[0] != self.n_dof:
            raise InputError(
                f"point set {self.name!r}: directions must have shape ({self.n_dof}, p), "
                f"got {arr.shape}"
            )
        p = arr.shape[1]
        out = np.asarray(self.embedding.displacement(arr.reshape(-1, self.dim * p)))
        return out.reshape(-1, p)

    def __repr__(self) -> str:
        return f"PointSet({self.name!r}, n_points={self.n_points}, dim={self.dim})"

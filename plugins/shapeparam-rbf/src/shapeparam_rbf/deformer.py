r"""The RBF deformer: displacements of RBF centres, interpolated to every point.

The deformation parameters ``D`` ``(m, d)`` are displacements of ``m`` centres ``c``.  Every
coordinate of the displacement field is the RBF interpolant of the centre displacements
(:mod:`shapeparam_rbf.interpolation`), so

.. math::  T = T_0 + W D, \qquad W(x) = [\,\varphi(x, c)\;\; P(x)\,]\, M^{-1} [I;\ 0],

linear in ``D`` with one scalar basis ``W`` ``(n, m)`` shared by the coordinates.  With the affine
polynomial part (``degree=1``, the default) moving the centres by an affine map ``x ↦ Ax + t``
moves every point by that map: the interpolant of affine data is the affine function itself.

Storage: a global kernel (thin-plate, biharmonic, multiquadric, Gaussian) gives a dense ``W``,
stored as an ``(n, m)`` ndarray per embedded point set.  A compactly supported kernel
(Wendland C2) keeps ``Φ(x, c)`` sparse and applies ``W`` through the sparse factorization of the
interpolation matrix, so no ``n × m`` array is formed (only :attr:`RBFEmbedding.basis`, if asked
for, is dense).

Examples
--------
>>> import numpy as np
>>> from shapeparam.geometry import Geometry
>>> rbf = RBFDeformer.around(Geometry(np.array([[0.0, 0.0], [1.0, 0.5]])), grid_shape=3)
>>> A = np.array([[1.1, 0.2], [0.0, 0.9]])
>>> D = rbf.control_points @ (A - np.eye(2)).T          # centres moved by x -> A x
>>> x = np.array([[0.3, 0.2], [0.7, 0.4]])
>>> bool(np.allclose(rbf.deform(x, D), x @ A.T))
True
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from shapeparam.core.deformer import Deformer, Embedding
from shapeparam.errors import InputError
from shapeparam.geometry import Geometry, as_points

from .centres import farthest_point_indices, grid_centres
from .centres import grid_shape as _grid_shape
from .interpolation import Interpolation
from .kernels import DEFAULT_KERNEL, Kernel, get_kernel

__all__ = ["RBFDeformer", "RBFEmbedding", "default_length_scale"]

#: rows of ``Φ(x, c)`` evaluated at a time for a global kernel (bounds temporary memory)
CHUNK = 16384
#: default length scale = this factor times the typical centre spacing (per kernel)
LENGTH_FACTOR = {"wendland-c2": 3.0, "multiquadric": 1.0, "gaussian": 1.0}


def default_length_scale(centres: NDArray, kernel: Kernel) -> float | None:
    """Typical spacing of ``centres`` times :data:`LENGTH_FACTOR`; ``None`` if unscaled.

    The spacing is the median distance to the ``2d``-th nearest centre, which on a grid is the
    *coarsest* grid step, so a compact support always reaches across a cell.
    """
    if not kernel.scaled:
        return None
    m, d = centres.shape
    k = min(2 * d, m - 1)
    if k < 1:
        return 1.0
    dist, _ = cKDTree(centres).query(centres, k=k + 1)
    return LENGTH_FACTOR.get(kernel.name, 1.0) * float(np.median(dist[:, k]))


class RBFDeformer(Deformer):
    """Radial-basis-function deformation driven by the displacements of centres.

    Parameters
    ----------
    centres : (m, d) array_like
        Distinct centre positions (anywhere: on the surface, around it, on a grid).
    kernel : str or Kernel
        Name in :data:`shapeparam_rbf.kernels.KERNELS` (default ``"thin-plate"``).
    length_scale : float, optional
        Support radius (Wendland) or shape length (multiquadric, Gaussian); default a multiple
        of the centre spacing (:func:`default_length_scale`).  Ignored by scale-free kernels.
    degree : int, optional
        Polynomial degree: ``1`` (affine, the default; affine motions are reproduced), ``0``
        (constants) or ``-1`` (none); at least the kernel's ``min_degree``.

    Raises
    ------
    InputError
        Unknown kernel, degree below the kernel's minimum, nonpositive length scale, coincident
        or degenerate centres.

    Attributes
    ----------
    reproduces_affine : bool
        ``degree >= 1``: the contract test kit then checks exact affine reproduction.
    supported_dims : tuple of int
        ``(2, 3)``.
    """

    name: ClassVar[str] = "rbf"
    supported_dims: ClassVar[tuple[int, ...]] = (2, 3)
    option_names: ClassVar[tuple[str, ...]] = (
        "centres",
        "grid_shape",
        "padding",
        "n_centres",
        "kernel",
        "length_scale",
        "degree",
    )

    def __init__(
        self,
        centres: ArrayLike,
        kernel: str | Kernel = DEFAULT_KERNEL,
        *,
        length_scale: float | None = None,
        degree: int | None = None,
    ) -> None:
        c = as_points(centres, name="centres")
        self._kernel = get_kernel(kernel)
        deg = 1 if degree is None else degree
        if isinstance(deg, bool) or deg not in (-1, 0, 1):
            raise InputError(f"`degree` must be -1, 0 or 1, got {degree!r}")
        if deg < self._kernel.min_degree:
            raise InputError(
                f"kernel {self._kernel.name!r} needs `degree` >= {self._kernel.min_degree}, "
                f"got {deg}"
            )
        if self._kernel.scaled:
            ls = default_length_scale(c, self._kernel) if length_scale is None else length_scale
            if not np.isfinite(ls) or ls <= 0:
                raise InputError(f"`length_scale` must be a positive number, got {length_scale!r}")
            ls = float(ls)
        else:
            ls = None
        self._centres = c
        self._centres.setflags(write=False)
        self._degree = int(deg)
        self._length_scale = ls
        self._interp = Interpolation(c, self._kernel, self._degree, ls)

    # ------------------------------------------------------------------ construction
    @classmethod
    def around(
        cls,
        geometry: Geometry | ArrayLike,
        grid_shape: int | Sequence[int] = 5,
        padding: float = 0.1,
        **kw: Any,
    ) -> RBFDeformer:
        """Centres on a regular grid over the padded bounding box of ``geometry`` (like a lattice).

        ``**kw`` goes to :class:`RBFDeformer` (``kernel``, ``length_scale``, ``degree``).
        """
        pts = geometry.points if isinstance(geometry, Geometry) else as_points(geometry)
        rbf = cls(grid_centres(pts, grid_shape, padding), **kw)
        rbf._grid_shape = _grid_shape(grid_shape, pts.shape[1])
        rbf.recipe = {
            "centres": "grid",
            "grid_shape": list(rbf._grid_shape),
            "padding": padding,
            **kw,
        }
        return rbf

    @classmethod
    def on_surface(
        cls, geometry: Geometry | ArrayLike, n_centres: int = 64, **kw: Any
    ) -> RBFDeformer:
        """Centres at a farthest-point subset of the surface vertices.

        ``**kw`` goes to :class:`RBFDeformer`.  With ``degree=1`` the vertices chosen must not
        all lie on one line (2D) or plane (3D).
        """
        pts = geometry.points if isinstance(geometry, Geometry) else as_points(geometry)
        if isinstance(n_centres, bool) or not float(n_centres).is_integer() or n_centres < 1:
            raise InputError(f"`n_centres` must be a positive integer, got {n_centres!r}")
        idx = farthest_point_indices(pts, min(int(n_centres), pts.shape[0]))
        rbf = cls(pts[idx], **kw)
        rbf._surface_indices = idx
        rbf.recipe = {"centres": "surface", "n_centres": n_centres, **kw}
        return rbf

    @classmethod
    def for_geometry(cls, geometry: Geometry, **options: Any) -> RBFDeformer:
        """Build an RBF deformer for ``geometry`` (selection by name).

        Parameters
        ----------
        geometry : Geometry
        **options
            ``centres``: ``"grid"`` (default; with ``grid_shape``, default 5 per axis, and
            ``padding``), ``"surface"`` (with ``n_centres``, default 64) or an ``(m, d)`` array;
            plus ``kernel``, ``length_scale``, ``degree``.
        """
        options = dict(options)
        centres = options.pop("centres", "grid")
        if isinstance(centres, str):
            if centres == "grid":
                return cls.around(geometry, **options)
            if centres == "surface":
                return cls.on_surface(geometry, **options)
            raise InputError(
                f"`centres` must be 'grid', 'surface' or an (m, d) array, got {centres!r}"
            )
        return cls(centres, **options)

    def get_options(self) -> dict[str, Any]:
        """The options of :meth:`for_geometry` that rebuild this deformer bit for bit: the
        recorded recipe (grid or surface centres), else the centres themselves with ``kernel``
        (its name), ``length_scale`` and ``degree``."""
        if self.recipe is not None:
            return dict(self.recipe)
        out: dict[str, Any] = {
            "centres": np.array(self._centres),
            "kernel": self._kernel.name,
            "degree": self._degree,
        }
        if self._length_scale is not None:
            out["length_scale"] = self._length_scale
        return out

    # ------------------------------------------------------------------ properties
    @property
    def dim(self) -> int:
        return int(self._centres.shape[1])

    @property
    def n_control(self) -> int:
        return int(self._centres.shape[0])

    @property
    def control_points(self) -> NDArray:
        """Rest centres ``(m, d)``."""
        return self._centres

    @property
    def kernel(self) -> Kernel:
        """The radial kernel."""
        return self._kernel

    @property
    def degree(self) -> int:
        """Degree of the polynomial part (-1, 0 or 1)."""
        return self._degree

    @property
    def length_scale(self) -> float | None:
        """Support radius / shape length of a scaled kernel, else ``None``."""
        return self._length_scale

    @property
    def grid_shape(self) -> tuple[int, ...] | None:
        """Centres per axis when they were laid on a grid (:meth:`around`), else ``None``."""
        return getattr(self, "_grid_shape", None)

    @property
    def reproduces_affine(self) -> bool:
        """True with the affine polynomial part (``degree >= 1``)."""
        return self._degree >= 1

    @property
    def interpolation(self) -> Interpolation:
        """The factorized interpolation system of the centres."""
        return self._interp

    # ------------------------------------------------------------------ basis
    def basis(self, points: ArrayLike) -> sps.csr_array:
        """Scalar basis ``W`` ``(n, m)`` of ``points`` (dense values in a ``csr_array``)."""
        return self.embed(points).basis

    def embed(self, points: ArrayLike) -> RBFEmbedding:
        """Embed points ``(n, d)`` once: evaluate the kernel against the centres."""
        return RBFEmbedding(as_points(points, dim=self.dim), self._interp)

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "dim": self.dim,
            "n_control": self.n_control,
            "kernel": self._kernel.name,
            "degree": self._degree,
            "length_scale": self._length_scale,
        }

    def __repr__(self) -> str:
        return (
            f"<RBFDeformer {self._kernel.name} m={self.n_control} d={self.dim} "
            f"degree={self._degree}>"
        )


class RBFEmbedding(Embedding):
    """A point set embedded in an RBF deformer.

    Global kernel: stores the dense ``W`` ``(n, m)``.  Compact kernel: stores the sparse
    ``Φ(x, c)`` and ``P(x)`` and applies ``W`` through the sparse factorization.

    Parameters
    ----------
    points : (n, d) ndarray
    interpolation : Interpolation
    """

    def __init__(self, points: NDArray, interpolation: Interpolation) -> None:
        super().__init__(points)
        self._interp = interpolation
        self._m = interpolation.n_centres
        if interpolation.kernel.compact:
            self._phi, self._poly = interpolation.points_matrices(self.points)
            self._W: NDArray | None = None
        else:
            A, B = interpolation.maps()
            n = self.points.shape[0]
            W = np.empty((n, self._m))
            for a in range(0, n, CHUNK):
                phi, poly = interpolation.points_matrices(self.points[a : a + CHUNK])
                W[a : a + CHUNK] = phi @ A + poly @ B
            self._W = W

    @property
    def n_control(self) -> int:
        return self._m

    def _coefficients(self, D: NDArray) -> NDArray:
        return self._interp.coefficients(np.asarray(D, dtype=np.float64).reshape(self._m, -1))

    def displacement(self, D: NDArray) -> NDArray:
        if self._W is not None:
            return self._W @ D
        coef = self._coefficients(D)
        return np.asarray(self._phi @ coef[: self._m]) + self._poly @ coef[self._m :]

    def apply_transpose(self, G: NDArray) -> NDArray:
        G = np.asarray(G, dtype=np.float64)
        if self._W is not None:
            return self._W.T @ G
        rhs = np.vstack([np.asarray(self._phi.T @ G), self._poly.T @ G])
        return self._interp.solve(rhs)[: self._m]

    def dense_rows(self, vertices: ArrayLike) -> NDArray:
        """Rows of ``W`` ``(k, m)`` as an ndarray."""
        idx = np.asarray(vertices, dtype=np.int64).ravel()
        if self._W is not None:
            return self._W[idx]
        rhs = np.vstack([self._phi[idx].toarray().T, self._poly[idx].T])
        return self._interp.solve(rhs)[: self._m].T

    def rows(self, vertices: ArrayLike) -> sps.csr_array:
        return sps.csr_array(self.dense_rows(vertices))

    def _compute_basis(self) -> sps.csr_array:
        if self._W is not None:
            return sps.csr_array(self._W)
        return sps.csr_array(self.dense_rows(np.arange(self.n_points)))

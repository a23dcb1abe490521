r"""Curvilinear lattices: FFD over any hexahedral rest control grid (swept, tapered, twisted).

The rest control points :math:`P` are any structured block ``(n0, n1[, n2], d)`` — what pyGeo's
``createFittedWingFFD``/``genFFD``, PyGeM and SU2 write — and the lattice map is the spline
volume :math:`X(u) = \sum N(u) P` of :mod:`shapeparam.lattice.inversion`, with per-axis bases
from :mod:`shapeparam.lattice.bases` (clamped B-spline of degree 1–3 or more, Bernstein of any
degree, Blender's four interpolation types).  A point :math:`x` is embedded by inverting the
map, :math:`u = X^{-1}(x)`, and moved by the control displacements :math:`D`,

.. math:: T = x + \sum N(u) D = \sum N(u) (P + D)

(the second form for the B-spline and Bernstein axes, whose rest map is the basis itself: the
peer's map).  Blender axes blend displacements over a regular grid; their rest map is the
piecewise-linear interpolation of the grid.  ``T = T0 + W D`` with the sparse ``W`` of the
parameters, so derivatives are exact, and the fast tensor-product
:class:`~shapeparam.lattice.embedding.LatticeEmbedding` applies it.

Controls are numbered in C order over ``shape``: control ``(i, j, k)`` is row
``(i * n1 + j) * n2 + k`` of ``D`` (as :class:`~shapeparam.lattice.lattice.Lattice`), and the
energies (Laplacian, elastic) see the curvilinear rest grid through :attr:`control_grid`.

Examples
--------
>>> import numpy as np
>>> grid = np.stack(np.meshgrid([0.0, 0.5, 1.0], [0.0, 1.0], indexing="ij"), axis=-1)
>>> grid[..., 0] += 0.5 * grid[..., 1]                      # a swept (sheared) 2D block
>>> lat = CurvilinearLattice(grid, degree=1)
>>> u = lat.to_local([[0.75, 0.5]])
>>> bool(np.allclose(u, [[0.5, 0.5]]))
True
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..core.deformer import Deformer
from ..errors import InputError, PointsNotEmbeddedError
from ..geometry import Geometry, as_points
from .bases import AxisBasis, axis_bases
from .embedding import LatticeEmbedding, tensor_basis
from .inversion import evaluate_map, invert, sample_grid

__all__ = ["EMBED_RTOL", "CurvilinearLattice", "box_grid"]

#: embedding tolerance |X(u) - x|, relative to the block size (its bounding-box diagonal)
EMBED_RTOL = 1e-12
#: a rest cell whose |det J| is below this fraction of the largest is degenerate
DEGENERATE_RTOL = 1e-10
_OUTSIDE = ("error", "ignore", "extrapolate")
#: failures named in an error message (all of them are on the exception)
NAMED = 8


def box_grid(
    origin: ArrayLike,
    lengths: ArrayLike,
    shape: Sequence[int],
    rotation: ArrayLike | None = None,
    parameters: Sequence[ArrayLike] | None = None,
) -> NDArray:
    """Control grid ``(*shape, d)`` of a (rotated) box: ``origin + R @ (L * u)``.

    Parameters
    ----------
    origin, lengths : (d,) array_like
    shape : sequence of d int
    rotation : (d, d) array_like, optional
        Columns are the box axes (identity if omitted).
    parameters : sequence of d (n_a,) array_like, optional
        Positions of the controls along each axis in ``[0, 1]`` (uniform if omitted).
    """
    o = np.asarray(origin, dtype=np.float64)
    L = np.asarray(lengths, dtype=np.float64)
    d = o.shape[0]
    R = np.eye(d) if rotation is None else np.asarray(rotation, dtype=np.float64)
    if parameters is None:
        parameters = [np.linspace(0.0, 1.0, int(n)) for n in shape]
    mesh = np.meshgrid(*[np.asarray(t, dtype=np.float64) for t in parameters], indexing="ij")
    local = np.stack(mesh, axis=-1) * L
    return o + local @ R.T


def _grid(control_grid: ArrayLike) -> NDArray:
    try:
        G = np.array(control_grid, dtype=np.float64, copy=True)
    except (TypeError, ValueError):
        raise InputError("`control_grid` must be an array of numbers") from None
    if G.ndim not in (3, 4) or G.shape[-1] != G.ndim - 1:
        raise InputError(
            "`control_grid` must be (n0, n1, 2) or (n0, n1, n2, 3) control points, got shape "
            f"{G.shape}"
        )
    if not np.isfinite(G).all():
        bad = np.argwhere(~np.isfinite(G))[0]
        where = tuple(int(v) for v in bad[:-1])
        raise InputError(f"`control_grid` has a non-finite coordinate at control {where}")
    return G


def _cell_dets(G: NDArray) -> tuple[NDArray, NDArray]:
    """Jacobian determinants ``(cells, 2^d)`` of the multilinear cells of a control grid at their
    corners, and each cell's index ``(cells, d)``."""
    d = G.ndim - 1
    shape = G.shape[:d]
    cells = np.argwhere(np.ones([s - 1 for s in shape], dtype=bool))
    if cells.size == 0:
        return np.zeros((0, 2**d)), cells
    dets = []
    for corner in np.ndindex(*(2,) * d):
        edges = []
        for a in range(d):
            lo = [slice(c, s - 1 + c) for c, s in zip(corner, shape)]
            hi = list(lo)
            lo[a] = slice(0, shape[a] - 1)
            hi[a] = slice(1, shape[a])
            edges.append((G[tuple(hi)] - G[tuple(lo)]).reshape(-1, d))
        dets.append(np.linalg.det(np.stack(edges, axis=2)))
    return np.stack(dets, axis=1), cells


class CurvilinearLattice(Deformer):
    """A lattice FFD over any structured rest control grid (2D or 3D).

    Parameters
    ----------
    control_grid : (n0, n1, 2) or (n0, n1, n2, 3) array_like
        Rest control points; ``control_grid[i, j, k]`` is control ``(i, j, k)``.  Kept exactly
        (no re-placement).
    basis : str or sequence of d str
        Per-axis basis kind (:data:`~shapeparam.lattice.bases.KINDS`): ``"bspline"`` (default),
        ``"bernstein"``, ``"blender-linear"``, ``"blender-cardinal"``, ``"blender-catmull-rom"``,
        ``"blender-bspline"``.
    degree : int or sequence of d int, optional
        B-spline degree per axis (default ``min(3, n - 1)``, pyGeo's ``kmax = 4``).
    outside : {"error", "ignore", "extrapolate"}, optional
        Points that cannot be embedded: raise :class:`~shapeparam.errors.PointsNotEmbeddedError`
        naming every one (default), leave them unmoved, or (Blender axes only, their default)
        extrapolate.  Points where the block folds always raise.

    Raises
    ------
    InputError
        A malformed grid, a zero-volume (degenerate) or inverted (folded) rest cell, a folded
        rest map, unknown basis or policy.
    """

    name: ClassVar[str] = "curvilinear-lattice"

    def __init__(
        self,
        control_grid: ArrayLike,
        *,
        basis: str | Sequence[str] = "bspline",
        degree: int | Sequence[int | None] | None = None,
        outside: str | None = None,
    ) -> None:
        G = _grid(control_grid)
        d = G.shape[-1]
        self._grid = G
        self._shape = tuple(int(s) for s in G.shape[:d])
        self._axes = axis_bases(self._shape, basis, degree)
        self._rest_axes = tuple(b.rest() for b in self._axes)
        extrapolates = all(b.extrapolates for b in self._axes)
        if outside is None:
            outside = "extrapolate" if extrapolates else "error"
        if outside not in _OUTSIDE:
            raise InputError(f"`outside` must be one of {list(_OUTSIDE)}, got {outside!r}")
        if outside == "extrapolate" and not extrapolates:
            raise InputError(
                "`outside`='extrapolate' needs Blender bases on every axis; got "
                f"{[b.kind for b in self._axes]}"
            )
        self._outside = outside
        self._params = {"basis": basis, "degree": degree, "outside": outside}
        # what a case file needs to rebuild it (Deformer.rebuilt, case.save): plain data
        self.recipe = {"control_grid": G.tolist(), "outside": outside}
        self.recipe["basis"] = basis if isinstance(basis, str) else list(basis)
        if degree is not None:
            self.recipe["degree"] = degree if np.isscalar(degree) else list(degree)
        lo, hi = G.reshape(-1, d).min(axis=0), G.reshape(-1, d).max(axis=0)
        self._size = float(np.linalg.norm(hi - lo))
        self._center = 0.5 * (lo + hi)
        if self._size == 0.0:
            raise InputError("`control_grid` has zero extent: every control is at one point")
        self._tol = EMBED_RTOL * self._size
        self._orientation = self._check_cells()
        self._tree = None

    # ------------------------------------------------------------------ checks
    def _check_cells(self) -> float:
        """Reject zero-volume and inverted cells; the orientation (+1/-1) of the block."""
        dets, cells = _cell_dets(self._grid)
        scale = np.abs(dets).max()
        pos, neg = int((dets > 0).sum()), int((dets < 0).sum())
        sign = 1.0 if pos >= neg else -1.0
        bad = np.flatnonzero((sign * dets <= DEGENERATE_RTOL * scale).any(axis=1))
        if bad.size:
            c = tuple(int(v) for v in cells[bad[0]])
            flat = np.abs(dets[bad[0]]).min() <= DEGENERATE_RTOL * scale
            why = "has zero volume (degenerate)" if flat else "is inverted (the rest lattice folds)"
            raise InputError(
                f"rest lattice cell {c} (controls {c} .. {tuple(v + 1 for v in c)}) {why}: "
                f"det J = {dets[bad[0]].min():.3g} .. {dets[bad[0]].max():.3g} at its corners; "
                f"{bad.size} such cell(s)"
            )
        return sign

    def _sampled(self):
        """The KD-tree of the sampled rest map (built on first use) and the samples."""
        if self._tree is None:
            from scipy.spatial import cKDTree

            samples = sample_grid(self._rest_axes)
            X, J = evaluate_map(samples, self._rest_axes, self._rel_points, jacobian=True)
            det = np.linalg.det(J) * self._orientation
            scale = np.abs(det).max()
            bad = np.flatnonzero(det <= DEGENERATE_RTOL * scale)
            if bad.size:
                raise InputError(
                    f"the rest lattice map folds: det J = {det[bad[0]]:.3g} at parameters "
                    f"{samples[bad[0]].tolist()} ({bad.size} of {samples.shape[0]} samples)"
                )
            self._tree = (cKDTree(X), samples, (X, J))
        return self._tree

    @property
    def _rel_points(self) -> NDArray:
        return (self._grid - self._center).reshape(-1, self.dim)

    # ------------------------------------------------------------------ construction
    @classmethod
    def around(
        cls,
        geometry: Geometry | ArrayLike,
        shape: int | Sequence[int],
        padding: float = 0.1,
        **kw: Any,
    ) -> CurvilinearLattice:
        """A box-shaped curvilinear lattice enclosing a geometry, controls at the rest
        positions of the bases (Greville abscissae), so the rest map is the identity.

        Parameters
        ----------
        geometry : Geometry or (n, d) array_like
        shape : int or sequence of d int
        padding : float
            Margin on every side, as a fraction of the largest extent (>= 0).
        **kw
            ``basis``, ``degree``, ``outside``.
        """
        pts = geometry.points if isinstance(geometry, Geometry) else as_points(geometry)
        if pts.shape[0] == 0:
            raise InputError("`geometry` has no points to build a lattice around")
        d = pts.shape[1]
        shp = (int(shape),) * d if np.isscalar(shape) else tuple(int(s) for s in shape)
        if len(shp) != d:
            raise InputError(f"`shape` must have {d} entries, got {shp}")
        padding = float(padding)
        if not np.isfinite(padding) or padding < 0:
            raise InputError(f"`padding` must be a nonnegative number, got {padding!r}")
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        extent = float((hi - lo).max())
        if extent == 0.0:
            raise InputError("`geometry` has zero extent: cannot size a lattice around one point")
        margin = padding * extent
        lengths = hi - lo + 2.0 * margin
        if (lengths <= 0).any():
            raise InputError("`geometry` is flat along an axis: give a positive `padding`")
        axes = axis_bases(shp, kw.get("basis", "bspline"), kw.get("degree"))
        params = [b.rest_parameters for b in axes]
        lattice = cls(box_grid(lo - margin, lengths, shp, parameters=params), **kw)
        lattice.recipe = {"shape": list(shp), "padding": padding, **kw}
        return lattice

    @classmethod
    def for_geometry(cls, geometry: Geometry, **options: Any) -> CurvilinearLattice:
        """Build a lattice for ``geometry`` (selection by name, case files).

        With ``control_grid`` the lattice is that grid (the geometry is not consulted);
        otherwise a box-shaped lattice around the geometry, ``shape`` defaulting to 4 control
        points per axis, ``padding`` to 0.1.
        """
        options = dict(options)
        if "control_grid" in options:
            return cls(options.pop("control_grid"), **options)
        shape = options.pop("shape", 4)
        return cls.around(geometry, shape, **options)

    def get_params(self) -> dict[str, Any]:
        """Constructor arguments that rebuild this lattice exactly."""
        return {"control_grid": self._grid.copy(), **self._params}

    # ------------------------------------------------------------------ properties
    @property
    def dim(self) -> int:
        """Spatial dimension d (2 or 3)."""
        return len(self._shape)

    @property
    def shape(self) -> tuple[int, ...]:
        """Control points per axis ``(n0, n1[, n2])``."""
        return self._shape

    @property
    def n_control(self) -> int:
        """Number of control points."""
        return int(np.prod(self._shape))

    @property
    def bases(self) -> tuple[AxisBasis, ...]:
        """The per-axis bases of the deformation."""
        return self._axes

    @property
    def degrees(self) -> tuple[int, ...]:
        """Polynomial degree per axis."""
        return tuple(b.polynomial_degree for b in self._axes)

    @property
    def outside(self) -> str:
        """Policy for points that cannot be embedded."""
        return self._outside

    @property
    def size(self) -> float:
        """Block size: the diagonal of the bounding box of the rest controls."""
        return self._size

    @property
    def tolerance(self) -> float:
        """Embedding tolerance ``|X(u) - x|`` (``EMBED_RTOL`` times :attr:`size`)."""
        return self._tol

    @property
    def reproduces_affine(self) -> bool:
        """True when every axis's rest map is its own basis and outside points raise."""
        return all(b.reproduces_affine for b in self._axes) and self._outside == "error"

    @property
    def control_grid(self) -> NDArray:
        """Rest control points ``(*shape, d)``."""
        return self._grid.copy()

    @property
    def control_points(self) -> NDArray:
        """Rest control points ``(n_control, d)``, C order over :attr:`shape`."""
        return self._grid.reshape(-1, self.dim).copy()

    # ------------------------------------------------------------------ the map
    def evaluate(self, u: ArrayLike, D: ArrayLike | None = None) -> NDArray:
        """Points ``(m, d)`` of the lattice at parameters ``u`` ``(m, d)``, displaced by ``D``.

        ``X(u) + W(u) D``: the rest map plus the blended control displacements.
        """
        U = np.asarray(u, dtype=np.float64).reshape(-1, self.dim)
        X, _ = evaluate_map(U, self._rest_axes, self._rel_points, clip=self._bounded)
        X = X + self._center
        if D is not None:
            values, first = zip(
                *(b.evaluate(U[:, a], clip=self._bounded) for a, b in enumerate(self._axes))
            )
            X = X + tensor_basis(values, first, self._shape) @ self.check_parameters(D)
        return X

    @property
    def _bounded(self) -> bool:
        return self._outside != "extrapolate"

    def locate(self, points: ArrayLike) -> tuple[NDArray, NDArray | None]:
        """Parameters ``(n, d)`` of points and the mask of embedded ones (None: all).

        Raises
        ------
        PointsNotEmbeddedError
            Points outside the block (unless ``outside="ignore"``) or where it folds: every
            one, by index, with its distance.
        """
        pts = as_points(points, dim=self.dim)
        if pts.shape[0] == 0:
            return np.zeros((0, self.dim)), None
        tree, samples, at_samples = self._sampled()
        inv = invert(
            pts - self._center,
            self._rest_axes,
            self._rel_points,
            tree,
            samples,
            tol=self._tol,
            bounded=self._bounded,
            orientation=self._orientation,
            sample_jacobians=at_samples,
        )
        bad = ~inv.embedded
        if not bad.any():
            return inv.u, None
        if inv.folded.any() or self._outside == "error":
            idx = np.flatnonzero(bad)
            named = ", ".join(
                f"{int(i)} ({'fold' if inv.folded[i] else 'outside'}, "
                f"distance {inv.distance[i]:.3g})"
                for i in idx[:NAMED]
            )
            more = f" and {idx.size - NAMED} more" if idx.size > NAMED else ""
            hint = (
                "the block folds there; fix the rest lattice"
                if inv.folded.any()
                else "enlarge the lattice or pass outside='ignore' to leave them unmoved"
            )
            raise PointsNotEmbeddedError(
                f"{idx.size} of {pts.shape[0]} points cannot be embedded in the "
                f"{'x'.join(map(str, self._shape))} curvilinear lattice (tolerance "
                f"{self._tol:.3g}): points {named}{more}; {hint}",
                indices=idx,
                distances=inv.distance[idx],
                folded=inv.folded[idx],
            )
        return inv.u, ~bad

    def to_local(self, points: ArrayLike) -> NDArray:
        """Parameters ``(n, d)`` of points (see :meth:`locate`)."""
        return self.locate(points)[0]

    def _factors(self, points: ArrayLike):
        pts = as_points(points, dim=self.dim)
        u, active = self.locate(pts)
        values, first = [], []
        for a, b in enumerate(self._axes):
            v, f = b.evaluate(u[:, a], clip=self._bounded)
            values.append(v)
            first.append(f)
        return pts, values, first, active

    def basis(self, points: ArrayLike) -> sps.csr_array:
        """Scalar basis ``W`` ``(n, n_control)`` of points ``(n, d)``."""
        _, values, first, active = self._factors(points)
        return tensor_basis(values, first, self._shape, active)

    def embed(self, points: ArrayLike) -> LatticeEmbedding:
        """Embed points ``(n, d)`` once (Newton inversion), for fast repeated application."""
        pts, values, first, active = self._factors(points)
        return LatticeEmbedding(pts, values, first, self._shape, active)

    # ------------------------------------------------------------------ reports
    def describe(self) -> dict[str, Any]:
        """JSON-able description: shape, bases, policy, block size."""
        return {
            "name": self.name,
            "dim": self.dim,
            "n_control": self.n_control,
            "shape": list(self._shape),
            "bases": [b.describe() for b in self._axes],
            "outside": self._outside,
            "size": self._size,
        }

    def __repr__(self) -> str:
        kinds = sorted({b.kind for b in self._axes})
        return (
            f"CurvilinearLattice({'x'.join(map(str, self._shape))}, basis={kinds}, "
            f"degrees={self.degrees})"
        )

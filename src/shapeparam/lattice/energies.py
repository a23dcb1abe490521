r"""Deformation energies defined on a structured lattice of control points (paper §3.B).

Both energies are quadratic forms ``E(D) = Dᵀ K D`` (paper Eq. 6) on the flattened control
displacements ``D`` (control point major: entry ``c * d + j`` is coordinate ``j`` of control
``c``; controls in C order over the lattice axes, ``c = (i * ny + j) * nz + k``).  They need the
lattice structure of the deformer: its ``shape`` (controls per axis) and, for the elastic energy,
its rest ``control_grid`` ``(*shape, d)``.

Lattice Laplacian (Eq. 9–10)
----------------------------
.. math::

    K = (L^T L) \otimes I_d, \qquad
    L_{ii} = -1, \quad L_{ij} = \frac{1}{|\mathcal N(i)|} \ (j \in \mathcal N(i)),

so ``(L D)_i`` is the offset of control ``i`` from the centroid of its neighbours ``N(i)``
(Fig. 4).  ``N(i)`` is taken from a stencil in *index* space (the Laplacian is topological, it
does not look at the rest positions): in 2D the 5-point (4 face neighbours, the paper's Eq. 10)
or the 9-point stencil (8 neighbours), in 3D the 7-point or the 27-point stencil (26
neighbours, the paper's choice).  At the boundary the stencil is *reduced* to the neighbours that
exist and the weights are renormalised to ``1/|N(i)|``, so every row of ``L`` sums to zero and
``K`` annihilates rigid translations.  On interior controls ``L`` also annihilates fields that are
linear in the lattice index (for a uniform lattice: linear in position).

Lattice elasticity (Eq. 11–13)
------------------------------
The rest lattice is treated as a structured finite-element mesh: each cell of ``2^d``
neighbouring controls is an isoparametric bilinear (2D) or trilinear (3D) element over the actual
rest positions of its corners (for clamped knots the Greville abscissae, which crowd towards the
box faces).  With ``S`` the strain–displacement operator and ``B`` the isotropic constitutive
matrix,

.. math::

    K = S^T B S = \sum_{\text{cells}} \sum_{g} w_g\, |\det J_g|\; S_g^T B\, S_g ,

using 2×2 (2D) or 2×2×2 (3D) Gauss points ``g``.  This is the standard linear-elastic stiffness
matrix, so

.. math::

    D^T K D = \int_\Omega \sigma(D) : \varepsilon(D)\, dV
            = \int_\Omega \lambda\, (\operatorname{tr}\varepsilon)^2 + 2\mu\,
              \varepsilon : \varepsilon \; dV ,

*twice* the physical strain energy (Eq. 6 carries no ½; the factor does not change the
minimiser).  For a uniaxial strain ``ε`` in x, ``Dᵀ K D = (λ + 2μ) ε² V``; for a simple shear
``u_x = γ y``, ``Dᵀ K D = μ γ² V``.  The Lamé constants follow Eq. 13,

.. math::

    \lambda = \frac{\nu E}{(1 + \nu)(1 - 2\nu)}, \qquad \mu = \frac{E}{2(1 + \nu)} .

In 2D the lattice is a plane-strain slab of unit thickness.

*Shear convention.*  The paper's ``B`` (Eq. 12) has ``4μ`` on the shear diagonal: it multiplies
the *tensor* shear strains ``ε_xy = ½(∂u_x/∂y + ∂u_y/∂x)``, and ``4μ ε_xy²`` is the contribution
``2μ (ε_xy² + ε_yx²)`` of the two off-diagonal entries to ``2μ ε:ε``.  This module uses the
*engineering* shear strains ``γ_xy = 2 ε_xy`` (Voigt order xx, yy[, zz], then yz, xz, xy in 3D
or xy in 2D), for which the same energy reads ``μ γ_xy²``: the shear diagonal of ``B`` is ``μ``.
The two forms are identical.

Because the isoparametric elements reproduce every affine displacement field exactly, a rigid
translation or an infinitesimal rotation ``u = ω × x`` has zero strain and costs exactly zero
energy (to rounding) on any rest lattice, uniform or not; with full Gauss integration these are
the only zero-energy modes, so ``K`` has a null space of dimension 3 (2D) or 6 (3D).  ``E`` only
scales ``K``; ``ν`` changes its shape.

Examples
--------
>>> import numpy as np
>>> from types import SimpleNamespace
>>> grid = np.stack(np.meshgrid([0.0, 1.0], [0.0, 1.0], indexing="ij"), axis=-1)
>>> lattice = SimpleNamespace(dim=2, n_control=4, shape=(2, 2), control_grid=grid)
>>> K = ElasticEnergy(youngs_modulus=1.0, poisson_ratio=0.25).part_matrix(lattice)
>>> stretch = (0.01 * grid[..., 0])[..., None] * np.array([1.0, 0.0])   # ε_xx = 0.01
>>> D = stretch.reshape(-1)
>>> lam, mu = lame_parameters(1.0, 0.25)
>>> bool(np.isclose(D @ K @ D, (lam + 2 * mu) * 0.01**2))
True
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from ..core.energy import Energy
from ..errors import EnergyNotApplicableError, InputError
from .box_elastic import box_axes, box_stiffness

__all__ = [
    "DEFAULT_STENCIL",
    "LATTICE_ENERGIES",
    "STENCILS",
    "ElasticEnergy",
    "EnergyInfo",
    "LaplacianEnergy",
    "Stencil",
    "constitutive_matrix",
    "elastic_stiffness",
    "lame_parameters",
    "lattice_laplacian",
]


# ---------------------------------------------------------------------------------------- stencils
@dataclass(frozen=True)
class Stencil:
    """A Laplacian stencil on a structured lattice, as data.

    Attributes
    ----------
    dim : int
        Lattice dimension the stencil is defined for.
    points : int
        Number of points of the full (interior) stencil, the centre included.
    max_l1 : int
        Neighbours are the index offsets ``o ∈ {-1, 0, 1}^dim``, ``o ≠ 0``, with
        ``|o|_1 <= max_l1`` (1: face neighbours only; ``dim``: the whole 3^dim block).
    description : str
        One line for listings.
    """

    dim: int
    points: int
    max_l1: int
    description: str

    @property
    def offsets(self) -> NDArray:
        """Neighbour index offsets ``(points - 1, dim)`` int."""
        cube = np.array(list(itertools.product((-1, 0, 1), repeat=self.dim)), dtype=np.int64)
        l1 = np.abs(cube).sum(axis=1)
        return cube[(l1 > 0) & (l1 <= self.max_l1)]


#: Available Laplacian stencils per lattice dimension, keyed by their point count as a string.
STENCILS: dict[int, dict[str, Stencil]] = {
    2: {
        "5": Stencil(2, 5, 1, "4 edge neighbours (paper Eq. 10)"),
        "9": Stencil(2, 9, 2, "8 neighbours: edges and diagonals"),
    },
    3: {
        "7": Stencil(3, 7, 1, "6 face neighbours"),
        "27": Stencil(3, 27, 3, "26 neighbours: faces, edges and corners (paper §3.B.1)"),
    },
}

#: Stencil used when none is given, per lattice dimension.
DEFAULT_STENCIL: dict[int, str] = {2: "9", 3: "27"}


def _stencil(stencil: int | str | None, dim: int) -> Stencil:
    """Look up a stencil for a ``dim``-dimensional lattice; ``None`` means the default."""
    if dim not in STENCILS:
        raise InputError(f"the lattice Laplacian is defined in 2D and 3D, got dimension {dim}")
    key = DEFAULT_STENCIL[dim] if stencil is None else _stencil_key(stencil)
    table = STENCILS[dim]
    if key not in table:
        valid = ", ".join(f"{k!r}" for k in table)
        raise InputError(f"`stencil` {stencil!r} is not a {dim}D Laplacian stencil; valid: {valid}")
    return table[key]


def _stencil_key(stencil: int | str) -> str:
    """Normalise ``9``, ``"9"``, ``" 9 "`` to ``"9"``; anything else is an InputError."""
    if isinstance(stencil, bool) or not isinstance(stencil, (int, np.integer, str)):
        valid = "; ".join(f"{d}D: {', '.join(map(repr, t))}" for d, t in STENCILS.items())
        raise InputError(f"`stencil` must be an int or str ({valid}), got {stencil!r}")
    return str(stencil).strip()


# ------------------------------------------------------------------------------- functional core
def lattice_laplacian(shape: tuple[int, ...], stencil: int | str | None = None) -> sps.csr_array:
    """Scalar lattice Laplacian ``L`` ``(n, n)`` of Eq. 10 with reduced boundary stencils.

    Parameters
    ----------
    shape : tuple of int
        Controls per axis, ``len(shape)`` = 2 or 3, each ``>= 1``; ``n = prod(shape)``,
        controls in C order.
    stencil : int or str, optional
        Key of :data:`STENCILS` for ``len(shape)`` (2D: 5 or 9; 3D: 7 or 27).  Default
        :data:`DEFAULT_STENCIL`.

    Returns
    -------
    (n, n) scipy.sparse.csr_array
        ``L[i, i] = -1`` and ``L[i, j] = 1/|N(i)|`` for the neighbours ``j`` of ``i`` that exist;
        every row sums to zero.  A lone control (no neighbours) has an all-zero row.
    """
    shape = _check_shape(shape)
    spec = _stencil(stencil, len(shape))
    n = math.prod(shape)
    index = np.indices(shape).reshape(len(shape), -1).T  # (n, d) multi-index of each control
    dims = np.array(shape)
    rows, cols = [], []
    for offset in spec.offsets:
        nb = index + offset
        ok = np.all((nb >= 0) & (nb < dims), axis=1)
        rows.append(np.flatnonzero(ok))
        cols.append(np.ravel_multi_index(tuple(nb[ok].T), shape))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    degree = np.bincount(r, minlength=n).astype(np.float64)
    weights = 1.0 / degree[r]
    diag = np.where(degree > 0, -1.0, 0.0)
    L = sps.coo_array(
        (
            np.concatenate([weights, diag]),
            (np.concatenate([r, np.arange(n)]), np.concatenate([c, np.arange(n)])),
        ),
        shape=(n, n),
    )
    return sps.csr_array(L.tocsr())


def lame_parameters(youngs_modulus: float, poisson_ratio: float) -> tuple[float, float]:
    """Lamé constants ``(λ, μ)`` of Eq. 13 from Young's modulus ``E`` and Poisson ratio ``ν``.

    Parameters
    ----------
    youngs_modulus : float
        ``E > 0`` (any unit; the energy scales with it).
    poisson_ratio : float
        ``-1 < ν < 0.5``.

    Returns
    -------
    tuple of float
        ``λ = ν E / ((1 + ν)(1 − 2ν))`` and ``μ = E / (2 (1 + ν))``.
    """
    E, nu = _check_material(youngs_modulus, poisson_ratio)
    return nu * E / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


def constitutive_matrix(dim: int, lam: float, mu: float) -> NDArray:
    """Isotropic constitutive matrix ``B`` for engineering shear strains (Eq. 12 with ``μ``).

    Parameters
    ----------
    dim : int
        2 (plane strain; Voigt order xx, yy, xy) or 3 (xx, yy, zz, yz, xz, xy).
    lam, mu : float
        Lamé constants.

    Returns
    -------
    (3, 3) or (6, 6) ndarray
        ``λ + 2μ`` / ``λ`` on the normal block, ``μ`` on the shear diagonal.  The paper's ``4μ``
        multiplies tensor shear strains ``ε_ij = γ_ij / 2``: ``4μ ε_ij² = μ γ_ij²``.
    """
    if dim not in (2, 3):
        raise InputError(f"the elastic energy is defined in 2D and 3D, got dimension {dim}")
    n_shear = dim * (dim - 1) // 2
    B = np.zeros((dim + n_shear, dim + n_shear))
    B[:dim, :dim] = lam
    B[range(dim), range(dim)] += 2.0 * mu
    B[range(dim, dim + n_shear), range(dim, dim + n_shear)] = mu
    return B


#: Engineering shear strain components (i, j) in Voigt order after the normal ones.
_SHEAR_PAIRS: dict[int, tuple[tuple[int, int], ...]] = {2: ((0, 1),), 3: ((1, 2), (0, 2), (0, 1))}


def elastic_stiffness(
    grid: NDArray, youngs_modulus: float = 1.0, poisson_ratio: float = 0.3
) -> sps.csr_array:
    """Linear-elastic stiffness ``K = SᵀBS`` of a structured lattice of bilinear/trilinear cells.

    Parameters
    ----------
    grid : (*shape, d) ndarray
        Rest positions of the controls, ``d`` = 2 or 3, ``len(shape) == d``, every axis with at
        least 2 controls.  Cells may be non-uniform, rotated or mildly distorted, but not
        degenerate or inverted.
    youngs_modulus : float, optional
        ``E > 0``.
    poisson_ratio : float, optional
        ``-1 < ν < 0.5``.

    Returns
    -------
    (n d, n d) scipy.sparse.csr_array
        Symmetric positive semi-definite, ``n = prod(shape)``, control-major dofs ``c * d + j``.
        ``Dᵀ K D = ∫ σ:ε dV`` (2D: per unit thickness, plane strain).

    Raises
    ------
    InputError
        Bad material constants, a grid of the wrong shape or with non-finite entries, an axis
        with fewer than 2 controls, or a degenerate/inverted cell (named by its index).

    Notes
    -----
    A *box* lattice (a rectilinear grid in some orthonormal frame, e.g. the clamped Greville
    abscissae of :meth:`Lattice.around`) is assembled from Kronecker products of 1D matrices
    (:mod:`shapeparam.lattice.box_elastic`), ~5× faster; any other grid cell by cell.  Both
    give the same matrix to rounding.
    """
    lam, mu = lame_parameters(youngs_modulus, poisson_ratio)
    grid = np.asarray(grid, dtype=np.float64)
    d = grid.shape[-1] if grid.ndim else 0
    if grid.ndim != d + 1 or d not in (2, 3):
        raise InputError(
            f"`control_grid` must have shape (*shape, d) with len(shape) == d in (2, 3), "
            f"got {grid.shape}"
        )
    shape = grid.shape[:-1]
    if min(shape) < 2:
        raise InputError(f"the elastic energy needs >= 2 controls per axis, got shape {shape}")
    if not np.isfinite(grid).all():
        raise InputError("`control_grid` has a non-finite entry")
    box = box_axes(grid)
    if box is not None and _cells_are_sound(box[0]):
        return box_stiffness(*box, lam, mu)  # a box lattice: Kronecker products, ~5x faster
    return _cell_stiffness(grid, lam, mu)


def _cell_stiffness(grid: NDArray, lam: float, mu: float) -> sps.csr_array:
    """:func:`elastic_stiffness` summed cell by cell, Gauss point by Gauss point (any checked
    ``grid``, boxes included)."""
    d = grid.shape[-1]
    shape = grid.shape[:-1]
    corners = np.array(list(itertools.product((0, 1), repeat=d)), dtype=np.int64)  # (m, d)
    xi_c = 2.0 * corners - 1.0  # natural coordinates of the corners, ±1
    cells_shape = tuple(s - 1 for s in shape)
    origin = np.indices(cells_shape).reshape(d, -1).T  # (n_cells, d)
    nodes = np.ravel_multi_index(tuple(np.moveaxis(origin[:, None, :] + corners, -1, 0)), shape)
    X = grid.reshape(-1, d)[nodes]  # (n_cells, m, d)

    C = constitutive_matrix(d, lam, mu)
    m = corners.shape[0]
    n_strain = C.shape[0]
    n_cells = nodes.shape[0]
    # Ke = Σ_g w_g |det J_g| S_gᵀ C S_g = TᵀT with T stacking sqrt(w_g |det J_g|) Rᵀ S_g over
    # the Gauss points (C = R Rᵀ, Cholesky): one batched product instead of one per point.
    R = np.linalg.cholesky(C)
    T = np.empty((n_cells, 2**d * n_strain, m * d))
    dets = []
    gauss = 1.0 / math.sqrt(3.0)  # 2-point Gauss–Legendre, weights 1
    for g, xi in enumerate(itertools.product((-gauss, gauss), repeat=d)):
        xi = np.asarray(xi)
        factors = 0.5 * (1.0 + xi_c * xi)  # (m, d): 1D hat functions along each axis
        dN = np.empty((m, d))  # dN_a / dξ_k
        for k in range(d):
            others = np.prod(np.delete(factors, k, axis=1), axis=1)
            dN[:, k] = 0.5 * xi_c[:, k] * others
        J = np.einsum("cai,ak->cik", X, dN)  # dx_i / dξ_k
        det = np.linalg.det(J)
        dets.append(det)
        G = np.einsum("ak,cki->cai", dN, np.linalg.inv(_safe(J, det)))  # dN_a / dx_i
        S = np.zeros((n_cells, n_strain, m * d))
        for i in range(d):
            S[:, i, i::d] = G[:, :, i]
        for s, (i, j) in enumerate(_SHEAR_PAIRS[d], start=d):
            S[:, s, i::d] = G[:, :, j]
            S[:, s, j::d] = G[:, :, i]
        T[:, g * n_strain : (g + 1) * n_strain] = np.sqrt(np.abs(det))[:, None, None] * (R.T @ S)
    _check_cells(np.stack(dets, axis=1), origin)
    Ke = T.transpose(0, 2, 1) @ T  # (n_cells, m d, m d)
    Ke = 0.5 * (Ke + Ke.transpose(0, 2, 1))  # exactly symmetric, not just to rounding

    K = _assemble_cells(Ke, corners, shape)
    K.eliminate_zeros()  # couplings that cancel exactly (uniform cells) are not stored
    return K


def _assemble_cells(Ke: NDArray, corners: NDArray, shape: tuple[int, ...]) -> sps.csr_array:
    """Sum cell matrices into the grid's sparse matrix, exactly symmetric, built in CSR form.

    Parameters
    ----------
    Ke : (n_cells, m d, m d) ndarray
        Exactly symmetric cell matrices, local dofs ``corner · d + j``; cells in C order of
        their origin node (the grid of ``shape - 1`` cells).
    corners : (m, d) ndarray of int
        The corners' 0/1 offsets from the cell's origin, in ``itertools.product`` order.
    shape : tuple of int
        Nodes per axis.

    Returns
    -------
    (n d, n d) scipy.sparse.csr_array
        Canonical (sorted, no duplicates); the entries of every pair of nodes that share a cell.

    Notes
    -----
    Each node couples with its ``3^d`` grid neighbours, so the sum goes into a stencil array
    ``(3^d, d, d, *shape)``: one addition per corner pair ``(a, b)`` into the block of nodes that
    are the corner ``a`` of a cell (a shifted box of the grid, so a plain slice).  The entry
    of nodes ``(p, q)`` and that of ``(q, p)`` receive the same cells' values in the same
    order (corner ``a`` ascending maps to ``b = a + offset`` ascending), so the sums are
    bitwise equal: no symmetrisation.
    Neighbours in offset order are in ascending node order, so the rows come out sorted.
    """
    d = len(shape)
    n = math.prod(shape)
    m = corners.shape[0]
    offsets = np.array(list(itertools.product((-1, 0, 1), repeat=d)), dtype=np.int64)
    strides = np.array([math.prod(shape[k + 1 :]) for k in range(d)], dtype=np.int64)
    # offset (corner_b - corner_a) -> its index in `offsets` (base-3 digits of offset + 1)
    pair_offset = corners[None, :, :] - corners[:, None, :]  # (m, m, d)
    pair_index = ((pair_offset + 1) * (3 ** np.arange(d - 1, -1, -1))).sum(axis=-1)
    cells = tuple(k - 1 for k in shape)
    # (a, b, i, j, *cells): each corner pair's blocks contiguous over the cells
    Kc = np.ascontiguousarray(
        Ke.reshape(-1, m, d, m, d).transpose(1, 3, 2, 4, 0).reshape(m, m, d, d, *cells)
    )
    stencil = np.zeros((offsets.shape[0], d, d, *shape))
    for a in range(m):
        box = tuple(slice(int(c), int(c) + k) for c, k in zip(corners[a], cells))
        for b in range(m):
            stencil[(pair_index[a, b], slice(None), slice(None)) + box] += Kc[a, b]
    stencil = stencil.reshape(offsets.shape[0], d, d, n).transpose(3, 0, 1, 2)
    index = np.indices(shape).reshape(d, -1).T  # (n, d)
    nb = index[:, None, :] + offsets[None, :, :]  # (n, 3^d, d)
    valid = np.all((nb >= 0) & (nb < np.array(shape)), axis=-1)  # (n, 3^d)
    nb_node = (nb * strides).sum(axis=-1)
    cols = nb_node[:, None, :, None] * d + np.arange(d)  # (n, 1, 3^d, d)
    keep = np.broadcast_to(valid[:, None, :, None], (n, d, offsets.shape[0], d))
    data = stencil.transpose(0, 2, 1, 3)[keep]  # rows (node, i), then offset, then j
    indices = np.broadcast_to(cols, keep.shape)[keep]
    counts = np.repeat(valid.sum(axis=1) * d, d)
    indptr = np.concatenate([[0], np.cumsum(counts)])
    return sps.csr_array((data, indices, indptr), shape=(n * d, n * d))


def _cells_are_sound(coords: list[NDArray]) -> bool:
    """Whether a box lattice's cells pass :func:`_check_cells` (the smallest cell's volume is
    not below ``1e-12`` of the largest); otherwise the cell-by-cell path names the culprit."""
    h = [np.diff(c) for c in coords]
    return math.prod(float(x.min()) for x in h) > 1e-12 * math.prod(float(x.max()) for x in h)


def _safe(J: NDArray, det: NDArray) -> NDArray:
    """Replace singular Jacobians by the identity so inversion succeeds (reported afterwards)."""
    bad = ~(np.abs(det) > 0)
    if bad.any():
        J = J.copy()
        J[bad] = np.eye(J.shape[-1])
    return J


def _check_cells(dets: NDArray, origin: NDArray) -> None:
    """Reject degenerate or inverted cells: ``det J`` at every Gauss point, one sign, not ~0."""
    scale = np.max(np.abs(dets))
    sign = 1.0 if np.sum(dets > 0) >= np.sum(dets < 0) else -1.0
    bad = np.flatnonzero(np.any(sign * dets <= 1e-12 * scale, axis=1))
    if bad.size:
        c = bad[0]
        raise InputError(
            f"rest lattice cell {tuple(int(v) for v in origin[c])} is degenerate or inverted "
            f"(det J = {dets[c].min():.3g} .. {dets[c].max():.3g}); {bad.size} such cell(s)"
        )


# --------------------------------------------------------------------------------------- facades
def _lattice_structure(
    energy: Energy, deformer: Any, *, need_grid: bool
) -> tuple[tuple[int, ...], NDArray | None]:
    """Read and check ``shape`` (and ``control_grid``) of a lattice-like deformer."""
    missing = [a for a in ("shape", "control_grid")[: 1 + need_grid] if not hasattr(deformer, a)]
    if missing:
        raise EnergyNotApplicableError(
            f"energy {energy.name!r} needs a structured lattice, but deformer "
            f"{getattr(deformer, 'name', type(deformer).__name__)!r} "
            f"({type(deformer).__name__}) has no {' / '.join(f'`{a}`' for a in missing)}"
        )
    shape = _check_shape(deformer.shape)
    dim = int(deformer.dim)
    if len(shape) != dim or math.prod(shape) != int(deformer.n_control):
        raise InputError(
            f"deformer `shape` {shape} does not match its dim {dim} and "
            f"n_control {deformer.n_control}"
        )
    grid = None
    if need_grid:
        grid = np.asarray(deformer.control_grid, dtype=np.float64)
        if grid.shape != (*shape, dim):
            raise InputError(
                f"deformer `control_grid` has shape {grid.shape}, expected {(*shape, dim)}"
            )
    return shape, grid


def _check_shape(shape: Any) -> tuple[int, ...]:
    try:
        out = tuple(int(s) for s in shape)
    except (TypeError, ValueError):
        raise InputError(f"lattice `shape` must be a tuple of ints, got {shape!r}") from None
    if len(out) not in (2, 3) or min(out) < 1:
        raise InputError(f"lattice `shape` must be 2 or 3 positive ints, got {out}")
    return out


def _check_material(youngs_modulus: Any, poisson_ratio: Any) -> tuple[float, float]:
    try:
        E = float(youngs_modulus)
        nu = float(poisson_ratio)
    except (TypeError, ValueError):
        raise InputError(
            f"`youngs_modulus` and `poisson_ratio` must be numbers, got "
            f"{youngs_modulus!r} and {poisson_ratio!r}"
        ) from None
    if not (np.isfinite(E) and E > 0.0):
        raise InputError(f"`youngs_modulus` must be finite and > 0, got {youngs_modulus!r}")
    if not (-1.0 < nu < 0.5):
        raise InputError(f"`poisson_ratio` must satisfy -1 < nu < 0.5, got {poisson_ratio!r}")
    return E, nu


class LaplacianEnergy(Energy):
    """Lattice Laplacian energy ``K = (LᵀL) ⊗ I_d`` (paper Eq. 9–10).

    Penalises each control's offset from the centroid of its lattice neighbours; zero for rigid
    translations, blind to shear and dilation (paper Fig. 5).

    Parameters
    ----------
    stencil : int or str, optional
        2D: ``5`` or ``9`` (default); 3D: ``7`` or ``27`` (default).  See :data:`STENCILS`.
        Checked against the lattice dimension when the matrix is built.

    Raises
    ------
    InputError
        ``stencil`` is not a known stencil of any dimension.
    """

    name: ClassVar[str] = "laplacian"

    def __init__(self, stencil: int | str | None = None) -> None:
        if stencil is not None:
            key = _stencil_key(stencil)
            if not any(key in table for table in STENCILS.values()):
                valid = "; ".join(f"{d}D: {', '.join(map(repr, t))}" for d, t in STENCILS.items())
                raise InputError(f"unknown Laplacian `stencil` {stencil!r}; valid: {valid}")
            stencil = key
        self.stencil = stencil

    def laplacian(self, deformer: Any) -> sps.csr_array:
        """Scalar ``L`` ``(n_control, n_control)`` of ``deformer``'s lattice."""
        shape, _ = _lattice_structure(self, deformer, need_grid=False)
        return lattice_laplacian(shape, self.stencil)

    def part_matrix(self, deformer: Any) -> sps.csr_array:
        """``K = (LᵀL) ⊗ I_d`` ``(n_dof, n_dof)``, control-major dofs.

        Raises
        ------
        EnergyNotApplicableError
            ``deformer`` has no lattice ``shape``.
        InputError
            The stencil does not exist in the deformer's dimension.
        """
        L = self.laplacian(deformer)
        LtL = sps.csr_array(L.T @ L)
        LtL = sps.csr_array(0.5 * (LtL + LtL.T))  # exactly symmetric whatever the product order
        return sps.csr_array(sps.kron(LtL, sps.identity(int(deformer.dim)), format="csr"))

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "stencil": self.stencil}


class ElasticEnergy(Energy):
    """Lattice elastic energy ``K = SᵀBS`` (paper Eq. 11–13), finite elements on the rest lattice.

    Penalises stretch and shear of the lattice like an elastic body; rigid translations and
    infinitesimal rotations are free.  See the module docstring for the discretisation and the
    shear-strain convention.

    Parameters
    ----------
    youngs_modulus : float, optional
        ``E > 0``; only scales ``K``.
    poisson_ratio : float, optional
        ``-1 < ν < 0.5``; shapes the deformation.

    Raises
    ------
    InputError
        A material constant out of range.
    """

    name: ClassVar[str] = "elastic"

    def __init__(self, youngs_modulus: float = 1.0, poisson_ratio: float = 0.3) -> None:
        self.youngs_modulus, self.poisson_ratio = _check_material(youngs_modulus, poisson_ratio)

    @property
    def lame(self) -> tuple[float, float]:
        """Lamé constants ``(λ, μ)`` (Eq. 13)."""
        return lame_parameters(self.youngs_modulus, self.poisson_ratio)

    def part_matrix(self, deformer: Any) -> sps.csr_array:
        """Stiffness ``K`` ``(n_dof, n_dof)`` of ``deformer``'s rest lattice, control-major dofs.

        Raises
        ------
        EnergyNotApplicableError
            ``deformer`` has no lattice ``shape`` / ``control_grid``.
        InputError
            A lattice axis with fewer than 2 controls, or a degenerate rest cell.
        """
        _, grid = _lattice_structure(self, deformer, need_grid=True)
        return elastic_stiffness(grid, self.youngs_modulus, self.poisson_ratio)

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "youngs_modulus": self.youngs_modulus,
            "poisson_ratio": self.poisson_ratio,
        }


# ---------------------------------------------------------------------------------- energy table
@dataclass(frozen=True)
class EnergyInfo:
    """Metadata of a lattice energy, for the registry and for listings.

    Attributes
    ----------
    name : str
        Registry name.
    cls : type
        The :class:`~shapeparam.core.energy.Energy` subclass.
    description : str
        One line.
    parameters : dict of str to str
        Constructor keyword → meaning, default and range.
    """

    name: str
    cls: type[Energy]
    description: str
    parameters: dict[str, str] = field(default_factory=dict)


#: The energies of the lattice backend, by name (cf. scipy's RBF kernel table).
LATTICE_ENERGIES: dict[str, EnergyInfo] = {
    info.name: info
    for info in (
        EnergyInfo(
            LaplacianEnergy.name,
            LaplacianEnergy,
            "lattice Laplacian L^T L (paper Eq. 9-10): smooth, global deformations",
            {
                "stencil": "2D: 5 or 9 (default 9); 3D: 7 or 27 (default 27); "
                "reduced at the boundary",
            },
        ),
        EnergyInfo(
            ElasticEnergy.name,
            ElasticEnergy,
            "lattice elasticity S^T B S (paper Eq. 11-13): FE stiffness of the rest lattice, "
            "more local deformations",
            {
                "youngs_modulus": "E > 0, default 1.0 (only scales the energy)",
                "poisson_ratio": "-1 < nu < 0.5, default 0.3",
            },
        ),
    )
}


#: old public names kept for one release: name -> (new name, where it is now)
_DEPRECATED = {
    "ENERGIES": ("LATTICE_ENERGIES", "shapeparam.lattice.energies.LATTICE_ENERGIES"),
}


def __getattr__(name: str):  # PEP 562: deprecated aliases warn on use
    if name in _DEPRECATED:
        import warnings

        new, where = _DEPRECATED[name]
        warnings.warn(
            f"{__name__}.{name} is deprecated and will be removed in the next release; use {where}",
            DeprecationWarning,
            stacklevel=2,
        )
        return globals()[new]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

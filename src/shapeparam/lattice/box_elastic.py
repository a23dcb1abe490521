r"""The elastic stiffness of a *box* lattice as a sum of Kronecker products.

When the rest controls form a rectilinear grid in some orthonormal frame ``U`` — a box lattice,
uniform or with clamped knots' Greville abscissae, rotated or not — every cell is a rectangle
(brick) and the trilinear shape functions are products of 1D hat functions,
``N_a(x) = Π_k φ^k_{a_k}(x_k)``.  The integrals that make up the stiffness then factor by axis:

.. math::

    P_{ij} = \Big[\int_\Omega \partial_i N_a\, \partial_j N_b \, dV\Big]_{ab}
           = \bigotimes_{k} A_k, \qquad
    A_k = \begin{cases} S_k & k = i = j \\ G_k & k = i \ne j \\ G_k^T & k = j \ne i \\
          M_k & \text{otherwise} \end{cases}

with the tridiagonal 1D mass ``M = [∫ φ_p φ_q]``, stiffness ``S = [∫ φ_p' φ_q']`` and mixed
``G = [∫ φ_p' φ_q]`` matrices of each axis (exact: the integrands are polynomials that 2-point
Gauss rules integrate exactly, so this is the same matrix as the cell-by-cell sum of
:func:`~shapeparam.lattice.energies.elastic_stiffness`, to rounding).  In the box frame the
isotropic stiffness block of components ``(i, j)`` is

.. math::  K_{ij} = λ P_{ij} + μ (δ_{ij} \textstyle\sum_k P_{kk} + P_{ij}^T),

and in the world frame each ``d × d`` node block is turned by ``U``: ``U K_{ab} Uᵀ``.  All
``P_{ij}`` share the ``3^d``-neighbour pattern, so ``K`` is assembled as one block-sparse matrix
of ``d × d`` blocks and converted to CSR once.  At 20×20×20 controls this takes ~0.04 s against
~0.25 s for the cell-by-cell sum.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

__all__ = ["box_axes", "box_stiffness"]

#: a grid counts as a box when it is rebuilt from its axes to this many ulps of its size
BOX_ULPS = 64


def box_axes(grid: NDArray) -> tuple[list[NDArray], NDArray] | None:
    """The box frame of a rectilinear control grid, or ``None`` when it is not one.

    Parameters
    ----------
    grid : (*shape, d) ndarray
        Finite rest control positions, ``len(shape) == d``, at least 2 controls per axis.

    Returns
    -------
    coords : list of d ndarrays
        Strictly increasing coordinates ``(shape[k],)`` of the controls along each box axis,
        from the first control.
    U : (d, d) ndarray
        Orthonormal axes as columns: ``grid[i_0, …] = grid[0, …] + Σ_k coords[k][i_k] U[:, k]``
        to ``BOX_ULPS`` ulps of the grid's size.
    """
    d = grid.shape[-1]
    shape = grid.shape[:-1]
    origin = grid[(0,) * d]
    lines = [grid[(0,) * k + (slice(None),) + (0,) * (d - k - 1)] - origin for k in range(d)]
    ends = np.array([line[-1] for line in lines])  # (d, d): row k the far end of axis k
    lengths = np.linalg.norm(ends, axis=1)
    if not np.all(lengths > 0):
        return None
    U = (ends / lengths[:, None]).T
    size = float(np.abs(grid).max()) + float(lengths.max())
    tol = BOX_ULPS * np.finfo(np.float64).eps * size
    if np.abs(U.T @ U - np.eye(d)).max() * lengths.max() > tol:
        return None
    coords = [lines[k] @ U[:, k] for k in range(d)]
    if not all(np.all(np.diff(c) > 0) for c in coords):
        return None
    rebuilt = origin + sum(
        np.expand_dims(coords[k], tuple(a for a in range(d) if a != k))[..., None] * U[:, k]
        for k in range(d)
    )
    if rebuilt.shape != (*shape, d) or np.abs(rebuilt - grid).max() > tol:
        return None
    return coords, U


def _axis_matrices(x: NDArray) -> tuple[sps.csr_array, ...]:
    """1D mass ``M``, stiffness ``S``, mixed ``G[p, q] = ∫ φ_p' φ_q`` and ``Gᵀ`` ``(n, n)`` of
    the hat functions on the nodes ``x`` ``(n,)``, all with the same sorted tridiagonal
    pattern."""
    n = x.size
    h = np.diff(x)
    i = np.arange(n - 1)
    rows = np.concatenate([i, i + 1, i, i + 1])
    cols = np.concatenate([i, i + 1, i + 1, i])

    def assemble(diag_left, diag_right, upper, lower):
        vals = np.concatenate([diag_left, diag_right, upper, lower])
        A = sps.csr_array(sps.coo_array((vals, (rows, cols)), shape=(n, n)).tocsr())
        A.sum_duplicates()  # sorted; explicit zeros (G's interior diagonal) are kept
        return A

    M = assemble(h / 3, h / 3, h / 6, h / 6)
    S = assemble(1 / h, 1 / h, -1 / h, -1 / h)
    half = np.full(n - 1, 0.5)
    G = assemble(-half, half, -half, half)  # φ_p' = ∓1/h on the cell, ∫ φ_q = h/2
    Gt = sps.csr_array(G.T)
    Gt.sort_indices()
    for A in (S, G, Gt):  # one pattern, one order of the stored entries
        if not (np.array_equal(A.indptr, M.indptr) and np.array_equal(A.indices, M.indices)):
            raise AssertionError("box_stiffness: the 1D matrices' patterns differ")
    return M, S, G, Gt


def _kron_positions(patterns: list[sps.csr_array]) -> tuple[sps.csr_array, list[NDArray]]:
    """The pattern of ``⊗_k A_k`` for matrices of the patterns given, and for each of its
    entries the position of its factor in each ``A_k``'s data: ``(⊗_k A_k).data =
    Π_k A_k.data[pos[k]]`` for every ``A_k`` with the pattern ``patterns[k]``."""
    positions = []
    for k in range(len(patterns)):
        out = None
        for j, A in enumerate(patterns):
            code = sps.csr_array(
                (np.arange(1.0, A.nnz + 1) if j == k else np.ones(A.nnz), A.indices, A.indptr),
                shape=A.shape,
            )
            out = code if out is None else sps.csr_array(sps.kron(out, code, format="csr"))
        out.sort_indices()
        positions.append(out)
    pattern = positions[0]
    for P in positions[1:]:  # every kron gives the same pattern, in the same order
        if not (
            np.array_equal(P.indptr, pattern.indptr) and np.array_equal(P.indices, pattern.indices)
        ):
            raise AssertionError("box_stiffness: the Kronecker patterns differ")
    return pattern, [P.data.astype(np.int64) - 1 for P in positions]


def box_stiffness(coords: list[NDArray], U: NDArray, lam: float, mu: float) -> sps.csr_array:
    """Isotropic linear-elastic stiffness ``(n d, n d)`` of a box lattice (module text).

    Parameters
    ----------
    coords, U
        From :func:`box_axes`.
    lam, mu : float
        Lamé constants.

    Returns
    -------
    (n d, n d) scipy.sparse.csr_array
        Canonical, control-major dofs ``c * d + j``, controls in C order over the axes; exact
        zeros (couplings that cancel on uniform cells) not stored.
    """
    d = len(coords)
    n = math.prod(c.size for c in coords)
    mats = [_axis_matrices(np.asarray(c, dtype=np.float64)) for c in coords]

    # the 1D matrices of an axis share one tridiagonal pattern (G's interior diagonal is an
    # explicit zero), so every product P_ij has the same 3^d-neighbour pattern
    pattern, pos = _kron_positions([M for M, _, _, _ in mats])

    def P(i: int, j: int) -> NDArray:
        """``P_ij``'s values on ``pattern``."""
        out = np.ones(pattern.nnz)
        for k, (M, S, G, Gt) in enumerate(mats):
            A = S if k == i == j else G if k == i else Gt if k == j else M
            out *= A.data[pos[k]]
        return out

    Pij = {(i, j): P(i, j) for i, j in itertools.product(range(d), repeat=2)}
    trace = sum(Pij[(k, k)] for k in range(d))
    blocks = np.empty((pattern.nnz, d, d))
    for i, j in itertools.product(range(d), repeat=2):
        blocks[:, i, j] = lam * Pij[(i, j)] + mu * Pij[(j, i)] + (mu * trace if i == j else 0.0)
    turned = not np.array_equal(U, np.eye(d))
    if turned:
        blocks = U @ blocks @ U.T
    K = sps.csr_array(
        sps.bsr_array((blocks, pattern.indices, pattern.indptr), shape=(n * d, n * d)).tocsr()
    )
    if turned:  # the turned blocks are symmetric to rounding; make K bitwise symmetric
        K = sps.csr_array(0.5 * (K + K.T))
    K.eliminate_zeros()
    K.sort_indices()
    return K

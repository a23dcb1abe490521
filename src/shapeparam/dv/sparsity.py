r"""Sparse structure of ``d(points)/dx`` for frameworks that declare it once (OpenMDAO).

``dQ/dx = (W_Q ⊗ I_d) G`` with ``G = dD/dx``.  Two structural facts keep it sparse:

* a design variable that moves only some coordinates of the controls (a pilot point with
  ``components="y"`` under an energy that does not couple the coordinates) moves only those
  coordinates of the points — read from the pattern of ``G`` when that pattern cannot change
  with ``x`` (linear parameters, quadratic energy, no derived variables); otherwise every
  coordinate is kept;
* a local control-point variable moves only the points in its control's support, by the
  constant weights ``W_Q[:, c]``.

:func:`structure` returns, per design variable, the ``rows``/``cols`` to declare; :func:`values`
the matching entries at an ``x``, computed with one multi-column apply per coordinate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # typing only: problem.py imports this module lazily
    from .problem import DesignProblem

__all__ = ["PointStructure", "structure", "values"]

#: A coordinate whose entries of ``G`` all stay below this fraction of their column's largest is
#: factorization round-off (measured: ~1e-11 with the SVD null-space solve): the variable does not
#: move that coordinate.
_NOISE = 1e-8

#: Largest dense transposed basis :func:`structure` keeps (bytes).
DENSE_BYTES = 2**28


@dataclass
class PointStructure:
    """Declared entries of ``d(point set)/dx`` per design variable.

    Attributes
    ----------
    of : str
        Point set.
    rows, cols : dict of str to (nnz,) ndarray of int
        Per design variable: flat row ``i d + j`` of the point coordinate, column within the
        variable.
    model_cols : list of (int, list of int)
        Per coordinate j: the global columns of ``x`` (model-driven) that move it.
    local : dict of str to (nnz,) ndarray
        Constant entries of local variables.
    Wt : (n_control, n) ndarray or None
        The basis, dense and transposed, when it is small enough (:data:`DENSE_BYTES`): many
        columns at once are then one ``dgemm`` into a buffer whose rows are the entries of one
        column — 2–3× faster than the blocked lattice product at 50 columns, and contiguous.
    """

    of: str
    rows: dict[str, NDArray]
    cols: dict[str, NDArray]
    coords: dict[int, list[int]]
    local: dict[str, NDArray]
    Wt: NDArray | None = None


def _pattern_is_fixed(problem: DesignProblem) -> bool:
    model = problem.model
    linear = all(p.linear for p in model.parameters) and model.energy.is_quadratic
    return linear and not any(v.kind == "design" for v in problem.dv)


def structure(
    problem: DesignProblem,
    of: str,
    *,
    dense_bytes: int = DENSE_BYTES,
) -> PointStructure:
    """The sparsity of ``d(of)/dx`` (evaluates the problem at ``x0`` once); keeps a dense
    transposed basis for :func:`values` when it takes at most ``dense_bytes``."""
    ps = problem.point_set(of)
    n, d = ps.n_points, ps.dim
    G = problem.dD_dx(problem.dv.x0)
    fixed = _pattern_is_fixed(problem)
    sl = problem.dv.slices()
    coords: dict[int, list[int]] = {j: [] for j in range(d)}
    rows: dict[str, NDArray] = {}
    cols: dict[str, NDArray] = {}
    local: dict[str, NDArray] = {}
    basis = None
    for var in problem.dv:
        start = sl[var.name].start
        r_parts, c_parts, v_parts = [], [], []
        if var.kind == "local":
            if basis is None:
                basis = ps.embedding.basis.tocsc()
            sel = problem.local_selection(var.name)
            for k, (c, j) in enumerate(zip(sel.controls, sel.axes)):
                a, b = basis.indptr[c], basis.indptr[c + 1]
                r_parts.append(basis.indices[a:b] * d + j)
                c_parts.append(np.full(b - a, k))
                v_parts.append(basis.data[a:b])
            local[var.name] = np.concatenate(v_parts)
        else:
            for k in range(var.size):
                g = start + k
                noise = _NOISE * max(float(np.abs(G[:, g]).max()), 1e-300)
                for j in range(d):
                    if fixed and not (np.abs(G[j::d, g]) > noise).any():
                        continue
                    coords[j].append(g)
                    r_parts.append(np.arange(n) * d + j)
                    c_parts.append(np.full(n, k))
        rows[var.name] = np.concatenate(r_parts) if r_parts else np.zeros(0, np.int64)
        cols[var.name] = np.concatenate(c_parts) if c_parts else np.zeros(0, np.int64)
    Wt = None
    if any(coords.values()) and n * ps.embedding.n_control * 8 <= dense_bytes:
        Wt = np.ascontiguousarray(ps.embedding.basis.T.toarray())
    return PointStructure(of, rows, cols, coords, local, Wt)


def values(problem: DesignProblem, x: NDArray, st: PointStructure) -> dict[str, NDArray]:
    """Entries of ``d(of)/dx`` at ``x`` in the order of ``st.rows``/``st.cols`` (possibly
    views of one work array: copy before modifying)."""
    ps = problem.point_set(st.of)
    d = ps.dim
    G = problem.dD_dx(x)
    moved: dict[tuple[int, int], NDArray] = {}
    for j, gcols in st.coords.items():
        if not gcols:
            continue
        Gj = np.ascontiguousarray(G[j::d][:, gcols])
        if st.Wt is not None:
            Yt = Gj.T @ st.Wt  # (p, n): row = one column's entries, contiguous
        else:
            Yt = np.asarray(ps.embedding.displacement(Gj)).T
        for pos, g in enumerate(gcols):
            moved[(g, j)] = Yt[pos]
    sl = problem.dv.slices()
    out = {}
    for var in problem.dv:
        if var.kind == "local":
            out[var.name] = st.local[var.name]
            continue
        start = sl[var.name].start
        parts = [
            moved[(start + k, j)]
            for k in range(var.size)
            for j in range(d)
            if (start + k, j) in moved
        ]
        if len(parts) == 1:
            out[var.name] = parts[0]  # a view: the caller copies it into its own storage
        else:
            out[var.name] = np.concatenate(parts) if parts else np.zeros(0)
    return out

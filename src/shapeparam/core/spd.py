r"""Sparse Cholesky-type factorizations of symmetric positive definite matrices.

:class:`~shapeparam.core.schur.SchurKKT` factorizes the augmented energy ``M = K + ρJᵀJ``
``(N, N)`` once and solves with it for many right-hand sides.  Two backends:

* ``"pardiso"`` — Intel MKL PARDISO through :mod:`pypardiso` (a supernodal Cholesky with a
  METIS ordering; the optional extra ``shapeparam[pardiso]``).  Measured on a 20×20×20 elastic
  lattice (24,000 unknowns): 1.8 s against 11 s for SuperLU with a nested-dissection ordering.
* ``"superlu"`` — SciPy's SuperLU in symmetric mode (no off-diagonal pivoting), ordered by the
  caller's fill-reducing permutation (a deformer's
  :meth:`~shapeparam.core.deformer.Deformer.dof_ordering`, e.g. nested dissection of a lattice)
  or by minimum degree on ``M + Mᵀ``; always available.

``"auto"`` takes PARDISO where :mod:`pypardiso` imports and MKL loads, SuperLU otherwise; the
environment variable ``SHAPEPARAM_SPD_BACKEND`` (``auto``, ``pardiso``, ``superlu``) overrides
the choice for a whole process.

A matrix that is not (numerically) positive definite raises :class:`NotDefinite`: SuperLU by its
pivots, PARDISO by a failed Cholesky pivot or by an inverse-iteration estimate of ``M``'s
smallest eigenvalue (two solves) below ``pivot_tol`` times a bound on the largest.

:func:`factor_augmented` factorizes ``M = K + ρJᵀJ`` without forming it.  ``JᵀJ`` couples every
pair of controls one constraint row reads (a pilot point's ``4³`` B-spline window), which is far
denser than a lattice energy's stencil: on a 20×20×20 elastic lattice with 200 pilot points the
Cholesky factor of ``M`` has 20.3 M entries (32.4 GFlop) against ``K``'s 12.4 M.  With PARDISO
the factorized matrix is instead the quasi-definite

.. math::  A = \begin{pmatrix} K & J^T \\ J & -I/ρ \end{pmatrix},

whose Schur complement on the first block is ``M`` (``M x = b`` ⇔ ``A (x, ρJx) = (b, 0)``).  A
fill-reducing ordering of ``A`` may place each constraint row where it suits; METIS finds 14.1 M
entries (13.8 GFlop) for the matrix above.  PARDISO's symmetric indefinite ``LDLᵀ`` reports the
inertia of ``A``, which by Haynsworth's formula is that of ``-I/ρ`` plus that of ``M``: ``N``
positive and ``m`` negative pivots with none perturbed certify ``M`` positive definite.
Otherwise (a perturbed pivot, another inertia) the Cholesky of the formed ``M`` decides.
"""

from __future__ import annotations

import os
from functools import lru_cache
from typing import Protocol

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from ..errors import InputError, SolveError

__all__ = [
    "BACKENDS",
    "NotDefinite",
    "SPDFactor",
    "factor_augmented",
    "factor_spd",
    "pardiso_available",
]

BACKENDS = ("auto", "pardiso", "superlu")


class NotDefinite(SolveError):
    """The matrix to factorize is singular or indefinite (for ``K + ρ JᵀJ``: the parameters
    leave part of the energy's null space free; the caller falls back to the saddle-point
    factorization)."""


class SPDFactor(Protocol):
    """A factorization of an SPD matrix ``M`` ``(N, N)``."""

    #: ``"pardiso"`` or ``"superlu"``
    backend: str

    def solve(self, B: NDArray, *, refine: bool = True) -> NDArray:
        """``M⁻¹ B`` for ``B`` ``(N,)`` or ``(N, k)``; ``refine=False`` skips iterative
        refinement (about a third of the cost; relative residual ~1e-12 instead of ~1e-13)."""
        ...

    def solve_into(self, B: NDArray, out: NDArray, *, refine: bool = True) -> None:
        """``out ← M⁻¹ B`` for Fortran-ordered ``B`` and ``out`` ``(N, k)``."""
        ...

    def solve_columns(self, B, *, refine: bool = True) -> NDArray:
        """``M⁻¹ B`` ``(N, k)`` for a sparse or dense ``B`` ``(N, k)``, solved by column blocks;
        Fortran-ordered columns (each column contiguous, perhaps a row slice of a taller
        array)."""
        ...


#: columns solved for at once by ``solve_columns`` (bounds the dense right-hand side)
SOLVE_BLOCK = 256


def _columns_by_blocks(fac, B, refine: bool) -> NDArray:
    """``M⁻¹ B`` ``(N, k)``, Fortran-ordered, through ``fac.solve_into`` on column blocks
    written straight into the result."""
    N, k = B.shape
    out = np.empty((N, k), order="F")
    B = sps.csc_array(B) if sps.issparse(B) else np.asarray(B)
    for a in range(0, k, SOLVE_BLOCK):
        blk = B[:, a : a + SOLVE_BLOCK]
        rhs = (
            blk.toarray(order="F")
            if sps.issparse(blk)
            else np.asfortranarray(blk, dtype=np.float64)
        )
        fac.solve_into(rhs, out[:, a : a + SOLVE_BLOCK], refine=refine)
    return out


@lru_cache(maxsize=1)
def pardiso_available() -> bool:
    """Whether :mod:`pypardiso` imports and finds MKL's runtime library (checked once)."""
    try:
        import pypardiso

        solver = pypardiso.PyPardisoSolver(mtype=2)
    except (ImportError, OSError, AttributeError):  # no pypardiso, or MKL's runtime not found
        return False
    # pypardiso searches sys.prefix for the library on every construction (0.3 s); its
    # documented variable makes the next constructions load the library found now
    os.environ.setdefault("PYPARDISO_MKL_RT", str(solver.libmkl._name))
    return True


def _chosen(backend: str) -> str:
    env = os.environ.get("SHAPEPARAM_SPD_BACKEND", "").strip().lower()
    choice = env or backend
    if choice not in BACKENDS:
        source = "SHAPEPARAM_SPD_BACKEND" if env else "`backend`"
        raise InputError(f"{source} is {choice!r}; choose one of {', '.join(BACKENDS)}")
    if choice == "auto":
        return "pardiso" if pardiso_available() else "superlu"
    if choice == "pardiso" and not pardiso_available():
        raise InputError(
            "the 'pardiso' backend needs pypardiso and MKL: pip install 'shapeparam[pardiso]'"
        )
    return choice


def factor_spd(
    M,
    *,
    ordering: NDArray | None = None,
    backend: str = "auto",
    pivot_tol: float = 1e-12,
) -> SPDFactor:
    """Factorize a symmetric positive definite ``M`` ``(N, N)``.

    Parameters
    ----------
    M : (N, N) sparse array
        Symmetric positive definite (both triangles stored).
    ordering : (N,) ndarray of int, optional
        A fill-reducing permutation for SuperLU (``M[p][:, p]`` is factorized); PARDISO orders
        by itself.  Default minimum degree on ``M + Mᵀ``.
    backend : {"auto", "pardiso", "superlu"}
        See the module text; ``SHAPEPARAM_SPD_BACKEND`` overrides it.
    pivot_tol : float
        Relative size below which ``M`` counts as singular.

    Raises
    ------
    NotDefinite
        ``M`` is numerically singular or indefinite.

    Examples
    --------
    >>> M = sps.csr_array(np.array([[4.0, 1.0], [1.0, 3.0]]))
    >>> fac = factor_spd(M, backend="superlu")
    >>> np.round(fac.solve(np.array([1.0, 2.0])), 12).tolist()
    [0.090909090909, 0.636363636364]
    """
    if _chosen(backend) == "pardiso":
        return PardisoFactor(M, pivot_tol=pivot_tol)
    return SuperLUFactor(M, ordering=ordering, pivot_tol=pivot_tol)


def factor_augmented(
    K,
    J,
    rho: float,
    *,
    ordering: NDArray | None = None,
    backend: str = "auto",
    pivot_tol: float = 1e-12,
) -> SPDFactor:
    """Factorize ``M = K + ρ JᵀJ`` ``(N, N)``, through the quasi-definite ``A`` where possible.

    Parameters
    ----------
    K : (N, N) sparse array
        Symmetric positive semi-definite (both triangles stored).
    J : (m, N) sparse array
        Rows whose span fixes ``K``'s null space (then ``M`` is definite).
    rho : float
        ``ρ > 0``.
    ordering, backend, pivot_tol
        As for :func:`factor_spd`.

    Returns
    -------
    SPDFactor
        Solves with ``M``.  PARDISO: an :class:`AugmentedPardisoFactor` of ``A`` (module text),
        or the Cholesky of the formed ``M`` when ``A``'s ``LDLᵀ`` perturbed a pivot or found
        another inertia.  SuperLU: a factorization of the formed ``M``.

    Raises
    ------
    InputError
        ``K`` not square, ``J`` of another width, or ``ρ`` not finite and positive.
    NotDefinite
        ``M`` is numerically singular or indefinite.

    Examples
    --------
    >>> K = sps.csr_array(np.diag([1.0, 1.0, 0.0]))     # the third unknown costs nothing
    >>> J = sps.csr_array(np.array([[0.0, 1.0, 1.0]]))  # ... but J fixes it
    >>> fac = factor_augmented(K, J, 2.0, backend="superlu")
    >>> np.round(fac.solve(np.array([1.0, 5.0, 4.0])), 12).tolist()   # (K + 2 JᵀJ)⁻¹ b
    [1.0, 1.0, 1.0]
    """
    K = sps.csr_array(K)
    J = sps.csr_array(J)
    N = K.shape[0]
    if K.shape != (N, N) or J.shape[1] != N:
        raise InputError(
            f"factor_augmented needs K (N, N) and J (m, N); got K {K.shape} and J {J.shape}"
        )
    if not (np.isfinite(rho) and rho > 0):
        raise InputError(f"factor_augmented needs a finite `rho` > 0, got {rho!r}")
    if _chosen(backend) == "pardiso" and J.shape[0]:
        try:
            return AugmentedPardisoFactor(K, J, rho, pivot_tol=pivot_tol)
        except _NotQuasiDefinite:
            pass
    M = sps.csr_array(K + rho * sps.csr_array(sps.csr_array(J.T) @ J))
    return factor_spd(M, ordering=ordering, backend=backend, pivot_tol=pivot_tol)


class SuperLUFactor:
    """SuperLU in symmetric mode on a symmetrically permuted ``M``; one refinement per solve."""

    backend = "superlu"

    def __init__(self, M, *, ordering: NDArray | None = None, pivot_tol: float = 1e-12) -> None:
        M = sps.csc_array(M)
        M.sort_indices()
        self._M = M
        if ordering is not None:
            p = np.asarray(ordering, dtype=np.int64)
            if p.shape != (M.shape[0],) or not np.array_equal(np.sort(p), np.arange(M.shape[0])):
                raise InputError(f"`ordering` must be a permutation of 0..{M.shape[0] - 1}")
            self._perm = p
            Mp = sps.csc_array(M[p][:, p])
            Mp.sort_indices()
            spec = "NATURAL"
        else:
            self._perm, Mp, spec = None, M, "MMD_AT_PLUS_A"
        try:
            lu = spla.splu(
                Mp, permc_spec=spec, diag_pivot_thresh=0.0, options={"SymmetricMode": True}
            )
        except RuntimeError as exc:
            raise NotDefinite(f"the matrix is singular ({exc})") from exc
        piv = np.abs(lu.U.diagonal())
        if piv.size and (not np.isfinite(piv).all() or piv.min() <= pivot_tol * piv.max()):
            raise NotDefinite(
                f"the matrix is numerically singular (smallest pivot {piv.min():.3g} of "
                f"{piv.max():.3g})"
            )
        self._lu = lu

    def _raw(self, B: NDArray) -> NDArray:
        if self._perm is None:
            return self._lu.solve(B)
        out = np.empty_like(B)
        out[self._perm] = self._lu.solve(np.ascontiguousarray(B[self._perm]))
        return out

    def solve(self, B: NDArray, *, refine: bool = True) -> NDArray:
        B = np.asarray(B, dtype=np.float64)
        sol = self._raw(B)
        return sol + self._raw(B - self._M @ sol) if refine else sol

    def solve_into(self, B: NDArray, out: NDArray, *, refine: bool = True) -> None:
        """``out ← M⁻¹ B`` ``(N, k)`` (the same as :meth:`solve`, written into ``out``)."""
        out[...] = self.solve(B, refine=refine)

    def solve_columns(self, B, *, refine: bool = True) -> NDArray:
        """``M⁻¹ B`` ``(N, k)`` for a sparse or dense ``B``, by column blocks."""
        return _columns_by_blocks(self, B, refine)


#: PARDISO's iterative refinement steps per refined solve (its default)
REFINEMENT_STEPS = 2

#: PARDISO's matrix types: real symmetric positive definite (a Cholesky factorization) and real
#: symmetric indefinite (``LDLᵀ`` with Bunch–Kaufman pivots inside supernodes)
_MTYPE_SPD = 2
_MTYPE_SYMMETRIC = -2


def _upper_triangle(M: sps.csr_array) -> tuple[NDArray, NDArray, NDArray]:
    """``(data, indptr, indices)`` of the upper triangle (diagonal included) of ``M`` ``(N, N)``
    in sorted CSR form, by one mask over the stored entries (no COO round trip)."""
    if not M.has_canonical_format:
        M = M.copy()
        M.sum_duplicates()
    rows = np.repeat(np.arange(M.shape[0]), np.diff(M.indptr))
    keep = M.indices >= rows
    counts = np.bincount(rows[keep], minlength=M.shape[0])
    indptr = np.concatenate([[0], np.cumsum(counts)])
    return np.ascontiguousarray(M.data[keep], dtype=np.float64), indptr, M.indices[keep]


def _augmented_upper(
    K: sps.csr_array, J: sps.csr_array, rho: float
) -> tuple[NDArray, NDArray, NDArray]:
    """Upper triangle of ``A = [[K, Jᵀ], [J, -I/ρ]]`` ``(N + m, N + m)`` in sorted CSR form.

    Row ``i < N`` is ``K``'s upper row ``i`` followed by column ``i`` of ``J`` (shifted by
    ``N``, so still sorted); row ``N + j`` is the diagonal ``-1/ρ``.
    """
    N, m = K.shape[0], J.shape[0]
    kd, kp, ki = _upper_triangle(K)
    Jc = sps.csc_array(J)
    Jc.sort_indices()
    jp = Jc.indptr
    counts = np.concatenate([np.diff(kp) + np.diff(jp), np.ones(m, dtype=np.int64)])
    indptr = np.concatenate([[0], np.cumsum(counts)])
    data = np.empty(int(indptr[-1]))
    indices = np.empty(int(indptr[-1]), dtype=np.int64)
    # where K's entries go: row i starts at indptr[i], its K part takes diff(kp)[i] slots
    row_k = np.repeat(np.arange(N), np.diff(kp))
    at_k = indptr[row_k] + (np.arange(kp[-1]) - kp[row_k])
    data[at_k], indices[at_k] = kd, ki
    row_j = np.repeat(np.arange(N), np.diff(jp))
    at_j = indptr[row_j] + np.diff(kp)[row_j] + (np.arange(jp[-1]) - jp[row_j])
    data[at_j], indices[at_j] = Jc.data, Jc.indices + N
    diag = indptr[N:-1]
    data[diag], indices[diag] = -1.0 / rho, np.arange(N, N + m)
    return data, indptr, indices


def _default_iparm(libmkl, pt: NDArray, mtype: int) -> NDArray:
    """PARDISO's default ``iparm`` ``(64,)`` for ``mtype`` (``pardisoinit``).

    Not in MKL's reproducible mode (``iparm[33]``): with two threads the last bits of a
    20×20×20 lattice's gain vary from run to run (solution residuals 2–4e-15), and the
    reproducible mode made its set-up 1.5–1.9× slower (measured alternating, load ~2).
    """
    import ctypes

    iparm = np.zeros(64, dtype=np.int32)
    ip = ctypes.POINTER(ctypes.c_int32)
    libmkl.pardisoinit(
        pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)),
        ctypes.byref(ctypes.c_int32(mtype)),
        iparm.ctypes.data_as(ip),
    )
    return iparm


def _gershgorin(M: sps.csr_array) -> float:
    """The largest absolute row sum of ``M``: a bound on its largest eigenvalue."""
    rows = np.abs(M.data)
    return float(np.add.reduceat(rows, M.indptr[:-1]).max()) if rows.size else 0.0


class _Pardiso:
    """One MKL PARDISO factorization of a symmetric matrix given by its upper triangle.

    PARDISO is called directly (pypardiso only loads the library): the 1-based index arrays
    are made once, and a solve writes into the caller's Fortran-ordered array instead of a
    fresh one copied to C order.
    """

    def __init__(self, data: NDArray, indptr: NDArray, indices: NDArray, mtype: int) -> None:
        import pypardiso

        n = indptr.size - 1
        if n and not np.diff(indptr).all():
            raise NotDefinite("the matrix has an empty row")
        self.n, self.mtype = n, mtype
        self._data = np.ascontiguousarray(data, dtype=np.float64)
        self._ia = (indptr + 1).astype(np.int32)  # PARDISO's default 1-based CSR
        self._ja = (indices + 1).astype(np.int32)
        self._lib = pypardiso.PyPardisoSolver(mtype=mtype)  # loads MKL, types the call
        self._pt = np.zeros(64, dtype=np.int64)  # PARDISO's own handle of this factorization
        self.iparm = _default_iparm(self._lib.libmkl, self._pt, mtype)
        self._perm = np.zeros(max(n, 1), dtype=np.int32)
        self._alive = False
        try:
            self.call(12, np.zeros((n, 1), order="F"), np.zeros((n, 1), order="F"))
        except SolveError as exc:
            raise NotDefinite(f"the factorization failed ({exc})") from exc
        self._alive = True

    @property
    def perturbed(self) -> int:
        """Pivots PARDISO perturbed (``iparm[13]``)."""
        return int(self.iparm[13])

    @property
    def inertia(self) -> tuple[int, int]:
        """Positive and negative pivots of an indefinite factorization (``iparm[21:23]``)."""
        return int(self.iparm[21]), int(self.iparm[22])

    def call(self, phase: int, B: NDArray, X: NDArray) -> None:
        """One PARDISO call on ``B`` ``(n, k)`` into ``X`` ``(n, k)``, both Fortran-ordered."""
        import ctypes

        i32 = ctypes.c_int32
        ip = ctypes.POINTER(i32)
        fp = ctypes.POINTER(ctypes.c_double)
        err = i32(0)
        self._lib._mkl_pardiso(
            self._pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)),
            ctypes.byref(i32(1)),  # maxfct
            ctypes.byref(i32(1)),  # mnum
            ctypes.byref(i32(self.mtype)),
            ctypes.byref(i32(phase)),
            ctypes.byref(i32(self.n)),
            self._data.ctypes.data_as(fp),
            self._ia.ctypes.data_as(ip),
            self._ja.ctypes.data_as(ip),
            self._perm.ctypes.data_as(ip),
            ctypes.byref(i32(B.shape[1])),
            self.iparm.ctypes.data_as(ip),
            ctypes.byref(i32(0)),  # msglvl
            B.ctypes.data_as(fp),
            X.ctypes.data_as(fp),
            ctypes.byref(err),
        )
        if err.value != 0:
            raise SolveError(f"PARDISO phase {phase} returned error {err.value}")

    def solve_into(self, B: NDArray, out: NDArray, refine: bool) -> None:
        # iparm[7]: iterative refinement steps; without them a solve is 3x cheaper
        self.iparm[7] = REFINEMENT_STEPS if refine else 0
        self.call(33, B, out)

    def __del__(self) -> None:
        if not getattr(self, "_alive", False):
            return
        try:  # release MKL's memory of this factorization (phase -1)
            empty = np.zeros((self.n, 1), order="F")
            self.call(-1, empty, empty)
            self._alive = False
        except (ImportError, AttributeError, TypeError, OSError, SolveError):  # pragma: no cover
            pass


def _check_fortran(B: NDArray, out: NDArray) -> None:
    if not (B.flags.f_contiguous and out.flags.f_contiguous) or B.shape != out.shape:
        raise ValueError("solve_into needs Fortran-ordered B and out of one shape")
    if B.dtype != np.float64 or out.dtype != np.float64:
        raise ValueError("solve_into needs float64 arrays")


class _SolvesByBlocks:
    """:meth:`solve` and the definiteness check on top of a subclass's :meth:`solve_into`."""

    def solve_into(self, B: NDArray, out: NDArray, *, refine: bool = True) -> None:
        raise NotImplementedError

    def solve_columns(self, B, *, refine: bool = True) -> NDArray:
        """``M⁻¹ B`` ``(N, k)`` for a sparse or dense ``B``, by column blocks."""
        return _columns_by_blocks(self, B, refine)

    def solve(self, B: NDArray, *, refine: bool = True) -> NDArray:
        B = np.asarray(B, dtype=np.float64)
        B2 = np.asfortranarray(B.reshape(B.shape[0], -1))
        out = np.empty_like(B2, order="F")
        if B2.shape[1]:
            self.solve_into(B2, out, refine=refine)
        return out.reshape(B.shape)

    def _check_definite(self, n: int, lam_max: float, pivot_tol: float) -> None:
        """Inverse iteration: ``|x| / |M⁻¹ x|`` after two solves bounds ``λ_min`` from above;
        below ``pivot_tol · lam_max`` (a bound on ``λ_max``) the matrix counts as singular."""
        if not n:
            return
        x = np.random.default_rng(0).standard_normal(n)
        for _ in range(2):
            y = self.solve(x, refine=False)
            ny = float(np.linalg.norm(y))
            if not np.isfinite(ny) or ny == 0.0:
                raise NotDefinite("the matrix is singular (a solve was not finite)")
            lam_min = float(np.linalg.norm(x)) / ny
            x = y / ny
        if lam_min <= pivot_tol * lam_max:
            raise NotDefinite(
                f"the matrix is numerically singular (smallest eigenvalue about {lam_min:.3g} "
                f"of at most {lam_max:.3g})"
            )


class PardisoFactor(_SolvesByBlocks):
    """MKL PARDISO's supernodal Cholesky (``mtype = 2``) of ``M``'s upper triangle."""

    backend = "pardiso"

    def __init__(self, M, *, pivot_tol: float = 1e-12) -> None:
        M = sps.csr_array(M)
        data, indptr, indices = _upper_triangle(M)
        self._n = M.shape[0]
        try:
            self._fac = _Pardiso(data, indptr, indices, _MTYPE_SPD)
        except NotDefinite as exc:
            raise NotDefinite(f"the Cholesky factorization failed ({exc})") from exc
        self._check_definite(self._n, _gershgorin(M), pivot_tol)

    def solve_into(self, B: NDArray, out: NDArray, *, refine: bool = True) -> None:
        """``out ← M⁻¹ B`` for Fortran-ordered ``B`` and ``out`` ``(N, k)`` (``out`` may be a
        column block of a larger Fortran-ordered array); see :meth:`solve`."""
        _check_fortran(B, out)
        self._fac.solve_into(B, out, refine)


class _NotQuasiDefinite(Exception):
    """``A``'s ``LDLᵀ`` perturbed a pivot or has another inertia than ``(N, m)``."""


class AugmentedPardisoFactor(_SolvesByBlocks):
    """``M = K + ρJᵀJ`` ``(N, N)`` solved through PARDISO's ``LDLᵀ`` of the quasi-definite
    ``A = [[K, Jᵀ], [J, -I/ρ]]`` ``(N + m, N + m)`` (module text): ``M⁻¹ b`` is the first
    block of ``A⁻¹ (b, 0)``.

    Raises
    ------
    _NotQuasiDefinite
        A pivot was perturbed, or the inertia is not ``N`` positive and ``m`` negative
        (:func:`factor_augmented` then factorizes the formed ``M``).
    NotDefinite
        ``M`` is numerically singular (inverse iteration, as :class:`PardisoFactor`).
    """

    backend = "pardiso"

    def __init__(self, K: sps.csr_array, J: sps.csr_array, rho: float, *, pivot_tol: float):
        N, m = K.shape[0], J.shape[0]
        self._n, self._m = N, m
        self._work: tuple[NDArray, NDArray] | None = None
        try:
            self._fac = _Pardiso(*_augmented_upper(K, J, rho), _MTYPE_SYMMETRIC)
        except NotDefinite as exc:
            raise _NotQuasiDefinite(str(exc)) from exc
        if self._fac.perturbed or self._fac.inertia != (N, m):
            raise _NotQuasiDefinite(
                f"{self._fac.perturbed} perturbed pivots, inertia {self._fac.inertia}"
            )
        # ‖M‖ ≤ ‖K‖∞ + ρ ‖Jᵀ‖∞ ‖J‖∞ without forming JᵀJ
        absJ = abs(J)
        jt_inf = float(absJ.sum(axis=0).max()) if J.nnz else 0.0
        j_inf = float(absJ.sum(axis=1).max()) if J.nnz else 0.0
        self._check_definite(N, _gershgorin(K) + rho * jt_inf * j_inf, pivot_tol)

    def solve_into(self, B: NDArray, out: NDArray, *, refine: bool = True) -> None:
        """``out ← M⁻¹ B`` for Fortran-ordered ``B`` and ``out`` ``(N, k)`` (``out`` may be a
        column block of a larger Fortran-ordered array)."""
        _check_fortran(B, out)
        N, k = B.shape
        rhs, sol = self._workspace(k)
        rhs[:N] = B
        self._fac.solve_into(rhs, sol, refine)
        out[...] = sol[:N]

    def solve_columns(self, B, *, refine: bool = True) -> NDArray:
        """``M⁻¹ B`` ``(N, k)``: the first ``N`` rows of a Fortran-ordered ``(N + m, k)``
        array whose column blocks PARDISO writes directly (no copies of the solutions).  A
        sparse ``B`` is scattered into the right-hand side block by block (no dense copy)."""
        N, k = B.shape
        n = N + self._m
        out = np.empty((n, k), order="F")
        width = min(k, SOLVE_BLOCK)
        rhs = np.zeros((n, width), order="F")
        self._fac.iparm[7] = REFINEMENT_STEPS if refine else 0
        sparse = sps.issparse(B)
        if sparse:
            B = sps.csc_array(B)
            if not B.has_canonical_format:  # the scatter below needs each entry once
                B = B.copy()
                B.sum_duplicates()
        else:
            B = np.asarray(B, dtype=np.float64)
        for a in range(0, k, SOLVE_BLOCK):
            w = min(SOLVE_BLOCK, k - a)
            r = rhs[:, :w]
            if sparse:
                blk = B[:, a : a + w]
                cols = np.repeat(np.arange(w), np.diff(blk.indptr))
                r[blk.indices, cols] = blk.data
            else:
                r[:N] = B[:, a : a + w]
            self._fac.call(33, r, out[:, a : a + w])
            if sparse:
                r[blk.indices, cols] = 0.0
        return out[:N]

    def _workspace(self, k: int) -> tuple[NDArray, NDArray]:
        """Fortran-ordered ``(N + m, k)`` right-hand side (last ``m`` rows zero: PARDISO leaves
        it unchanged) and solution, kept for the next solve of ``k`` columns."""
        if self._work is None or self._work[0].shape[1] != k:
            n = self._n + self._m
            self._work = (np.zeros((n, k), order="F"), np.empty((n, k), order="F"))
        return self._work

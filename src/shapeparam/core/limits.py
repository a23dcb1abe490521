"""Sizes checked before work: refuse a factorization that cannot fit, before starting it.

The cost of a solve is that of factorizing the constraint system (:mod:`shapeparam.core.solver`).
It is estimated from the sizes alone, before the energy matrix is even assembled:

* dense (:class:`~shapeparam.core.solver.DenseNullSpace`): the SVD of ``J`` keeps ``N × N``
  factors, about ``4 N²`` doubles;
* sparse (:class:`~shapeparam.core.solver.SparseKKT`): the LU factors of the saddle-point
  matrix.  Their size was measured on lattice energies (``docs/reliability.md``): in 2D
  ``nnz(L+U) ≈ 6·10⁶ (N / 2·10⁴)^1.4``, in 3D ``≈ 2.6·10⁷ (N / 1.75·10⁴)^1.83``, about 12
  bytes per entry plus SuperLU's work space.  SuperLU indexes its factors with 32-bit
  integers, so more than ``2³¹`` entries cannot be factorized at all.

A problem whose estimate exceeds the memory limit raises :class:`~shapeparam.errors.SizeLimitError`
naming the estimate, the limit and how to lift it.  The limit is the memory available on the
machine (``MemAvailable`` of ``/proc/meminfo``), or ``SHAPEPARAM_MEMORY_LIMIT`` (in GB) when set.
"""

from __future__ import annotations

import os

from ..errors import SizeLimitError

__all__ = [
    "SUPERLU_MAX_ENTRIES",
    "check_factorization_size",
    "estimate_bytes",
    "estimate_seconds",
    "memory_limit",
    "sparse_lu_entries",
]

#: SuperLU's factors are indexed by 32-bit integers.
SUPERLU_MAX_ENTRIES = 2**31 - 1

_BYTES_PER_ENTRY = 12 * 1.5  # value + row index, with SuperLU's work space


def sparse_lu_entries(n_dof: int, dim: int) -> float:
    """Estimated ``nnz(L + U)`` of the sparse KKT factorization for ``n_dof`` unknowns."""
    if dim == 2:
        return 6e6 * (max(n_dof, 1) / 2e4) ** 1.4
    return 2.6e7 * (max(n_dof, 1) / 1.75e4) ** 1.83


def estimate_seconds(n_dof: int, dim: int) -> float:
    """Rough time of the sparse factorization, as measured on a loaded 2-core machine."""
    if dim == 2:
        return 3.2 * (max(n_dof, 1) / 2e4) ** 1.75
    return 48.0 * (max(n_dof, 1) / 1.75e4) ** 1.8


def estimate_bytes(n_dof: int, n_rows: int, dim: int, method: str) -> float:
    """Estimated peak memory in bytes of factorizing ``n_dof`` unknowns, ``n_rows`` parameter
    values, with ``method`` ``"dense"`` or ``"sparse"``."""
    if method == "dense":
        return 8.0 * (4.0 * n_dof * n_dof + 2.0 * n_rows * n_dof)
    return _BYTES_PER_ENTRY * sparse_lu_entries(n_dof, dim)


def memory_limit() -> float:
    """Bytes a factorization may use: ``SHAPEPARAM_MEMORY_LIMIT`` GB, else what is available."""
    env = os.environ.get("SHAPEPARAM_MEMORY_LIMIT")
    if env:
        try:
            return float(env) * 1e9
        except ValueError:
            raise SizeLimitError(
                f"SHAPEPARAM_MEMORY_LIMIT={env!r} is not a number of gigabytes"
            ) from None
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def check_factorization_size(n_dof: int, n_rows: int, dim: int, method: str) -> None:
    """Raise :class:`SizeLimitError` when the factorization cannot fit.

    Parameters
    ----------
    n_dof : int
        Unknowns ``N`` (control points × dimension).
    n_rows : int
        Parameter values ``m``.
    dim : int
        2 or 3.
    method : {"dense", "sparse"}
    """
    need = estimate_bytes(n_dof, n_rows, dim, method)
    if method == "sparse" and sparse_lu_entries(n_dof, dim) > SUPERLU_MAX_ENTRIES:
        raise SizeLimitError(
            f"{n_dof:,} unknowns are too many for the sparse solver: its factors would hold "
            f"about {sparse_lu_entries(n_dof, dim):.2g} entries, more than SuperLU's limit of "
            f"{SUPERLU_MAX_ENTRIES:.3g} (and would take of the order of "
            f"{estimate_seconds(n_dof, dim) / 3600:.2g} h); use a coarser lattice (fewer control "
            "points)"
        )
    limit = memory_limit()
    if need > limit:
        raise SizeLimitError(
            f"factorizing {n_dof:,} unknowns with the {method} solver needs about "
            f"{need / 1e9:.3g} GB, more than the {limit / 1e9:.3g} GB allowed; use a coarser "
            "lattice"
            + (", or solver='sparse'" if method == "dense" else "")
            + ", or set SHAPEPARAM_MEMORY_LIMIT (GB) to lift the limit"
        )

r"""Geometric constraints the optimizer sees: the interface.

A geometric constraint is a small function ``g(P)`` of a few *support points* ``P`` ``(k, d)``
with a sparse exact jacobian ``dg/dP``.  The support points are fixed linear combinations of the
points of one or more point sets,

.. math::  P = \begin{bmatrix} S_1 Q_1 \\ S_2 Q_2 \\ \vdots \end{bmatrix},

where ``Q_i`` are the deformed coordinates of point set ``i`` and ``S_i`` a sparse matrix fixed
at set-up: a vertex selection, or the barycentric weights of a ray's hit on a triangle
(:mod:`shapeparam.geomcon.raycast`).  As the point sets follow the deformation ``D``
(``Q_i = Q_{i,0} + W_i D``), ``P = P_0 + (S W) D`` costs only the ``k`` support rows — never a
full surface — and

.. math::  \frac{dg}{dx} = \frac{dg}{dP}\,(S W \otimes I_d)\,\frac{dD}{dx}

is exact.  These constraints are *complementary* to the shape parameters of the
parameterization: those are met by the solve; these are reported to the optimizer with bounds.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["GeometricConstraint", "selection"]


def selection(indices: NDArray, n: int) -> sps.csr_array:
    """A 0/1 matrix ``(k, n)`` picking rows ``indices`` of an ``(n, d)`` point array."""
    idx = np.asarray(indices, dtype=np.int64).reshape(-1)
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        bad = int(idx[(idx < 0) | (idx >= n)][0])
        raise InputError(f"vertex {bad} is outside 0..{n - 1}")
    return sps.csr_array((np.ones(idx.size), (np.arange(idx.size), idx)), shape=(idx.size, n))


class GeometricConstraint(ABC):
    """A differentiable function of support points, evaluated on deformed point sets.

    Subclasses set :attr:`sources` in ``__init__`` and implement :meth:`raw_value` and
    :meth:`raw_jacobian`.

    Parameters
    ----------
    scaled : bool
        Report values divided by their baseline values (pyGeo's ``scaled=True``): a bound of
        1.0 then means "no less than the baseline".

    Attributes
    ----------
    sources : list of (str, (k_i, n_i) sparse array)
        Point-set name and support matrix ``S_i`` per block of support points.
    name : str
        Set when added to a problem.
    """

    kind = "geometric"

    def __init__(self, *, scaled: bool = False) -> None:
        self.scaled = bool(scaled)
        self.sources: list[tuple[str, sps.csr_array]] = []
        self.name = ""
        self._ref: NDArray | None = None

    # ------------------------------------------------------------------ to implement
    @property
    @abstractmethod
    def size(self) -> int:
        """Number of scalar values."""

    @abstractmethod
    def raw_value(self, P: NDArray) -> NDArray:
        """Unscaled values ``(size,)`` at support points ``P`` ``(k, d)``."""

    @abstractmethod
    def raw_jacobian(self, P: NDArray) -> sps.csr_array:
        """Exact ``d raw_value / dP`` ``(size, k d)``; column ``i d + j`` is coordinate ``j`` of
        support point ``i``."""

    def labels(self) -> list[str]:
        """One label per value."""
        return [str(i) for i in range(self.size)]

    # ------------------------------------------------------------------ shared
    @property
    def n_support(self) -> int:
        """Number of support points k."""
        return int(sum(S.shape[0] for _, S in self.sources))

    def bind(self, P0: NDArray) -> None:
        """Record the baseline (for ``scaled``); called once by the owning problem."""
        raw = np.asarray(self.raw_value(P0), dtype=np.float64).reshape(-1)
        if raw.size != self.size:
            raise InputError(
                f"constraint {self.name!r} returned {raw.size} values, expected {self.size}"
            )
        if self.scaled:
            if (np.abs(raw) < 1e-300).any():
                i = int(np.flatnonzero(np.abs(raw) < 1e-300)[0])
                raise InputError(
                    f"constraint {self.name!r}: baseline value {i} is zero; it cannot be scaled"
                )
            self._ref = raw
        else:
            self._ref = None

    def value(self, P: NDArray) -> NDArray:
        """Values ``(size,)`` (divided by the baseline when ``scaled``)."""
        raw = np.asarray(self.raw_value(P), dtype=np.float64).reshape(-1)
        return raw if self._ref is None else raw / self._ref

    def jacobian(self, P: NDArray) -> sps.csr_array:
        """Exact ``d value / dP`` ``(size, k d)`` sparse."""
        J = sps.csr_array(self.raw_jacobian(P))
        if J.shape != (self.size, P.size):
            raise InputError(
                f"constraint {self.name!r} returned a jacobian of shape {J.shape}, "
                f"expected {(self.size, P.size)}"
            )
        if self._ref is None:
            return J
        return sps.csr_array(sps.diags_array(1.0 / self._ref) @ J)

    def source_names(self) -> Sequence[str]:
        """Point-set names this constraint reads."""
        return [n for n, _ in self.sources]

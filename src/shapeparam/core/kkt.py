"""The interface every factorization of the KKT system of Eq. 8 implements.

Kept apart from :mod:`shapeparam.core.solver` so that every solver module (dense, sparse, Schur)
depends on the interface, not on each other.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from numpy.typing import NDArray

__all__ = ["KKTFactorization"]


class KKTFactorization(ABC):
    """A factorization for fixed ``K`` and ``J``; :meth:`solve` costs a back-substitution."""

    n_dof: int
    n_rows: int
    #: rank of ``J`` (independent parameter rows)
    rank: int
    #: ``σ_max / σ_min`` of ``J`` over its rank: how much a target change can be amplified
    condition: float

    @abstractmethod
    def solve(self, r: NDArray, g: NDArray | None = None) -> NDArray:
        """Step ``Δ`` ``(N,)`` minimising ``ΔᵀKΔ + 2 gᵀΔ`` subject to ``JΔ = r`` (best fit).

        Parameters
        ----------
        r : (m,) ndarray
            Requested change of the parameter values.
        g : (N,) ndarray, optional
            ``K Dᵏ − b``: the energy gradient (halved) at the current iterate; zero from rest.
        """

    @abstractmethod
    def gain(self) -> NDArray:
        """``dΔ/dr`` ``(N, m)`` dense: the exact sensitivity of the step to the targets."""

    @abstractmethod
    def multipliers(self, grad: NDArray) -> NDArray:
        """Lagrange multipliers ``λ`` ``(m,)`` with ``Jᵀλ ≈ −grad`` (least squares)."""

"""Built-in plugin: the energies every deformer has (least-squares)."""

from __future__ import annotations

from ..hookspecs import hookimpl
from ..registry import Registry


@hookimpl
def shapeparam_register_energies(registry: Registry) -> None:
    """Register the least-squares (minimum-norm, paper Eq. 3) energy."""
    from .energy import LeastSquares

    registry.add_energy("least-squares", LeastSquares, description="K = I: minimum-norm (Eq. 3)")

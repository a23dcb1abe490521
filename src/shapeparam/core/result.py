"""The outcome of a solve."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["SolveResult"]


@dataclass(frozen=True)
class SolveResult:
    """What :meth:`ShapeModel.solve` returns.

    Attributes
    ----------
    points : (n, d) ndarray
        Deformed surface ``T``.
    D : (n_control, d) ndarray
        Control displacements from the baseline.
    targets, values, residuals : dict of str to (size,) ndarray
        Per parameter: requested value ``X``, achieved value ``F(T)``, and ``X − F(T)``.
    energy : float
        ``Dᵀ K D`` (paper Eq. 6).
    iterations : int
        Newton–KKT iterations (1 for a linear problem).
    converged : bool
    history : list of float
        Max-norm of the residual after each iteration.
    timings : dict of str to float
        Seconds spent in ``"factorize"``, ``"solve"``, ``"apply"``.
    flipped : (k,) ndarray of int
        Elements (3D faces, 2D segments) the deformation turned over against their neighbours
        (see :mod:`shapeparam.core.orientation`); empty for a sound shape.  A model with
        ``flips="raise"`` never returns a result with flipped elements.
    """

    points: NDArray
    D: NDArray
    targets: dict[str, NDArray]
    values: dict[str, NDArray]
    residuals: dict[str, NDArray]
    energy: float
    iterations: int = 1
    converged: bool = True
    history: list[float] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    flipped: NDArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def max_residual(self) -> float:
        """Largest absolute residual over all parameters."""
        if not self.residuals:
            return 0.0
        return float(max(np.abs(r).max() for r in self.residuals.values()))

    def residual_table(self) -> list[dict[str, Any]]:
        """Rows ``{name, target, value, residual}`` for reports (lists of floats)."""
        return [
            {
                "name": name,
                "target": self.targets[name].tolist(),
                "value": self.values[name].tolist(),
                "residual": self.residuals[name].tolist(),
            }
            for name in self.targets
        ]

r"""The multipoint drag objective of paper Eq. 14.

.. math::

    \mathcal{J} = \sum_{j=1}^{k} \Big[ C_{D,j} + \Big(1 - \frac{C_{L,j}}{C_{L,j}^*}\Big)^2 \Big]

over design points ``j`` (Mach number and target lift ``C*_L``), each flown at its own angle of
attack, which is a design variable.  Its gradient follows from the flow derivatives
``dC_L/dθ`` and ``dC_D/dθ`` by

.. math::

    \frac{d\mathcal{J}}{dθ} = \sum_j \Big[ \frac{dC_{D,j}}{dθ}
        - \frac{2}{C_{L,j}^*}\Big(1 - \frac{C_{L,j}}{C_{L,j}^*}\Big)\frac{dC_{L,j}}{dθ} \Big].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shapeparam.errors import InputError

__all__ = ["PAPER_POINTS", "DesignPoint", "objective_gradient", "objective_value"]


@dataclass(frozen=True)
class DesignPoint:
    """One flight condition of a multipoint design.

    Parameters
    ----------
    cl_target : float
        The lift coefficient sought, ``C*_L`` (nonzero).
    mach : float
        Free-stream Mach number.
    primary : bool
        The point reported in the first columns of Table 2.
    """

    cl_target: float
    mach: float = 0.75
    primary: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.cl_target) and self.cl_target != 0.0):
            raise InputError(f"`cl_target` must be finite and nonzero, got {self.cl_target!r}")
        if not (math.isfinite(self.mach) and 0.0 < self.mach < 1.0):
            raise InputError(f"`mach` must be subsonic and positive, got {self.mach!r}")

    @property
    def label(self) -> str:
        """``"CL 0.63"``."""
        return f"CL {self.cl_target:g}"


#: Paper §5.B: M = 0.75 at C*_L = 0.63 (primary), 0.42 and 0.81.
PAPER_POINTS: tuple[DesignPoint, ...] = (
    DesignPoint(0.63, 0.75, primary=True),
    DesignPoint(0.42, 0.75),
    DesignPoint(0.81, 0.75),
)


def _targets(points: Sequence[DesignPoint], cl: NDArray) -> NDArray:
    target = np.array([p.cl_target for p in points], dtype=np.float64)
    if cl.shape[0] != target.size:
        raise InputError(f"{cl.shape[0]} lift values for {target.size} design points")
    return target


def objective_value(points: Sequence[DesignPoint], cl: ArrayLike, cd: ArrayLike) -> float:
    """Eq. 14 for lift and drag coefficients ``(k,)`` at the ``k`` design points."""
    cl = np.asarray(cl, dtype=np.float64).reshape(-1)
    cd = np.asarray(cd, dtype=np.float64).reshape(-1)
    target = _targets(points, cl)
    if cd.shape != cl.shape:
        raise InputError(f"`cd` has {cd.size} values, `cl` {cl.size}")
    return float(np.sum(cd + (1.0 - cl / target) ** 2))


def objective_gradient(
    points: Sequence[DesignPoint], cl: ArrayLike, dcl: ArrayLike, dcd: ArrayLike
) -> NDArray:
    """Gradient of Eq. 14 from the flow derivatives.

    Parameters
    ----------
    points : sequence of DesignPoint
    cl : (k,) array_like
        Lift coefficients at the design.
    dcl, dcd : (k, p) array_like
        Derivatives of lift and drag at each point with respect to the ``p`` design variables.

    Returns
    -------
    (p,) ndarray
    """
    cl = np.asarray(cl, dtype=np.float64).reshape(-1)
    target = _targets(points, cl)
    dcl = np.atleast_2d(np.asarray(dcl, dtype=np.float64))
    dcd = np.atleast_2d(np.asarray(dcd, dtype=np.float64))
    if dcl.shape != dcd.shape or dcl.shape[0] != cl.size:
        raise InputError(f"`dcl` {dcl.shape} and `dcd` {dcd.shape} must both be ({cl.size}, p)")
    weight = -2.0 * (1.0 - cl / target) / target
    return dcd.sum(axis=0) + weight @ dcl

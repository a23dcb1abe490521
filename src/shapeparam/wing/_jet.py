"""Forward-mode derivatives for small closed-form maps (first order, exact to rounding).

A :class:`Jet` carries a value and its gradient with respect to ``p`` inputs; arithmetic and
``sin``/``cos``/``tan`` propagate both by the chain rule (and accept plain floats too).  The wing
parameter maps are written once, generic in the number type: run on floats for values, on jets
for exact jacobians that cannot drift from the values.

Examples
--------
>>> a, b = Jet.variables([2.0, 3.0])
>>> f = a * b + sin(a)
>>> round(f.value, 6), f.grad.round(6).tolist()
(6.909297, [2.583853, 2.0])
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["Jet", "cos", "sin", "stack", "tan"]

Number = float | int | np.floating


class Jet:
    """A scalar value with its gradient ``(p,)``."""

    __slots__ = ("grad", "value")

    def __init__(self, value: float, grad: NDArray) -> None:
        self.value = float(value)
        self.grad = grad

    @staticmethod
    def variables(values: Sequence[float]) -> list[Jet]:
        """Independent variables: jet ``i`` has the unit gradient ``e_i``."""
        eye = np.eye(len(values))
        return [Jet(v, eye[i]) for i, v in enumerate(values)]

    def _lift(self, other: Jet | Number) -> Jet:
        return other if isinstance(other, Jet) else Jet(float(other), np.zeros_like(self.grad))

    def __add__(self, other: Jet | Number) -> Jet:
        o = self._lift(other)
        return Jet(self.value + o.value, self.grad + o.grad)

    __radd__ = __add__

    def __sub__(self, other: Jet | Number) -> Jet:
        o = self._lift(other)
        return Jet(self.value - o.value, self.grad - o.grad)

    def __rsub__(self, other: Jet | Number) -> Jet:
        return self._lift(other) - self

    def __neg__(self) -> Jet:
        return Jet(-self.value, -self.grad)

    def __mul__(self, other: Jet | Number) -> Jet:
        o = self._lift(other)
        return Jet(self.value * o.value, self.grad * o.value + o.grad * self.value)

    __rmul__ = __mul__

    def __truediv__(self, other: Jet | Number) -> Jet:
        o = self._lift(other)
        return Jet(
            self.value / o.value, (self.grad * o.value - o.grad * self.value) / (o.value * o.value)
        )

    def __rtruediv__(self, other: Jet | Number) -> Jet:
        return self._lift(other) / self

    def __repr__(self) -> str:
        return f"Jet({self.value!r}, {self.grad!r})"


def sin(x: Jet | Number) -> Jet | float:
    """``sin`` of a jet (or of a plain number)."""
    if not isinstance(x, Jet):
        return float(np.sin(x))
    return Jet(np.sin(x.value), np.cos(x.value) * x.grad)


def cos(x: Jet | Number) -> Jet | float:
    """``cos`` of a jet (or of a plain number)."""
    if not isinstance(x, Jet):
        return float(np.cos(x))
    return Jet(np.cos(x.value), -np.sin(x.value) * x.grad)


def tan(x: Jet | Number) -> Jet | float:
    """``tan`` of a jet (or of a plain number)."""
    if not isinstance(x, Jet):
        return float(np.tan(x))
    c = np.cos(x.value)
    return Jet(np.tan(x.value), x.grad / (c * c))


def stack(jets: Sequence[Jet | Number], p: int) -> tuple[NDArray, NDArray]:
    """Values ``(q,)`` and jacobian ``(q, p)`` of a list of jets (plain numbers: constants)."""
    vals = np.empty(len(jets))
    jac = np.zeros((len(jets), p))
    for i, j in enumerate(jets):
        if isinstance(j, Jet):
            vals[i] = j.value
            jac[i] = j.grad
        else:
            vals[i] = float(j)
    return vals, jac

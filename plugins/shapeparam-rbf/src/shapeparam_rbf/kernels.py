r"""Radial kernels as data: the function and what the interpolation needs to know about it.

An RBF interpolant of values ``f_j`` given at centres ``c_j`` is

.. math::  s(x) = \sum_j \lambda_j\, \varphi(\lVert x - c_j \rVert) + p(x),
           \qquad \sum_j \lambda_j\, q(c_j) = 0 \ \ \forall q \in \Pi_m,

with ``p`` a polynomial of degree ``m``.  A kernel that is *conditionally* positive definite of
order ``k`` needs ``m >= k - 1`` for the interpolation matrix to be invertible
(:attr:`Kernel.min_degree`; ``-1`` means no polynomial is needed).  With ``m >= 1`` the interpolant
reproduces affine data exactly, which is what makes an RBF deformer reproduce affine motions.

The table mirrors scipy's ``_rbfinterp`` (``_AVAILABLE``, ``_NAME_TO_MIN_DEGREE``), with the
signs chosen so that every kernel's native form ``λᵀΦλ`` is nonnegative on the moment-constrained
coefficients.

Native energy
-------------
For the polyharmonic kernels in their natural dimension the native form is the thin-plate bending
energy: with ``φ(r) = r² log r`` in 2D or ``φ(r) = -r`` in 3D (both ``8π`` times the fundamental
solution of ``Δ²``),

.. math::  \int_{\mathbb R^d} \lVert D^2 s \rVert_F^2 \, dx = 8\pi\, \lambda^T \Phi \lambda ,

so :attr:`Kernel.native_constant` is ``{2: 8π}`` and ``{3: 8π}`` respectively; elsewhere it is 1
and ``λᵀΦλ`` is the (unnamed) native-space semi-norm.

Examples
--------
>>> import numpy as np
>>> KERNELS["wendland-c2"](np.array([0.0, 0.5, 2.0]), 1.0).tolist()
[1.0, 0.1875, 0.0]
>>> NAME_TO_MIN_DEGREE["thin-plate"]
1
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from shapeparam.errors import InputError

__all__ = ["DEFAULT_KERNEL", "KERNELS", "NAME_TO_MIN_DEGREE", "Kernel", "get_kernel"]


@dataclass(frozen=True)
class Kernel:
    """A radial kernel ``φ(r)`` and its metadata.

    Attributes
    ----------
    name : str
        Table key.
    function : callable
        ``function(r, length_scale)`` with ``r`` an ndarray of distances ``>= 0``; ``length_scale``
        is ``None`` for scale-free kernels.
    min_degree : int
        Smallest polynomial degree giving a unique interpolant (``-1``: none needed).
    compact : bool
        ``φ(r) = 0`` for ``r >= length_scale``: interpolation matrices are sparse.
    scaled : bool
        Takes a length scale (support radius or shape length).
    native_constant : dict of int to float
        Factor turning ``λᵀΦλ`` into the physical bending energy ``∫‖D²s‖²`` in the dimensions
        where it is one (see the module docstring); 1 elsewhere.
    description : str
        One line for listings.
    """

    name: str
    function: Callable[[NDArray, float | None], NDArray] = field(repr=False)
    min_degree: int
    compact: bool
    scaled: bool
    native_constant: dict[int, float]
    description: str

    def __call__(self, r: NDArray, length_scale: float | None = None) -> NDArray:
        """``φ(r)`` for distances ``r`` (any shape), float64."""
        return self.function(np.asarray(r, dtype=np.float64), length_scale)

    def energy_constant(self, dim: int) -> float:
        """Factor of ``λᵀΦλ`` in the native energy for dimension ``dim``."""
        return float(self.native_constant.get(dim, 1.0))


def _thin_plate(r: NDArray, _: float | None) -> NDArray:
    out = np.zeros_like(r)
    pos = r > 0
    out[pos] = r[pos] ** 2 * np.log(r[pos])
    return out


def _biharmonic(r: NDArray, _: float | None) -> NDArray:
    return -r


def _wendland_c2(r: NDArray, rho: float | None) -> NDArray:
    q = r / rho
    return np.where(q < 1.0, (1.0 - q) ** 4 * (4.0 * q + 1.0), 0.0)


def _multiquadric(r: NDArray, ell: float | None) -> NDArray:
    return -np.sqrt(1.0 + (r / ell) ** 2)


def _gaussian(r: NDArray, ell: float | None) -> NDArray:
    return np.exp(-((r / ell) ** 2))


_EIGHT_PI = 8.0 * math.pi

#: Available kernels by name.
KERNELS: dict[str, Kernel] = {
    k.name: k
    for k in (
        Kernel(
            "thin-plate",
            _thin_plate,
            1,
            False,
            False,
            {2: _EIGHT_PI},
            "r² log r; the bending-energy minimiser in 2D (global)",
        ),
        Kernel(
            "biharmonic",
            _biharmonic,
            0,
            False,
            False,
            {3: _EIGHT_PI},
            "-r; the bending-energy minimiser in 3D (global)",
        ),
        Kernel(
            "wendland-c2",
            _wendland_c2,
            -1,
            True,
            True,
            {},
            "(1-r/ρ)⁴₊(4r/ρ+1); C² with compact support ρ = length_scale (sparse)",
        ),
        Kernel("multiquadric", _multiquadric, 0, False, True, {}, "-sqrt(1+(r/ℓ)²) (global)"),
        Kernel(
            "gaussian",
            _gaussian,
            -1,
            False,
            True,
            {},
            "exp(-(r/ℓ)²) (global; ill-conditioned for large ℓ)",
        ),
    )
}

#: Minimum polynomial degree per kernel (scipy's ``_NAME_TO_MIN_DEGREE``).
NAME_TO_MIN_DEGREE: dict[str, int] = {name: k.min_degree for name, k in KERNELS.items()}

#: Kernel used when none is named.
DEFAULT_KERNEL = "thin-plate"


def get_kernel(kernel: str | Kernel) -> Kernel:
    """Look a kernel up by name (a :class:`Kernel` is returned as is).

    Raises
    ------
    InputError
        Unknown name; the message lists the choices.
    """
    if isinstance(kernel, Kernel):
        return kernel
    try:
        return KERNELS[kernel]
    except (KeyError, TypeError):
        raise InputError(
            f"unknown RBF `kernel` {kernel!r}; choose one of {', '.join(sorted(KERNELS))}"
        ) from None

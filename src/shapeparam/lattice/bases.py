r"""One-dimensional bases of a lattice axis: every basis a peer tool uses, with derivatives.

A lattice axis with ``n`` control points maps a parameter :math:`u` to weights on a contiguous
*window* of ``width`` controls.  Every basis returns, vectorized over ``m`` parameters,
``values`` ``(m, width)``, ``first`` ``(m,)`` (the window's first control) and, on request, the
derivatives ``dvalues`` ``(m, width)`` with respect to ``u`` — the same layout as
:mod:`shapeparam.lattice.bspline`, so the fast
:class:`~shapeparam.lattice.embedding.LatticeEmbedding`
applies any of them.

Kinds (table :data:`KINDS`)
---------------------------
``"bspline"``
    Clamped uniform B-spline of degree ``p`` (``1 <= p <= n - 1``; pyGeo's *order* ``k = p + 1``,
    default ``p = min(3, n - 1)`` as pyGeo's ``kmax = 4``).  Knots: ``p + 1`` zeros, the uniform
    interior knots ``1/(n-p), ..., (n-p-1)/(n-p)``, ``p + 1`` ones (pyGeo's ``uniformKnots``).
    The rest map of a lattice is :math:`X(u) = \sum N_i(u) P_i` with the file's control points
    :math:`P_i`; its parametric control positions are the Greville abscissae.
``"bernstein"``
    Bernstein polynomials of degree ``n - 1`` on all ``n`` controls (PyGeM's and SU2's Bézier
    convention): :math:`B_i(u) = \binom{n-1}{i} u^i (1-u)^{n-1-i}`.  Rest positions ``i/(n-1)``.
``"blender-linear"``, ``"blender-cardinal"``, ``"blender-catmull-rom"``, ``"blender-bspline"``
    Blender's lattice interpolation types (``key_curve_position_weights``): with
    :math:`s = u (n-1)`, :math:`f = \lfloor s \rfloor`, :math:`t = s - f`, four weights on
    indices :math:`f-1 .. f+2`, clamped to ``[0, n-1]`` (repeated indices add up).  Linear:
    :math:`(0, 1-t, t, 0)`; cardinal (tension :math:`c = 0.71`) and Catmull-Rom (:math:`c = 0.5`):
    :math:`(-c t^3 + 2c t^2 - c t,\ (2-c) t^3 + (c-3) t^2 + 1,\ (c-2) t^3 + (3-2c) t^2 + c t,\
    c t^3 - c t^2)`; B-spline: the uniform cubic B-spline weights.  Blender applies them to
    control *displacements* over a regular rest grid, so the rest map of such an axis is the
    piecewise-linear interpolation of the rest controls at ``u_i = i/(n-1)``
    (:meth:`AxisBasis.rest`).
    They extrapolate beyond ``[0, 1]`` as Blender does.

Examples
--------
>>> b = AxisBasis("bernstein", 3)
>>> values, first = b.evaluate([0.5])
>>> values.tolist(), first.tolist()
([[0.25, 0.5, 0.25]], [0])
>>> AxisBasis("bspline", 6, degree=2).width
3
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from math import comb

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["BLENDER_TENSION", "KINDS", "AxisBasis", "axis_bases", "basis_weights"]

#: tension of Blender's cardinal and Catmull-Rom weights
BLENDER_TENSION = {"blender-cardinal": 0.71, "blender-catmull-rom": 0.5}

#: every basis kind with what it promises: whether the rest map interpolates the rest controls
#: with the basis itself (affine reproduction), and whether it extrapolates beyond [0, 1]
KINDS: dict[str, dict[str, bool]] = {
    "bspline": {"affine": True, "extrapolates": False},
    "bernstein": {"affine": True, "extrapolates": False},
    "blender-linear": {"affine": False, "extrapolates": True},
    "blender-cardinal": {"affine": False, "extrapolates": True},
    "blender-catmull-rom": {"affine": False, "extrapolates": True},
    "blender-bspline": {"affine": False, "extrapolates": True},
}


def _parameters(u: ArrayLike) -> NDArray:
    arr = np.asarray(u, dtype=np.float64).ravel()
    if not np.isfinite(arr).all():
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise InputError(f"`u` has a non-finite parameter at index {i}")
    return arr


def _cox_de_boor(x: NDArray, knots: NDArray, p: int, span: NDArray) -> NDArray:
    """Nonzero B-splines ``N_{span-p..span, p}(x)`` as ``(m, p + 1)`` (NURBS Book A2.2)."""
    m = x.shape[0]
    values = np.zeros((p + 1, m))
    values[0] = 1.0
    left = np.empty((p + 1, m))
    right = np.empty((p + 1, m))
    for j in range(1, p + 1):
        left[j] = x - knots[span + 1 - j]
        right[j] = knots[span + j] - x
        saved = np.zeros(m)
        for r in range(j):
            temp = values[r] / (right[r + 1] + left[j - r])
            values[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        values[j] = saved
    return values.T


def basis_weights(kind: str, t: NDArray) -> tuple[NDArray, NDArray]:
    """Blender's four weights and their ``t``-derivatives, each ``(m, 4)``, at fractions ``t``."""
    t2, t3 = t * t, t * t * t
    w = np.empty((t.shape[0], 4))
    dw = np.empty_like(w)
    if kind == "blender-linear":
        w[:, 0], w[:, 1], w[:, 2], w[:, 3] = 0.0, 1.0 - t, t, 0.0
        dw[:, 0], dw[:, 1], dw[:, 2], dw[:, 3] = 0.0, -1.0, 1.0, 0.0
    elif kind == "blender-bspline":
        w[:, 0] = -t3 / 6.0 + t2 / 2.0 - t / 2.0 + 1.0 / 6.0
        w[:, 1] = t3 / 2.0 - t2 + 2.0 / 3.0
        w[:, 2] = -t3 / 2.0 + t2 / 2.0 + t / 2.0 + 1.0 / 6.0
        w[:, 3] = t3 / 6.0
        dw[:, 0] = -t2 / 2.0 + t - 0.5
        dw[:, 1] = 1.5 * t2 - 2.0 * t
        dw[:, 2] = -1.5 * t2 + t + 0.5
        dw[:, 3] = t2 / 2.0
    else:
        c = BLENDER_TENSION[kind]
        w[:, 0] = -c * t3 + 2.0 * c * t2 - c * t
        w[:, 1] = (2.0 - c) * t3 + (c - 3.0) * t2 + 1.0
        w[:, 2] = (c - 2.0) * t3 + (3.0 - 2.0 * c) * t2 + c * t
        w[:, 3] = c * t3 - c * t2
        dw[:, 0] = -3.0 * c * t2 + 4.0 * c * t - c
        dw[:, 1] = 3.0 * (2.0 - c) * t2 + 2.0 * (c - 3.0) * t
        dw[:, 2] = 3.0 * (c - 2.0) * t2 + 2.0 * (3.0 - 2.0 * c) * t + c
        dw[:, 3] = 3.0 * c * t2 - 2.0 * c * t
    return w, dw


@dataclass(frozen=True)
class AxisBasis:
    """The basis of one lattice axis.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    n : int
        Control points on the axis (>= 2; Blender kinds accept 1).
    degree : int, optional
        Only for ``"bspline"``: ``1 <= degree <= n - 1`` (default ``min(3, n - 1)``).

    Raises
    ------
    InputError
        Unknown kind, too few points, a degree out of range or given for a basis without one.
    """

    kind: str
    n: int
    degree: int | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InputError(f"unknown lattice basis {self.kind!r}; choose one of {list(KINDS)}")
        n = self.n
        if isinstance(n, bool) or not float(n).is_integer():
            raise InputError(f"`n` must be an integer number of control points, got {n!r}")
        n = int(n)
        object.__setattr__(self, "n", n)
        low = 1 if self.kind.startswith("blender") else 2
        if n < low:
            raise InputError(f"a {self.kind} axis needs >= {low} control points, got {n}")
        if self.kind == "bspline":
            p = min(3, n - 1) if self.degree is None else self.degree
            if isinstance(p, bool) or not float(p).is_integer() or not 1 <= p <= n - 1:
                raise InputError(
                    f"`degree` of a B-spline axis of {n} control points must be an integer in "
                    f"1..{n - 1}, got {self.degree!r}"
                )
            object.__setattr__(self, "degree", int(p))
        elif self.degree is not None:
            natural = n - 1 if self.kind == "bernstein" else 3
            if self.degree != natural:
                raise InputError(
                    f"a {self.kind} axis of {n} points has degree {natural}; `degree`="
                    f"{self.degree!r} only applies to 'bspline'"
                )
            object.__setattr__(self, "degree", None)

    # ------------------------------------------------------------------ description
    @property
    def polynomial_degree(self) -> int:
        """Polynomial degree of the basis functions."""
        if self.kind == "bspline":
            return int(self.degree)  # type: ignore[arg-type]
        if self.kind == "bernstein":
            return self.n - 1
        return 1 if self.kind == "blender-linear" else 3

    @property
    def width(self) -> int:
        """Controls in the window of one parameter."""
        if self.kind == "bspline":
            return int(self.degree) + 1  # type: ignore[arg-type]
        if self.kind == "bernstein":
            return self.n
        return min(4, self.n)

    @property
    def reproduces_affine(self) -> bool:
        """Whether the rest map is this basis over the rest controls (affine precision)."""
        return KINDS[self.kind]["affine"]

    @property
    def extrapolates(self) -> bool:
        """Whether the basis is meaningful beyond ``[0, 1]``."""
        return KINDS[self.kind]["extrapolates"]

    @cached_property
    def knots(self) -> NDArray:
        """Clamped uniform knots ``(n + p + 1,)`` (``"bspline"``; degree ``n-1`` for Bernstein)."""
        p = self.polynomial_degree if self.kind in ("bspline", "bernstein") else 1
        interior = np.linspace(0.0, 1.0, self.n - p + 1)[1:-1]  # as pyGeo's uniformKnots
        return np.concatenate([np.zeros(p + 1), interior, np.ones(p + 1)])

    @cached_property
    def rest_parameters(self) -> NDArray:
        """Parametric positions ``(n,)`` of the controls: Greville abscissae (uniform for
        Bernstein and Blender)."""
        if self.n == 1:
            return np.zeros(1)
        if self.kind != "bspline":
            return np.arange(self.n) / (self.n - 1)
        p = int(self.degree)  # type: ignore[arg-type]
        g = np.lib.stride_tricks.sliding_window_view(self.knots[1:-1], p).mean(axis=1)
        g[0], g[-1] = 0.0, 1.0
        return g

    def rest(self) -> AxisBasis:
        """The basis of the rest map: itself, or piecewise linear for a Blender axis."""
        if self.reproduces_affine:
            return self
        if self.n == 1:
            return self
        return AxisBasis("bspline", self.n, degree=1)

    def describe(self) -> dict:
        """JSON-able description (kind, n and, for B-splines, the degree)."""
        out = {"kind": self.kind, "n": self.n}
        if self.kind == "bspline":
            out["degree"] = self.degree
        return out

    # ------------------------------------------------------------------ evaluation
    def evaluate(
        self, u: ArrayLike, *, derivative: bool = False, clip: bool = True
    ) -> tuple[NDArray, ...]:
        """Window weights at parameters ``u``.

        Parameters
        ----------
        u : (m,) array_like
            Parameters.  Outside ``[0, 1]`` they are clipped (``clip=True``) or the end
            polynomial pieces are extended (``clip=False``; Blender kinds extrapolate their way).
        derivative : bool
            Also return ``d values / du``.

        Returns
        -------
        values : (m, width) ndarray
        first : (m,) int64 ndarray
        dvalues : (m, width) ndarray, only with ``derivative=True``
        """
        x = _parameters(u)
        if clip:
            x = np.clip(x, 0.0, 1.0)
        if self.kind in ("bspline", "bernstein"):
            out = self._bspline(x, derivative)
        else:
            out = self._blender(x, derivative)
        return out if derivative else out[:2]

    def _bspline(self, x: NDArray, derivative: bool) -> tuple[NDArray, NDArray, NDArray | None]:
        n, p, knots = self.n, self.polynomial_degree, self.knots
        if self.kind == "bernstein":
            return self._bernstein(x, derivative)
        span = np.searchsorted(knots, x, side="right") - 1
        np.clip(span, p, n - 1, out=span)
        values = _cox_de_boor(x, knots, p, span)
        dvalues = None
        if derivative:
            low = _cox_de_boor(x, knots, p - 1, span)  # N_{span-p+1..span, p-1}
            dvalues = np.zeros_like(values)
            for r in range(p + 1):
                i = span - p + r
                if r >= 1:
                    den = knots[i + p] - knots[i]
                    dvalues[:, r] += np.divide(
                        p * low[:, r - 1], den, where=den > 0, out=np.zeros_like(den)
                    )
                if r <= p - 1:
                    den = knots[i + p + 1] - knots[i + 1]
                    dvalues[:, r] -= np.divide(
                        p * low[:, r], den, where=den > 0, out=np.zeros_like(den)
                    )
        return values, (span - p).astype(np.int64), dvalues

    def _bernstein(self, x: NDArray, derivative: bool) -> tuple[NDArray, NDArray, NDArray | None]:
        p = self.n - 1
        a, b = x[:, None], 1.0 - x[:, None]
        i = np.arange(p + 1)
        coef = np.array([comb(p, k) for k in i], dtype=np.float64)
        values = coef * a**i * b ** (p - i)
        dvalues = None
        if derivative:
            j = np.arange(p)
            low = np.array([comb(p - 1, k) for k in j], dtype=np.float64) * a**j * b ** (p - 1 - j)
            dvalues = np.zeros_like(values)
            dvalues[:, 1:] += p * low
            dvalues[:, :-1] -= p * low
        return values, np.zeros(x.shape[0], dtype=np.int64), dvalues

    def _blender(self, x: NDArray, derivative: bool) -> tuple[NDArray, NDArray, NDArray | None]:
        n, m = self.n, x.shape[0]
        if n == 1:
            return np.ones((m, 1)), np.zeros(m, dtype=np.int64), np.zeros((m, 1))
        # beyond s < -1 (or s >= n) every index clamps to the boundary: clipping s is exact
        s = x * (n - 1)
        outside = (s < -2.0) | (s > float(n))
        s = np.clip(s, -2.0, float(n))
        f = np.floor(s)
        w, dw = basis_weights(self.kind, s - f)
        dw *= n - 1
        dw[outside] = 0.0
        f = f.astype(np.int64)
        width = min(4, n)
        first = np.clip(f - 1, 0, n - width)
        slots = np.clip(f[:, None] + np.arange(-1, 3)[None, :], 0, n - 1) - first[:, None]
        slots += (np.arange(m) * width)[:, None]
        values = np.bincount(slots.ravel(), w.ravel(), minlength=m * width).reshape(m, width)
        dvalues = None
        if derivative:
            dvalues = np.bincount(slots.ravel(), dw.ravel(), minlength=m * width)
            dvalues = dvalues.reshape(m, width)
        return values, first, dvalues


def axis_bases(
    shape: Sequence[int],
    basis: str | Sequence[str] = "bspline",
    degree: int | Sequence[int | None] | None = None,
) -> tuple[AxisBasis, ...]:
    """Per-axis bases of a lattice of ``shape``.

    Parameters
    ----------
    shape : sequence of d int
        Control points per axis.
    basis : str or sequence of d str
        A kind of :data:`KINDS` for every axis, or one per axis.
    degree : int or None or sequence of d (int or None)
        B-spline degree per axis (``None``: ``min(3, n - 1)``).

    Returns
    -------
    tuple of d AxisBasis
    """
    d = len(shape)
    kinds = [basis] * d if isinstance(basis, str) else list(basis)
    if len(kinds) != d:
        raise InputError(f"`basis` must name one kind or {d} (one per axis), got {basis!r}")
    if degree is None or np.isscalar(degree):
        degrees = [degree] * d
    else:
        degrees = list(degree)  # type: ignore[arg-type]
    if len(degrees) != d:
        raise InputError(f"`degree` must be one value or {d} (one per axis), got {degree!r}")
    out = []
    for a, (kind, n, p) in enumerate(zip(kinds, shape, degrees)):
        if kind != "bspline" and np.isscalar(degree) and degree is not None:
            p = None  # a shared degree applies to the B-spline axes only
        try:
            out.append(AxisBasis(kind, n, p))
        except InputError as exc:
            raise InputError(f"lattice axis {a}: {exc}") from None
    return tuple(out)

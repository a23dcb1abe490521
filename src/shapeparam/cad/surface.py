r"""B-spline curves and surfaces on plain numpy arrays: evaluation and least-squares fitting.

A (possibly rational) tensor-product B-spline surface of degrees :math:`(p, q)` is

.. math::

    S(u, v) = \frac{\sum_{i,j} N_{i,p}(u) N_{j,q}(v) w_{ij} P_{ij}}
                   {\sum_{i,j} N_{i,p}(u) N_{j,q}(v) w_{ij}},

with clamped knot vectors given in full (every knot repeated by its multiplicity).  The basis
matrices come from :meth:`scipy.interpolate.BSpline.design_matrix`, so the map from poles to
points is a sparse matrix, as everywhere else in shapeparam.  This module knows nothing of
OpenCASCADE: :mod:`shapeparam.cad.model` converts to and from it.

Fitting (:func:`fit_curve`, :func:`fit_surface`) is linear least squares in the poles of a
*non-rational* spline with given knots, optionally with some poles fixed (a shared edge fitted
first fixes the boundary row of both faces that meet there, so they stay watertight).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import BSpline

from ..errors import InputError

__all__ = [
    "BSplineCurve",
    "BSplineSurface",
    "basis_matrix",
    "elevated_knots",
    "fit_curve",
    "fit_surface",
    "refine_knots",
]


def basis_matrix(knots: NDArray, degree: int, x: ArrayLike) -> sps.csr_array:
    """The B-spline basis ``N_{i,p}(x_k)`` as a sparse ``(len(x), n_poles)`` matrix.

    Parameters
    ----------
    knots : (n_poles + degree + 1,) float
        Full, clamped, non-decreasing knot vector.
    degree : int
    x : (m,) float
        Parameters, clipped into the knot range.

    Returns
    -------
    scipy.sparse.csr_array
    """
    t = np.asarray(knots, dtype=np.float64)
    xx = np.clip(np.asarray(x, dtype=np.float64).ravel(), t[degree], t[-degree - 1])
    if xx.size == 0:
        return sps.csr_array((0, len(t) - degree - 1))
    return sps.csr_array(BSpline.design_matrix(xx, t, degree))


@dataclass(frozen=True, eq=False)
class BSplineCurve:
    """A B-spline curve in 3D.

    Attributes
    ----------
    poles : (n, 3) float
    knots : (n + degree + 1,) float
        Full clamped knot vector.
    degree : int
    weights : (n,) float or None
        ``None`` for a non-rational curve.
    """

    poles: NDArray
    knots: NDArray
    degree: int
    weights: NDArray | None = None

    def evaluate(self, t: ArrayLike) -> NDArray:
        """Points ``(m, 3)`` at parameters ``t``."""
        B = basis_matrix(self.knots, self.degree, t)
        if self.weights is None:
            return B @ self.poles
        w = B @ self.weights
        return (B @ (self.poles * self.weights[:, None])) / w[:, None]

    @property
    def bounds(self) -> tuple[float, float]:
        """The parameter range ``(first, last)``."""
        return float(self.knots[self.degree]), float(self.knots[-self.degree - 1])


@dataclass(frozen=True, eq=False)
class BSplineSurface:
    """A tensor-product B-spline surface in 3D.

    Attributes
    ----------
    poles : (nu, nv, 3) float
    knots_u : (nu + degree_u + 1,) float
    knots_v : (nv + degree_v + 1,) float
    degree_u, degree_v : int
    weights : (nu, nv) float or None
        ``None`` for a non-rational surface.
    """

    poles: NDArray
    knots_u: NDArray
    knots_v: NDArray
    degree_u: int
    degree_v: int
    weights: NDArray | None = field(default=None)

    def __post_init__(self) -> None:
        nu, nv = self.poles.shape[:2]
        if self.poles.ndim != 3 or self.poles.shape[2] != 3:
            raise InputError(f"`poles` must have shape (nu, nv, 3), got {self.poles.shape}")
        if (
            len(self.knots_u) != nu + self.degree_u + 1
            or len(self.knots_v) != nv + self.degree_v + 1
        ):
            raise InputError(
                f"knot vectors of length {len(self.knots_u)}, {len(self.knots_v)} do not fit "
                f"{nu}x{nv} poles of degrees {self.degree_u}, {self.degree_v}"
            )

    @property
    def shape(self) -> tuple[int, int]:
        """Number of poles ``(nu, nv)``."""
        return self.poles.shape[0], self.poles.shape[1]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(u0, u1, v0, v1)``, the parameter ranges."""
        pu, pv = self.degree_u, self.degree_v
        return (
            float(self.knots_u[pu]),
            float(self.knots_u[-pu - 1]),
            float(self.knots_v[pv]),
            float(self.knots_v[-pv - 1]),
        )

    def evaluate(self, u: ArrayLike, v: ArrayLike) -> NDArray:
        """Points ``(m, 3)`` at the parameter pairs ``(u[k], v[k])``."""
        Bu = basis_matrix(self.knots_u, self.degree_u, u)
        Bv = basis_matrix(self.knots_v, self.degree_v, v)
        nu, nv = self.shape
        if self.weights is None:
            H = self._homogeneous_free()
        else:
            H = np.concatenate(
                [self.poles * self.weights[..., None], self.weights[..., None]], axis=2
            )
        c = H.shape[2]
        # rows of (Bu H) at each sample, then the Bv row of the same sample: (m, nv, c)
        BuH = (Bu @ H.reshape(nu, nv * c)).reshape(-1, nv, c)
        out = np.einsum("kjc,kj->kc", BuH, Bv.toarray())
        return out if self.weights is None else out[:, :3] / out[:, 3:]

    def evaluate_grid(self, u: ArrayLike, v: ArrayLike) -> NDArray:
        """Points ``(len(u), len(v), 3)`` on the tensor grid of ``u`` and ``v``."""
        Bu = basis_matrix(self.knots_u, self.degree_u, u)
        Bv = basis_matrix(self.knots_v, self.degree_v, v)
        nu, nv = self.shape
        if self.weights is None:
            H = self._homogeneous_free()
        else:
            H = np.concatenate(
                [self.poles * self.weights[..., None], self.weights[..., None]], axis=2
            )
        c = H.shape[2]
        BuH = (Bu @ H.reshape(nu, nv * c)).reshape(-1, nv, c)  # (a, nv, c)
        G = np.stack([(Bv @ BuH[:, :, k].T).T for k in range(c)], axis=2)  # (a, b, c)
        return G if self.weights is None else G[..., :3] / G[..., 3:]

    def _homogeneous_free(self) -> NDArray:
        return self.poles

    def with_poles(self, poles: ArrayLike) -> BSplineSurface:
        """The same surface (knots, degrees, weights) with other poles."""
        P = np.asarray(poles, dtype=np.float64).reshape(self.poles.shape)
        return BSplineSurface(
            P, self.knots_u, self.knots_v, self.degree_u, self.degree_v, self.weights
        )


def _breaks(knots: NDArray, degree: int) -> tuple[NDArray, NDArray]:
    """Distinct knots and their multiplicities."""
    vals, mult = np.unique(np.round(np.asarray(knots, dtype=np.float64), 14), return_counts=True)
    return vals, mult


def elevated_knots(knots: ArrayLike, degree: int, new_degree: int) -> NDArray:
    """The knot vector of a spline raised from ``degree`` to ``new_degree``.

    Interior multiplicities grow by ``new_degree - degree`` (degree elevation keeps the
    continuity order), end knots get ``new_degree + 1``.
    """
    if new_degree < degree:
        raise InputError(f"cannot lower the degree from {degree} to {new_degree}")
    vals, mult = _breaks(np.asarray(knots), degree)
    out = [vals[0]] * (new_degree + 1)
    for k, m in zip(vals[1:-1], mult[1:-1]):
        out += [k] * int(min(new_degree, m + new_degree - degree))
    out += [vals[-1]] * (new_degree + 1)
    return np.array(out, dtype=np.float64)


def refine_knots(knots: ArrayLike, degree: int, spans: ArrayLike) -> NDArray:
    """Insert one knot at the middle of each of the given non-empty knot spans.

    Parameters
    ----------
    knots : full knot vector
    degree : int
    spans : (k,) int
        Indices into the distinct-knot intervals (0 is the first interval).

    Returns
    -------
    ndarray
        The refined full knot vector.
    """
    t = np.asarray(knots, dtype=np.float64)
    vals, _ = _breaks(t, degree)
    mids = [(vals[s] + vals[s + 1]) / 2 for s in sorted(set(int(s) for s in spans))]
    return np.sort(np.concatenate([t, mids]))


def fit_curve(t: ArrayLike, points: ArrayLike, knots: ArrayLike, degree: int) -> BSplineCurve:
    """Least-squares non-rational B-spline curve through ``points`` at parameters ``t``.

    Parameters
    ----------
    t : (m,) float
    points : (m, 3) float
    knots : full clamped knot vector; degree : int

    Returns
    -------
    BSplineCurve
        Its end poles interpolate the first and last point exactly.
    """
    X = np.asarray(points, dtype=np.float64)
    kn = np.asarray(knots, dtype=np.float64)
    B = basis_matrix(kn, degree, t).toarray()
    n = B.shape[1]
    P = np.empty((n, X.shape[1]))
    P[0], P[-1] = X[0], X[-1]  # clamped ends: the first/last basis function is 1 there
    rhs = X - np.outer(B[:, 0], P[0]) - np.outer(B[:, -1], P[-1])
    if n > 2:
        P[1:-1] = np.linalg.lstsq(B[:, 1:-1], rhs, rcond=None)[0]
    return BSplineCurve(P, kn, degree)


def fit_surface(
    u: ArrayLike,
    v: ArrayLike,
    points: ArrayLike,
    knots_u: ArrayLike,
    knots_v: ArrayLike,
    degree_u: int,
    degree_v: int,
    *,
    fixed: dict[tuple[str, int], NDArray] | None = None,
) -> BSplineSurface:
    """Least-squares non-rational B-spline surface through a grid of points.

    Parameters
    ----------
    u : (mu,) float; v : (mv,) float
        The sample grid's parameters.
    points : (mu, mv, 3) float
        The points to fit.
    knots_u, knots_v : full clamped knot vectors; degree_u, degree_v : int
    fixed : dict, optional
        Pole rows held fixed: ``{("u", 0): (nv, 3)}`` fixes the row of poles ``P[0, :]`` (the
        boundary ``u = u0``), ``("u", -1)`` the last row, ``("v", 0)``/``("v", -1)`` the columns.
        Where a row and a column cross, both must agree on the corner pole.

    Returns
    -------
    BSplineSurface
    """
    X = np.asarray(points, dtype=np.float64)
    Bu = basis_matrix(np.asarray(knots_u), degree_u, u).toarray()
    Bv = basis_matrix(np.asarray(knots_v), degree_v, v).toarray()
    nu, nv = Bu.shape[1], Bv.shape[1]
    known = np.zeros((nu, nv), dtype=bool)
    P = np.zeros((nu, nv, 3))
    for (axis, idx), row in (fixed or {}).items():
        row = np.asarray(row, dtype=np.float64)
        if axis == "u":
            P[idx, :, :] = row
            known[idx, :] = True
        elif axis == "v":
            P[:, idx, :] = row
            known[:, idx] = True
        else:
            raise InputError(f"fixed pole rows are keyed ('u'|'v', 0|-1), got {(axis, idx)!r}")
    A = np.kron(Bu, Bv)  # (mu*mv, nu*nv), C order matches P.reshape(-1, 3)
    rhs = X.reshape(-1, 3) - A[:, known.ravel()] @ P.reshape(-1, 3)[known.ravel()]
    free = ~known.ravel()
    if free.any():
        sol = np.linalg.lstsq(A[:, free], rhs, rcond=None)[0]
        flat = P.reshape(-1, 3)
        flat[free] = sol
        P = flat.reshape(nu, nv, 3)
    return BSplineSurface(
        P,
        np.asarray(knots_u, dtype=np.float64),
        np.asarray(knots_v, dtype=np.float64),
        degree_u,
        degree_v,
    )

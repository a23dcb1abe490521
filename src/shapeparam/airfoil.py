r"""Built-in airfoils: NACA 4-digit sections as closed 2D polylines.

The standard NACA 4-digit thickness distribution (unit chord) is

.. math::  y_t = 5t\,(0.2969\sqrt{x} - 0.1260x - 0.3516x^2 + 0.2843x^3 - a_4 x^4),

with ``a_4 = 0.1015`` (finite trailing-edge thickness, the classical definition) or ``0.1036``
(closed trailing edge).  Camber ``m``, position ``p``: the classical mean line.  Points are
cosine-spaced and ordered like a Selig file: upper trailing edge → leading edge → lower trailing
edge.  The leading edge (0, 0) is a vertex.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .errors import InputError
from .geometry import Geometry

__all__ = ["naca4", "naca4_surface", "station"]


def naca4_surface(code: str, x: NDArray, *, closed_te: bool = False) -> tuple[NDArray, NDArray]:
    """Upper and lower surface points of a NACA 4-digit airfoil at chord stations ``x``.

    Parameters
    ----------
    code : str
        Four digits, e.g. ``"0012"`` or ``"2412"``.
    x : (k,) array_like
        Chord stations in [0, 1].
    closed_te : bool
        Use the closed-trailing-edge coefficient 0.1036.

    Returns
    -------
    upper, lower : (k, 2) ndarray
    """
    code = str(code)
    if len(code) != 4 or not code.isdigit():
        raise InputError(f"`code` must be four digits like '0012', got {code!r}")
    m = int(code[0]) / 100.0
    p = int(code[1]) / 10.0
    t = int(code[2:]) / 100.0
    if t <= 0:
        raise InputError(f"NACA {code}: thickness must be positive")
    if (m > 0) != (p > 0):
        raise InputError(f"NACA {code}: camber and its position must both be zero or both set")
    x = np.asarray(x, dtype=np.float64)
    a4 = 0.1036 if closed_te else 0.1015
    yt = 5 * t * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - a4 * x**4)
    if m == 0:
        yc = np.zeros_like(x)
        dyc = np.zeros_like(x)
    else:
        fore = x < p
        yc = np.where(
            fore, m / p**2 * (2 * p * x - x**2), m / (1 - p) ** 2 * (1 - 2 * p + 2 * p * x - x**2)
        )
        dyc = np.where(fore, 2 * m / p**2 * (p - x), 2 * m / (1 - p) ** 2 * (p - x))
    th = np.arctan(dyc)
    upper = np.stack([x - yt * np.sin(th), yc + yt * np.cos(th)], axis=1)
    lower = np.stack([x + yt * np.sin(th), yc - yt * np.cos(th)], axis=1)
    return upper, lower


def naca4(code: str = "0012", n: int = 201, *, closed_te: bool = False) -> Geometry:
    """A NACA 4-digit airfoil of unit chord as a closed polyline of ``n`` vertices.

    Parameters
    ----------
    code : str
        Four digits, e.g. ``"0012"``.
    n : int
        Number of vertices, >= 7.  The upper side gets ``(n + 1) // 2`` of them (trailing edge
        to leading edge inclusive), the lower side the rest.
    closed_te : bool
        Closed trailing edge (the first and last vertex then coincide at (1, 0)).

    Returns
    -------
    Geometry
        2D, ``closed=True``, Selig order; ``sections["upper"]``/``["lower"]`` hold each side's
        vertex indices from leading to trailing edge, ``metadata["leading_edge"]`` the index of
        (0, 0).

    Examples
    --------
    >>> foil = naca4("0012", n=101)
    >>> foil.points[foil.metadata["leading_edge"]].tolist()
    [0.0, 0.0]
    """
    n = int(n)
    if n < 7:
        raise InputError(f"`n` must be at least 7, got {n}")
    n_up = (n + 1) // 2  # TE..LE inclusive
    n_lo = n - n_up  # after the LE, up to the TE inclusive
    beta_u = np.linspace(0.0, np.pi, n_up)
    xu = 0.5 * (1 - np.cos(beta_u))  # LE -> TE
    beta_l = np.linspace(0.0, np.pi, n_lo + 1)[1:]
    xl = 0.5 * (1 - np.cos(beta_l))
    up, _ = naca4_surface(code, xu, closed_te=closed_te)
    _, lo = naca4_surface(code, xl, closed_te=closed_te)
    points = np.concatenate([up[::-1], lo])
    points[n_up - 1] = 0.0  # exact leading edge
    le = n_up - 1
    return Geometry(
        points,
        closed=True,
        name=f"naca{code}",
        sections={"upper": np.arange(le, -1, -1), "lower": np.arange(le, n)},
        metadata={"leading_edge": le, "chord": 1.0, "code": code},
    )


def station(geometry: Geometry, x: float) -> tuple[int, int]:
    """Upper and lower vertices nearest to chord station ``x`` of an airfoil from :func:`naca4`.

    Parameters
    ----------
    geometry : Geometry
        An airfoil with ``sections["upper"]`` and ``sections["lower"]``.
    x : float
        Chord station, e.g. 0.3.

    Returns
    -------
    (int, int)
        Vertex indices (upper, lower), e.g. for a thickness :class:`RelativePosition`.
    """
    try:
        upper = geometry.sections["upper"]
        lower = geometry.sections["lower"]
    except KeyError:
        raise InputError("station() needs an airfoil with 'upper' and 'lower' sections") from None
    pts = geometry.points
    iu = int(upper[np.argmin(np.abs(pts[upper, 0] - x))])
    il = int(lower[np.argmin(np.abs(pts[lower, 0] - x))])
    return iu, il

"""A CAD wing made in code: a loft of NACA 4-digit sections (no downloaded file needed).

:func:`naca_loft_wing` builds the sections as B-spline curves (upper and lower side, closed
trailing edge), places them along the span ``+y`` with optional taper, sweep and twist, and
lofts them with OpenCASCADE's ``BRepOffsetAPI_ThruSections``.  A ruled loft gives one face per
side and span segment: ten segments make the twenty-face wing of the CAD study
(``docs/cad.md``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ._ocp import ocp, to_array1
from .model import CadModel

__all__ = ["naca_loft_wing", "naca_section"]


def naca_section(code: str = "0012", n: int = 41) -> tuple[NDArray, NDArray]:
    """Upper and lower sides of a NACA 4-digit section with a closed trailing edge.

    Parameters
    ----------
    code : str
        Four digits (``"0012"``, ``"2412"``).
    n : int
        Points per side (cosine spacing).

    Returns
    -------
    upper, lower : (n, 2) float
        ``upper`` from the trailing edge to the leading edge, ``lower`` from the leading edge to
        the trailing edge; chord 1 along ``x``.
    """
    if len(code) != 4 or not code.isdigit():
        raise InputError(f"`code` must be four digits, got {code!r}")
    if n < 5:
        raise InputError(f"`n` must be at least 5, got {n}")
    m, p, t = int(code[0]) / 100, int(code[1]) / 10, int(code[2:]) / 100
    x = 0.5 * (1 - np.cos(np.linspace(0, np.pi, n)))
    yt = 5 * t * (0.2969 * np.sqrt(x) - 0.126 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)
    yt[-1] = 0.0
    if m > 0 and p > 0:
        yc = np.where(
            x < p, m / p**2 * (2 * p * x - x**2), m / (1 - p) ** 2 * (1 - 2 * p + 2 * p * x - x**2)
        )
        dy = np.where(x < p, 2 * m / p**2 * (p - x), 2 * m / (1 - p) ** 2 * (p - x))
    else:
        yc = np.zeros_like(x)
        dy = np.zeros_like(x)
    th = np.arctan(dy)
    up = np.c_[x - yt * np.sin(th), yc + yt * np.cos(th)]
    lo = np.c_[x + yt * np.sin(th), yc - yt * np.cos(th)]
    return up[::-1].copy(), lo


def naca_loft_wing(
    code: str = "0012",
    *,
    n_sections: int = 11,
    semispan: float = 4.0,
    chord: float = 1.0,
    taper: float = 1.0,
    sweep: float = 0.0,
    twist_tip: float = 0.0,
    n_points: int = 41,
    ruled: bool = True,
) -> CadModel:
    """A wing lofted through NACA sections, as a :class:`CadModel`.

    Parameters
    ----------
    code : str
        NACA 4-digit section.
    n_sections : int
        Sections from root (``y = 0``) to tip (``y = semispan``), evenly spaced.
    semispan, chord : float
        Span and root chord.
    taper : float
        Tip chord over root chord.
    sweep : float
        Quarter-chord sweep in degrees.
    twist_tip : float
        Tip twist in degrees (nose up positive), linear along the span, about the quarter chord.
    n_points : int
        Points per section side from which the section curves are interpolated.
    ruled : bool
        Ruled loft (one face per side and segment: ``2 (n_sections - 1)`` faces) or a smooth
        one (two faces).

    Returns
    -------
    CadModel
    """
    if n_sections < 2:
        raise InputError(f"`n_sections` must be at least 2, got {n_sections}")
    if not (semispan > 0 and chord > 0 and taper > 0):
        raise InputError("`semispan`, `chord` and `taper` must be positive")
    o = ocp()
    upper, lower = naca_section(code, n_points)
    loft = o.BRepOffsetAPI_ThruSections(False, bool(ruled), 1e-7)
    for k in range(n_sections):
        eta = k / (n_sections - 1)
        y = eta * semispan
        c = chord * (1 + (taper - 1) * eta)
        tw = np.radians(twist_tip * eta)
        x_qc = 0.25 * chord + y * np.tan(np.radians(sweep))
        wire = o.BRepBuilderAPI_MakeWire()
        for side in (upper, lower):
            xs = (side[:, 0] - 0.25) * c
            zs = side[:, 1] * c
            # twist nose-up about the quarter chord: the leading edge goes up
            x = x_qc + xs * np.cos(tw) + zs * np.sin(tw)
            z = -xs * np.sin(tw) + zs * np.cos(tw)
            pts = np.c_[x, np.full_like(x, y), z]
            curve = o.GeomAPI_PointsToBSpline(
                to_array1(pts, kind="pnt"), 3, 3, o.GeomAbs_C2, 1e-9
            ).Curve()
            wire.Add(o.BRepBuilderAPI_MakeEdge(curve).Edge())
        loft.AddWire(wire.Wire())
    loft.Build()
    if not loft.IsDone():
        raise InputError("OpenCASCADE could not loft the wing sections")
    return CadModel.from_shape(loft.Shape())

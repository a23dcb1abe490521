r"""Airfoil preservation metrics (paper Fig. 11).

How well does a deformed wing keep its airfoil sections?  For a section loop with rest vertices
``P`` ``(k, 3)`` and deformed vertices ``Q`` ``(k, 3)`` the deviation is measured against a rigidly
transformed (and uniformly scaled) copy of the original, in percent of the transformed chord:

* a **constrained** section (a :class:`~shapeparam.wing.section_group.SectionGroup`) is compared
  with the transform the group prescribes, ``X(q) = c + t + s R (P − c)``: the pinned vertices
  match to rounding, the others show how well the section is preserved *between* them;
* an **unconstrained** section has no prescribed transform and is compared with the best-fit
  similarity transform (least squares, Umeyama 1991) of ``P`` onto ``Q`` — the part of the
  deformation that is not a rigid motion plus scale, i.e. the distortion of the airfoil shape.

Both report the maximum and the RMS over the loop's vertices.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry
from .section_group import SectionGroup
from .sections import Section, station_section

__all__ = [
    "Preservation",
    "constrained_preservation",
    "midway_section",
    "profile",
    "similarity_fit",
    "unconstrained_preservation",
]


@dataclass(frozen=True)
class Preservation:
    """Deviation of one deformed section from a rigidly transformed original.

    Attributes
    ----------
    section : str
    constrained : bool
    chord : float
        Chord of the reference (transformed) section.
    max_pct, rms_pct : float
        Max and RMS vertex deviation over the loop, % of ``chord``.
    pinned_max_pct : float or None
        Max deviation at the pinned vertices (constrained sections only), % of ``chord``.
    n_vertices, n_pinned : int
    """

    section: str
    constrained: bool
    chord: float
    max_pct: float
    rms_pct: float
    pinned_max_pct: float | None
    n_vertices: int
    n_pinned: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict."""
        return asdict(self)


def similarity_fit(P: ArrayLike, Q: ArrayLike) -> tuple[float, NDArray, NDArray]:
    """Best similarity transform ``Q ≈ s R P + t`` in least squares (Umeyama 1991).

    Parameters
    ----------
    P, Q : (k, 3) array_like
        Corresponding points.

    Returns
    -------
    s : float
    R : (3, 3) ndarray
        Proper rotation.
    t : (3,) ndarray
    """
    P = np.asarray(P, dtype=np.float64)
    Q = np.asarray(Q, dtype=np.float64)
    if P.shape != Q.shape or P.ndim != 2 or P.shape[0] < 3:
        raise InputError(
            f"similarity_fit needs two (k, d) arrays, k >= 3; got {P.shape}, {Q.shape}"
        )
    mp, mq = P.mean(axis=0), Q.mean(axis=0)
    A, B = P - mp, Q - mq
    U, S, Vt = np.linalg.svd(B.T @ A / P.shape[0])
    E = np.eye(P.shape[1])
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        E[-1, -1] = -1.0
    R = U @ E @ Vt
    var = float((A**2).sum() / P.shape[0])
    s = float(np.trace(np.diag(S) @ E) / var) if var > 0 else 1.0
    t = mq - s * R @ mp
    return s, R, t


def _stats(dev: NDArray, chord: float) -> tuple[float, float]:
    return 100.0 * float(dev.max()) / chord, 100.0 * float(np.sqrt(np.mean(dev**2))) / chord


def constrained_preservation(
    group: SectionGroup,
    x: ArrayLike,
    rest: NDArray,
    deformed: NDArray,
    section: Section | None = None,
) -> Preservation:
    """Deviation of a constrained section from the transform its group prescribes.

    Parameters
    ----------
    group : SectionGroup
    x : (7,) array_like
        The group's parameters.
    rest, deformed : (n, 3) ndarray
        Baseline and deformed surfaces.
    section : Section, optional
        The full loop (default ``group.section``).
    """
    sec = section or group.section
    if sec is None:
        raise InputError(f"section group {group.name!r} has no section loop; pass `section`")
    x = np.asarray(x, dtype=np.float64)
    ref = group.apply(x, rest[sec.loop])
    dev = np.linalg.norm(deformed[sec.loop] - ref, axis=1)
    chord = float(np.linalg.norm(ref[sec.trailing_edge] - ref[sec.leading_edge]))
    mx, rms = _stats(dev, chord)
    pinned = np.linalg.norm(deformed[group.vertices] - group.positions(x), axis=1)
    return Preservation(
        sec.name,
        True,
        chord,
        mx,
        rms,
        100.0 * float(pinned.max()) / chord,
        int(sec.loop.size),
        int(group.vertices.size),
    )


def unconstrained_preservation(section: Section, rest: NDArray, deformed: NDArray) -> Preservation:
    """Deviation of a section from the best-fit similarity transform of its original."""
    P, Q = rest[section.loop], deformed[section.loop]
    s, R, t = similarity_fit(P, Q)
    ref = s * P @ R.T + t
    dev = np.linalg.norm(Q - ref, axis=1)
    chord = float(np.linalg.norm(ref[section.trailing_edge] - ref[section.leading_edge]))
    mx, rms = _stats(dev, chord)
    return Preservation(section.name, False, chord, mx, rms, None, int(section.loop.size), 0)


def midway_section(geometry: Geometry, a: Section, b: Section) -> Section:
    """The station loop midway (in span) between two sections of a baseline wing."""
    pts = geometry.points
    ya, yb = pts[a.le_vertex, 1], pts[b.le_vertex, 1]
    return station_section(geometry, 0.5 * (ya + yb))


def profile(
    section: Section,
    rest: NDArray,
    deformed: NDArray,
    *,
    group: SectionGroup | None = None,
    x: ArrayLike | None = None,
) -> dict[str, Any]:
    """A section's original and deformed shapes in its own chord frame (for Fig. 11 plots).

    The deformed loop is mapped back by the inverse of the group's transform (constrained
    section: pass ``group`` and its parameters ``x``) or of the best-fit similarity
    (unconstrained), and both loops are expressed in the rest section's chord frame, unit chord.

    Returns
    -------
    dict
        ``reference`` ``(k, 2)``, ``deformed`` ``(k, 2)``, ``deviation`` ``(k,)`` in % chord,
        ``pinned`` ``(k,)`` bool.
    """
    P, Q = rest[section.loop], deformed[section.loop]
    if group is not None:
        xv = np.asarray(x, dtype=np.float64)
        ref = group.apply(xv, P)
        back = group.inverse(xv, Q)
        pinned = np.isin(section.loop, group.vertices)
    else:
        s, R, t = similarity_fit(P, Q)
        ref = s * P @ R.T + t
        back = ((Q - t) @ R) / s
        pinned = np.zeros(section.loop.size, dtype=bool)
    chord_ref = float(np.linalg.norm(ref[section.trailing_edge] - ref[section.leading_edge]))
    dev = 100.0 * np.linalg.norm(Q - ref, axis=1) / chord_ref
    le, te = P[section.leading_edge], P[section.trailing_edge]
    c0 = float(np.linalg.norm(te - le))
    e1 = (te - le) / c0
    _, _, Vt = np.linalg.svd(P - P.mean(axis=0))
    e3 = np.cross(Vt[-1], e1)
    e3 /= np.linalg.norm(e3)
    if e3[np.argmax(np.abs(e3))] < 0:
        e3 = -e3
    frame = np.stack([e1, e3], axis=1) / c0
    return {
        "reference": (P - le) @ frame,
        "deformed": (back - le) @ frame,
        "deviation": dev,
        "pinned": pinned,
    }

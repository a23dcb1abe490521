r"""How far a wing section moved: translation, twist, rotation, chord change and distortion.

After a solve in which some sections are targeted and others are free, the free ones may move a
lot (a pinned height and a straight edge can twist a mid-span section by 20°).
:func:`section_motion` measures the motion of one section loop between the baseline ``P`` and the
deformed surface ``Q``:

* **translation** — of the loop's vertex centroid, also in units of the baseline chord;
* **twist** — the signed angle, about the span axis ``n``, from the baseline chord line (leading
  edge → trailing edge) to the deformed one projected on the plane normal to ``n``; right-handed
  about ``n``, so for a wing along ``+y`` with ``x`` downstream and ``z`` up a positive twist is
  nose up (as a section group's ``ry``);
* **rotation** — the angle of the best-fit rotation of the loop (Umeyama similarity fit), twist,
  roll and yaw together;
* **chord ratio** — deformed over baseline chord;
* **distortion** — the largest distance of a deformed vertex from the best-fit similarity
  transform of the baseline loop, % of the chord (:func:`~shapeparam.wing.metrics.
  unconstrained_preservation`).

The span axis is the given one, or the normal of the loop's best-fit plane, oriented so that its
largest component is positive.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .metrics import similarity_fit, unconstrained_preservation
from .sections import Section

__all__ = ["SectionMotion", "section_motion", "span_axis"]


@dataclass(frozen=True)
class SectionMotion:
    """The motion of one section loop (see the module docstring).

    Attributes
    ----------
    name : str
    translation : (3,) ndarray
        Centroid displacement.
    translation_chords : float
        Its length over the baseline chord.
    twist_deg : float
        Signed twist about :attr:`axis`, degrees.
    rotation_deg : float
        Angle of the best-fit rotation, degrees (>= 0).
    chord_ratio : float
    distortion_pct : float
        Max deviation from the best-fit similarity transform, % chord.
    axis : (3,) ndarray
        The unit span axis used for the twist.
    """

    name: str
    translation: NDArray
    translation_chords: float
    twist_deg: float
    rotation_deg: float
    chord_ratio: float
    distortion_pct: float
    axis: NDArray

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict."""
        return {
            "name": self.name,
            "translation": [float(v) for v in self.translation],
            "translation_chords": self.translation_chords,
            "twist_deg": self.twist_deg,
            "rotation_deg": self.rotation_deg,
            "chord_ratio": self.chord_ratio,
            "distortion_pct": self.distortion_pct,
            "axis": [float(v) for v in self.axis],
        }


def span_axis(points: NDArray) -> NDArray:
    """Unit normal ``(3,)`` of the best-fit plane of ``points`` ``(k, 3)``, largest component > 0."""
    P = np.asarray(points, dtype=np.float64)
    _, _, Vt = np.linalg.svd(P - P.mean(axis=0))
    n = Vt[-1]
    return n if n[np.argmax(np.abs(n))] > 0 else -n


def section_motion(
    section: Section, rest: NDArray, deformed: NDArray, *, axis: ArrayLike | None = None
) -> SectionMotion:
    """Measure how a section loop moved from ``rest`` to ``deformed``.

    Parameters
    ----------
    section : Section
        The loop, with its leading and trailing edge.
    rest, deformed : (n, 3) ndarray
        Baseline and deformed surface coordinates.
    axis : (3,) array_like, optional
        Span axis for the twist (default: the normal of the baseline loop's plane).

    Returns
    -------
    SectionMotion

    Raises
    ------
    InputError
        Coordinates that are not 3D or do not match, a zero axis or a zero chord.
    """
    rest = np.asarray(rest, dtype=np.float64)
    deformed = np.asarray(deformed, dtype=np.float64)
    if rest.shape != deformed.shape or rest.ndim != 2 or rest.shape[1] != 3:
        raise InputError(
            f"section motion needs two (n, 3) arrays of the same shape, got {rest.shape} "
            f"and {deformed.shape}"
        )
    P, Q = rest[section.loop], deformed[section.loop]
    if axis is None:
        n = span_axis(P)
    else:
        n = np.asarray(axis, dtype=np.float64).ravel()
        if n.shape != (3,) or not np.linalg.norm(n) > 0:
            raise InputError(f"`axis` must be a nonzero 3-vector, got {n.tolist()}")
        n = n / np.linalg.norm(n)
    c0 = rest[section.te_vertex] - rest[section.le_vertex]
    c1 = deformed[section.te_vertex] - deformed[section.le_vertex]
    chord0 = float(np.linalg.norm(c0))
    if not chord0 > 0:
        raise InputError(f"section {section.name!r} has a zero chord")
    a = c0 - (c0 @ n) * n
    b = c1 - (c1 @ n) * n
    twist = float(np.degrees(np.arctan2(n @ np.cross(a, b), a @ b)))
    _, R, _ = similarity_fit(P, Q)
    cos = (np.trace(R) - 1.0) / 2.0
    sin = 0.5 * np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    shift = Q.mean(axis=0) - P.mean(axis=0)
    return SectionMotion(
        name=section.name,
        translation=shift,
        translation_chords=float(np.linalg.norm(shift)) / chord0,
        twist_deg=twist,
        rotation_deg=float(np.degrees(np.arctan2(sin, cos))),  # accurate near 0 and π
        chord_ratio=float(np.linalg.norm(c1)) / chord0,
        distortion_pct=unconstrained_preservation(section, rest, deformed).max_pct,
        axis=n,
    )

"""The free sections of a case and how far each moved in a solve (the deform report).

A *named section* is a loop a parameter of the case names (``plane = {...}`` or
``section = "name"``: a thickness station, a pilot point's station, a vertex list) or a loop
the geometry itself names (``geometry.sections``).  It is *targeted* when a section group pins
it (its motion is then what the user asked); the others are free, and a solve may move them a
lot — a pinned height and a straight edge can twist a mid-span section by 20°.
:func:`section_motions` measures every free named section with
:func:`shapeparam.wing.motion.section_motion`.  Only 3D geometries have sections.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ShapeParamError
from .case import Case

__all__ = ["free_sections", "section_motions"]


def free_sections(case: Case) -> list[tuple[Any, NDArray | None]]:
    """The free named sections of a case, each with its span axis (a plane's normal) or None.

    A loop found under several names is listed once, named ``"a, b"``; the order is
    the parameters' order, then the geometry's own sections.

    Returns
    -------
    list of (Section, (3,) ndarray or None)
    """
    geometry = case.model.geometry
    if geometry.dim != 3:
        return []
    from ..wing.sections import station_section
    from . import places

    pinned = [set(g.vertices.tolist()) for g in case.groups.values()]
    found: dict[frozenset[int], list[Any]] = {}
    for name, (_, table) in case.selectors.items():
        sec, axis = _selected(places, geometry, name, table)
        if sec is not None:
            _collect(found, sec, axis, name)
    for key in geometry.sections:
        try:
            sec = station_section(geometry, key)
        except ShapeParamError:
            continue
        _collect(found, sec, None, key)
    out = []
    for sec, axis, names in found.values():
        loop = set(sec.loop.tolist())
        if any(group <= loop for group in pinned):
            continue  # a section group holds it: its motion was asked for
        if len(names) > 1:
            sec = type(sec)(", ".join(names), sec.loop, sec.leading_edge, sec.trailing_edge)
        out.append((sec, axis))
    return out


def _selected(places: Any, geometry: Any, name: str, table: dict[str, Any]) -> tuple[Any, Any]:
    """The section a parameter's selectors name, or ``(None, None)``."""
    chord_axis = table.get("chord_axis", [1.0, 0.0, 0.0])
    try:
        if isinstance(table.get("plane"), dict):
            plane = table["plane"]
            origin, normal = plane["origin"], plane["normal"]
            sec = places.wing_section(
                geometry, plane=(origin, normal), chord_axis=chord_axis, name=name
            )
            n = np.asarray(normal, dtype=np.float64)
            return sec, n / np.linalg.norm(n)
        key = table.get("section")
        if isinstance(key, str) and key in geometry.sections:
            return places.wing_section(geometry, section=key, chord_axis=chord_axis), None
    except (ShapeParamError, KeyError, TypeError, ValueError):
        pass  # the loader accepted it; a selector this cannot rebuild is left out
    return None, None


def _collect(found: dict, sec: Any, axis: Any, name: str) -> None:
    key = frozenset(sec.loop.tolist())
    if key in found:
        if name not in found[key][2]:
            found[key][2].append(name)
        if found[key][1] is None:
            found[key][1] = axis
    else:
        found[key] = [sec, axis, [name]]


def section_motions(case: Case, points: NDArray) -> list[dict[str, Any]]:
    """How far each free named section moved from the baseline to ``points``.

    Parameters
    ----------
    case : Case
    points : (n, 3) ndarray
        The solved surface.

    Returns
    -------
    list of dict
        :meth:`shapeparam.wing.motion.SectionMotion.to_dict` of each free section (``name``,
        ``translation``, ``translation_chords``, ``twist_deg``, ``rotation_deg``,
        ``chord_ratio``, ``distortion_pct``, ``axis``).  Empty for a 2D geometry or one
        without named sections.
    """
    sections = free_sections(case)
    if not sections:
        return []
    from ..wing.motion import section_motion

    rest = case.model.geometry.points
    return [section_motion(sec, rest, points, axis=axis).to_dict() for sec, axis in sections]

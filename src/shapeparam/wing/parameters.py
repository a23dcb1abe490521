r"""Standard wing parameters from rigid section groups (paper §4, Fig. 8).

Span, sweep, taper ratio, twist, dihedral, chord and thickness are *derived design variables*
(:mod:`shapeparam.core.design`) on top of the section groups of a straight baseline wing: each
is a named scalar with an exact jacobian, not a callback differentiated by complex step.

For the group of section ``k`` with quarter-chord pivot at baseline span ``y_k`` and relative
span position ``η_k = (y_k − y_root) / b_0`` (``b_0`` the baseline root-to-tip span), the map is

.. math::
    y'_k &= η_k\, b, \qquad
    t_k = (y'_k \tan Λ,\; y'_k − (y_k − y_{root}),\; y'_k \tan Γ), \\
    r_{x,k} &= Γ + Γ_k, \qquad
    r_{y,k} = θ_r + (θ_t − θ_r)\, η_k + θ_k, \qquad r_{z,k} = 0, \\
    s_k &= \frac{c_r}{c_0}\,(1 + (λ − 1)\, η_k)\; c_k, \qquad
    τ_k = (τ_r + (τ_t − τ_r)\, η_k)\; τ'_k,

with span ``b``, quarter-chord sweep ``Λ``, dihedral ``Γ``, root/tip twist ``θ_r, θ_t`` (about the
quarter-chord line, nose up positive), root chord ``c_r`` (baseline ``c_0``), taper ratio ``λ`` and
root/tip thickness scales ``τ_r, τ_t``; and per-section offsets: twist ``θ_k``, dihedral ``Γ_k``
(a local roll), chord factor ``c_k`` and thickness factor ``τ'_k``.  Angles are in degrees at the
interface.  The thickness scale needs groups made with ``thickness=True``.

Straight leading and trailing edges between constrained sections (Fig. 8a) are kept with
:func:`straight_edge`, a *linear* constraint (vertices stay on the segment between the end
vertices, at their baseline fractions), so the system stays linear and its factorization cached.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..constraints.linear import LinearConstraint
from ..core.design import DesignMap
from ..core.parameter import ShapeParameter
from ..errors import InputError
from ..geometry import Geometry
from . import _jet as jet
from .section_group import SectionGroup

__all__ = [
    "SECTION_PARAMETERS",
    "WING_PARAMETERS",
    "WingParameters",
    "measure_planform",
    "straight_edge",
]


@dataclass(frozen=True)
class _Info:
    unit: str
    help: str


#: global wing parameters, in input order
WING_PARAMETERS: dict[str, _Info] = {
    "span": _Info("length", "root-to-tip span of the constrained sections"),
    "sweep": _Info("deg", "quarter-chord sweep angle"),
    "taper": _Info("-", "taper ratio: tip chord over root chord"),
    "chord": _Info("length", "root chord"),
    "twist_root": _Info("deg", "twist at the root about the quarter-chord line, nose up"),
    "twist_tip": _Info("deg", "twist at the tip (linear in between)"),
    "dihedral": _Info("deg", "dihedral angle"),
    "thickness_root": _Info("-", "thickness scale at the root (thickness groups only)"),
    "thickness_tip": _Info("-", "thickness scale at the tip (linear in between)"),
}

#: per-section offsets: input ``"<kind>@<group>"``
SECTION_PARAMETERS: dict[str, _Info] = {
    "twist": _Info("deg", "added twist of this section"),
    "dihedral": _Info("deg", "added roll of this section about x"),
    "chord": _Info("-", "chord factor of this section"),
    "thickness": _Info("-", "thickness factor of this section (thickness groups only)"),
}

_DEG = np.pi / 180.0


class WingParameters(DesignMap):
    """Named wing parameters → the parameters of every section group.

    Parameters
    ----------
    groups : sequence of SectionGroup
        Section groups of a straight wing along ``+y`` (pivots on the quarter-chord line);
        the group with the smallest span is the root, the largest the tip.
    chord : float, optional
        Baseline root chord ``c_0``; default measured from the root group's section.
    per_section : bool
        Add the per-section offsets ``"twist@<group>"`` etc.

    Examples
    --------
    >>> import numpy as np
    >>> root = SectionGroup("root", [0, 1], [[0.0, 0, 0], [1.0, 0, 0]], pivot=[0.25, 0, 0])
    >>> tip = SectionGroup("tip", [2, 3], [[0.0, 4, 0], [1.0, 4, 0]], pivot=[0.25, 4, 0])
    >>> wp = WingParameters([root, tip], chord=1.0, per_section=False)
    >>> x = np.array([wp.defaults()[n] for n in wp.inputs])
    >>> x[wp.inputs.index("taper")] = 0.5
    >>> y = dict(zip([n for n, _ in wp.outputs], wp.evaluate(x)))
    >>> float(y["tip.scale"]), float(y["root.scale"])
    (0.5, 1.0)
    """

    def __init__(
        self,
        groups: Sequence[SectionGroup],
        *,
        chord: float | None = None,
        per_section: bool = True,
    ) -> None:
        self.groups = list(groups)
        if len(self.groups) < 2:
            raise InputError("wing parameters need at least two section groups (root and tip)")
        ys = np.array([g.pivot[1] for g in self.groups])
        order = np.argsort(ys)
        self.root, self.tip = self.groups[order[0]], self.groups[order[-1]]
        self.y_root = float(ys[order[0]])
        self.span0 = float(ys[order[-1]] - ys[order[0]])
        if not self.span0 > 0:
            raise InputError("the section groups must lie at distinct span positions")
        self.eta = (ys - self.y_root) / self.span0
        self.thickness = any(g.thickness_axis is not None for g in self.groups)
        if chord is None:
            chord = _pinned_chord(self.root)
        self.chord0 = float(chord)
        if not self.chord0 > 0:
            raise InputError(f"`chord` must be positive, got {chord}")
        self.per_section = bool(per_section)
        names = [n for n in WING_PARAMETERS if self.thickness or not n.startswith("thickness")]
        if self.per_section:
            for g in self.groups:
                for kind in SECTION_PARAMETERS:
                    if kind != "thickness" or g.thickness_axis is not None:
                        names.append(f"{kind}@{g.name}")
        self._inputs = tuple(names)

    @property
    def inputs(self) -> tuple[str, ...]:
        return self._inputs

    @property
    def outputs(self) -> tuple[tuple[str, int], ...]:
        return tuple((n, 1) for g in self.groups for n in g.inputs)

    def defaults(self) -> dict[str, float]:
        """The baseline: its span and chord, no sweep, taper 1, no twist, dihedral 0."""
        base = {
            "span": self.span0,
            "sweep": 0.0,
            "taper": 1.0,
            "chord": self.chord0,
            "twist_root": 0.0,
            "twist_tip": 0.0,
            "dihedral": 0.0,
            "thickness_root": 1.0,
            "thickness_tip": 1.0,
        }
        out = {}
        for n in self._inputs:
            kind, _, _ = n.partition("@")
            out[n] = base.get(n, 1.0 if kind in ("chord", "thickness") else 0.0)
        return out

    def _rows(self, x: NDArray, *, jets: bool) -> list[object]:
        xs = [float(a) for a in x]
        v = dict(zip(self._inputs, jet.Jet.variables(xs) if jets else xs))
        zero = 0.0 * v["span"]

        def get(name: str, default: float) -> object:
            return v.get(name, zero + default)

        tan_sweep = jet.tan(v["sweep"] * _DEG)
        tan_dih = jet.tan(v["dihedral"] * _DEG)
        out: list[object] = []
        for g, eta in zip(self.groups, self.eta):
            y_new = eta * v["span"]
            twist = v["twist_root"] + (v["twist_tip"] - v["twist_root"]) * eta
            twist = twist + get(f"twist@{g.name}", 0.0)
            roll = v["dihedral"] + get(f"dihedral@{g.name}", 0.0)
            scale = (v["chord"] / self.chord0) * (1.0 + (v["taper"] - 1.0) * eta)
            scale = scale * get(f"chord@{g.name}", 1.0)
            row = [
                y_new * tan_sweep,
                y_new - (g.pivot[1] - self.y_root),
                y_new * tan_dih,
                roll * _DEG,
                twist * _DEG,
                zero,
                scale,
            ]
            if g.thickness_axis is not None:
                tau = (
                    get("thickness_root", 1.0)
                    + (get("thickness_tip", 1.0) - get("thickness_root", 1.0)) * eta
                )
                row.append(tau * get(f"thickness@{g.name}", 1.0))
            out += row
        return out

    def evaluate(self, x: NDArray) -> NDArray:
        return np.array(self._rows(x, jets=False), dtype=np.float64)

    def jacobian(self, x: NDArray) -> NDArray:
        return jet.stack(self._rows(x, jets=True), len(self._inputs))[1]


def _pinned_chord(group: SectionGroup) -> float:
    """Chord of a group's section from its pinned leading/trailing-edge rest positions."""
    sec = group.section
    pos = {int(v): p for v, p in zip(group.vertices, group.rest)}
    if sec is None or sec.le_vertex not in pos or sec.te_vertex not in pos:
        raise InputError(f"pass `chord`: group {group.name!r} does not pin its section's edges")
    return float(np.linalg.norm(pos[sec.te_vertex] - pos[sec.le_vertex]))


def straight_edge(
    geometry: Geometry, vertices: ArrayLike, *, name: str | None = None, slide: bool = False
) -> ShapeParameter:
    """Keep a line of vertices straight (a leading or trailing edge, paper §4).

    With ``slide=False`` (default) each inner vertex stays at its baseline fraction ``η_i``
    between the end vertices ``v_0`` and ``v_m``:
    ``v_i − (1 − η_i) v_0 − η_i v_m = 0``, a *linear* constraint of ``3 (m − 1)`` rows with
    target 0, so the system stays linear and its factorization cached.  With ``slide=True`` the
    vertices may slide along the line: the nonlinear
    :class:`~shapeparam.constraints.collinear.Collinearity` (target 0; every solve iterates).

    Parameters
    ----------
    geometry : Geometry
        Baseline (3D).
    vertices : (m + 1,) array_like of int
        The line's vertices, ends first and last, m >= 2.
    name : str, optional
    slide : bool
        Collinearity only (vertices free along the line) instead of fixed fractions.

    Returns
    -------
    LinearConstraint or Collinearity
        Add it to the model with ``target=0`` for the collinearity (the linear one is 0 on the
        straight baseline already).
    """
    if slide:
        from ..constraints.collinear import Collinearity

        return Collinearity(geometry.check_vertices(vertices, what="straight edge"), name=name)
    idx = geometry.check_vertices(vertices, what="straight edge")
    if idx.size < 3:
        raise InputError(f"a straight edge needs at least 3 vertices, got {idx.size}")
    P = geometry.points[idx]
    axis = P[-1] - P[0]
    length2 = float(axis @ axis)
    if length2 == 0:
        raise InputError("straight edge: the end vertices coincide")
    eta = (P[1:-1] - P[0]) @ axis / length2
    d = geometry.dim
    k = idx.size
    rows, cols, vals = [], [], []
    for i, e in enumerate(eta, start=1):
        for c in range(d):
            r = (i - 1) * d + c
            rows += [r, r, r]
            cols += [i * d + c, c, (k - 1) * d + c]
            vals += [1.0, -(1.0 - e), -e]
    M = sps.csr_array((vals, (rows, cols)), shape=((k - 2) * d, k * d))
    return LinearConstraint(idx, M, name=name)


def measure_planform(points: NDArray, root: SectionGroup, tip: SectionGroup) -> dict[str, float]:
    """Span, sweep, taper, twist and dihedral measured on a surface (degrees for angles).

    Uses each group's section leading and trailing edge: chord = |TE − LE|, quarter chord
    ``LE + (TE − LE) / 4``; twist is the nose-up angle of the chord line in the section plane
    (the plane rolled by the dihedral); dihedral is the angle of the quarter-chord line in the
    ``y``–``z`` plane, sweep in the ``x``–``y`` plane (``atan(Δx / Δy)``), span its ``Δy``.

    Parameters
    ----------
    points : (n, 3) ndarray
    root, tip : SectionGroup
        Groups made from sections (:meth:`SectionGroup.from_section`).

    Returns
    -------
    dict with ``span``, ``sweep``, ``dihedral``, ``taper``, ``chord_root``, ``chord_tip``,
    ``twist_root``, ``twist_tip``.
    """
    out: dict[str, float] = {}
    geo = {}
    for tag, g in (("root", root), ("tip", tip)):
        if g.section is None:
            raise InputError(f"group {g.name!r} has no section to measure")
        le, te = points[g.section.le_vertex], points[g.section.te_vertex]
        geo[tag] = (le, te, le + 0.25 * (te - le))
    qr, qt = geo["root"][2], geo["tip"][2]
    d = qt - qr
    out["dihedral"] = float(np.degrees(np.arctan2(d[2], d[1])))
    out["span"] = float(d[1])
    out["sweep"] = float(np.degrees(np.arctan2(d[0], d[1])))
    gam = np.radians(out["dihedral"])
    up = np.array([0.0, -np.sin(gam), np.cos(gam)])  # section "up" after the dihedral roll
    for tag in ("root", "tip"):
        le, te, _ = geo[tag]
        c = te - le
        out[f"chord_{tag}"] = float(np.linalg.norm(c))
        out[f"twist_{tag}"] = float(np.degrees(np.arctan2(-(c @ up), c[0])))
    out["taper"] = out["chord_tip"] / out["chord_root"]
    return out

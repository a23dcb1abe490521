r"""The parametric wingtip generator: blended winglets and C-wings from a straight wing (§5.A).

The straight baseline wing (``x`` chord, ``y`` span, ``z`` up) is bent along a planar path in the
``y``–``z`` plane.  Section groups (:mod:`shapeparam.wing.section_group`) at a few spanwise
stations are moved rigidly onto the path: the quarter-chord point of the section at baseline span
``y_k`` goes to the path point it maps to, and the section rolls about ``x`` by the path heading
``φ`` (so it stays normal to the path), twists about its quarter chord and scales; a lattice with
a Laplacian energy deforms everything else smoothly.  Airfoil sections are preserved exactly at
the pinned vertices and closely in between (:mod:`shapeparam.wing.metrics`).

Path, by kind (heading ``φ`` measured from ``+y`` towards ``+z``; ``γ`` the cant):

``winglet``
    line ``L0`` (the inboard wing) → arc of radius ``R`` turning by ``γ`` (the juncture) → line
    ``L1`` (the winglet), with ``L0 = S − R sin γ`` and ``L1 = (H − R (1 − cos γ)) / sin γ``.
``cwing``
    the same, then a second arc of radius ``R`` turning by ``π − γ`` → a horizontal line of
    length ``E`` pointing inboard, with ``L1 = (H − 2R) / sin γ``.

Named parameters (:data:`PARAMETERS`): ``span`` ``S`` — spanwise position of the end of the
juncture (for a vertical winglet, the lateral extent); ``height`` ``H`` — height of the winglet tip
(C-wing: of the horizontal extension) above the wing plane; ``cant`` ``γ`` — winglet angle from
the wing plane, degrees (90 = vertical); ``radius`` ``R`` — juncture radius; ``tip_twist`` —
twist at the tip, degrees, nose up positive, ramped linearly from zero at the juncture start;
``tip_taper`` — chord at the tip over the root chord, ramped likewise; ``extension`` ``E`` — length
of the C-wing's horizontal extension.

Each path segment owns a fixed interval of the baseline span, proportional to its length at the
*reference* parameters (the kind's defaults), so sections keep their place on the path (mid-arc
stays mid-arc) and a segment stretches when its length changes.  The map from the named
parameters to the 7 group parameters of every section is written once with forward-mode jets,
so its jacobian is exact; through :class:`~shapeparam.core.design.Design` so are ``dT/dθ``.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.design import Design, DesignMap
from ..core.model import ShapeModel
from ..core.result import SolveResult
from ..errors import InputError
from ..geometry import Geometry
from ..lattice.lattice import Lattice
from . import _jet as jet
from .baseline import straight_wing
from .metrics import constrained_preservation, midway_section, unconstrained_preservation
from .section_group import RIGID, SectionGroup, add_section_group
from .sections import Section, slice_section, station_section

__all__ = [
    "DEFAULTS",
    "KINDS",
    "PARAMETERS",
    "SENSITIVITY_STATION",
    "STATIONS",
    "WingtipGenerator",
    "WingtipMap",
    "WingtipPath",
    "wingtip_baseline",
]

KINDS = ("winglet", "cwing")


@dataclass(frozen=True)
class ParameterInfo:
    """Description of one named wingtip parameter (for ``--help`` and reports)."""

    name: str
    unit: str
    help: str


#: the named parameters, in input order (``extension`` only for the C-wing)
PARAMETERS: dict[str, ParameterInfo] = {
    p.name: p
    for p in (
        ParameterInfo("span", "chord", "spanwise position of the end of the juncture"),
        ParameterInfo("height", "chord", "height of the winglet tip (C-wing: of the extension)"),
        ParameterInfo("cant", "deg", "winglet angle from the wing plane (90 = vertical)"),
        ParameterInfo("radius", "chord", "juncture radius"),
        ParameterInfo("tip_twist", "deg", "twist at the tip, nose up positive"),
        ParameterInfo("tip_taper", "-", "tip chord over root chord"),
        ParameterInfo(
            "extension", "chord", "C-wing only: length of the inboard horizontal extension"
        ),
    )
}

#: reference (default) parameters per kind
DEFAULTS: dict[str, dict[str, float]] = {
    "winglet": {
        "span": 4.0,
        "height": 0.9,
        "cant": 75.0,
        "radius": 0.4,
        "tip_twist": -4.0,
        "tip_taper": 0.55,
    },
    "cwing": {
        "span": 3.5,
        "height": 1.0,
        "cant": 90.0,
        "radius": 0.3,
        "tip_twist": 0.0,
        "tip_taper": 0.8,
        "extension": 0.7,
    },
}

#: candidate constrained stations per kind, (path segment, fraction along it), in priority order:
#: root and tip first, then the middles of the bends and of the winglet, then the segment ends,
#: then inboard stations.  Candidates closer than ``min_spacing`` lattice knot spans to one
#: already chosen are dropped, which keeps the constraint system well conditioned on coarse
#: lattices (all are kept on the default 4 x 20 x 3 lattice).
STATIONS: dict[str, tuple[tuple[int, float], ...]] = {
    "winglet": ((0, 0.0), (2, 1.0), (1, 0.5), (2, 0.5), (1, 0.0), (1, 1.0), (0, 0.5), (0, 0.85)),
    "cwing": (
        (0, 0.0),
        (4, 1.0),
        (1, 0.5),
        (3, 0.5),
        (2, 0.5),
        (1, 0.0),
        (1, 1.0),
        (3, 1.0),
        (4, 0.5),
        (0, 0.5),
        (0, 0.85),
    ),
}
#: the station whose group carries the pilot point of the sensitivity picture (Fig. 12): the
#: middle of the winglet / of the C-wing's vertical surface
SENSITIVITY_STATION = (2, 0.5)


def _names(kind: str) -> tuple[str, ...]:
    return tuple(n for n in PARAMETERS if n != "extension" or kind == "cwing")


class WingtipPath:
    """The planar wingtip path of one kind, evaluated on jets (values and exact gradients).

    Parameters
    ----------
    kind : {"winglet", "cwing"}
    """

    def __init__(self, kind: str) -> None:
        if kind not in KINDS:
            raise InputError(f"`kind` must be one of {KINDS}, got {kind!r}")
        self.kind = kind
        self.names = _names(kind)
        self.n_segments = 3 if kind == "winglet" else 5

    def check(self, params: Mapping[str, float]) -> None:
        """Raise :class:`InputError` naming the parameters if they give no valid path."""
        p = {k: float(params[k]) for k in self.names}
        if not 0.0 < p["cant"] < 180.0:
            raise InputError(f"`cant` must lie strictly between 0 and 180 degrees, got {p['cant']}")
        if not p["radius"] > 0:
            raise InputError(f"`radius` must be positive, got {p['radius']}")
        if not p["tip_taper"] > 0:
            raise InputError(f"`tip_taper` must be positive, got {p['tip_taper']}")
        g = np.radians(p["cant"])
        L0 = p["span"] - p["radius"] * np.sin(g)
        if not L0 > 0:
            raise InputError(
                f"`span` ({p['span']}) must exceed `radius`·sin(`cant`) "
                f"({p['radius'] * np.sin(g):.4g}): no inboard wing is left"
            )
        if self.kind == "winglet":
            rise = p["radius"] * (1 - np.cos(g))
            if not p["height"] > rise:
                raise InputError(
                    f"`height` ({p['height']}) must exceed the juncture rise "
                    f"`radius`·(1 − cos `cant`) = {rise:.4g}"
                )
        else:
            if not p["height"] > 2 * p["radius"]:
                raise InputError(
                    f"`height` ({p['height']}) must exceed twice the juncture `radius` "
                    f"({2 * p['radius']:.4g}) for a C-wing"
                )
            if not p["extension"] > 0:
                raise InputError(f"`extension` must be positive, got {p['extension']}")

    def _segments(self, v: Mapping[str, Any]) -> list[tuple[str, Any, Any]]:
        """(kind, length-or-radius, turn) per segment on jets or floats."""
        g = v["cant"] * (np.pi / 180.0)
        R = v["radius"]
        sg, cg = _sin(g), _cos(g)
        L0 = v["span"] - R * sg
        if self.kind == "winglet":
            L1 = (v["height"] - R * (1 - cg)) / sg
            return [("line", L0, 0.0), ("arc", R, g), ("line", L1, 0.0)]
        L1 = (v["height"] - 2 * R) / sg
        return [
            ("line", L0, 0.0),
            ("arc", R, g),
            ("line", L1, 0.0),
            ("arc", R, np.pi - g),
            ("line", v["extension"], 0.0),
        ]

    def lengths(self, v: Mapping[str, Any]) -> list[Any]:
        """Arc length of each segment."""
        return [a if k == "line" else a * t for k, a, t in self._segments(v)]

    def point(self, v: Mapping[str, Any], segment: int, u: Any) -> tuple[Any, Any, Any]:
        """``(y, z, φ)`` of the point at fraction ``u`` of ``segment``."""
        y: Any = 0.0
        z: Any = 0.0
        phi: Any = 0.0
        segs = self._segments(v)
        for i, (kind, a, turn) in enumerate(segs):
            f = u if i == segment else 1.0
            if kind == "line":
                y = y + f * a * _cos(phi)
                z = z + f * a * _sin(phi)
            else:
                end = phi + f * turn
                y = y + a * (_sin(end) - _sin(phi))
                z = z + a * (_cos(phi) - _cos(end))
                phi = end
            if i == segment:
                break
        return y, z, phi


_sin, _cos = jet.sin, jet.cos


class WingtipMap(DesignMap):
    """Named wingtip parameters → the 7 parameters of each section group.

    Parameters
    ----------
    kind : {"winglet", "cwing"}
    groups : sequence of SectionGroup
        Groups of the baseline wing, pivots at their quarter chord.
    stations : (g,) array_like
        Baseline span position of each group.
    semispan : float
        Baseline semispan (the path's total length at the reference parameters maps onto it).
    reference : mapping, optional
        Reference parameters fixing each segment's share of the baseline span (default
        :data:`DEFAULTS` of the kind).
    """

    def __init__(
        self,
        kind: str,
        groups: Sequence[SectionGroup],
        stations: Sequence[float],
        semispan: float,
        reference: Mapping[str, float] | None = None,
    ) -> None:
        self.path = WingtipPath(kind)
        self.kind = kind
        self.groups = list(groups)
        self.stations = np.asarray(stations, dtype=np.float64)
        if self.stations.shape != (len(self.groups),):
            raise InputError("`stations` needs one span position per group")
        self.reference = {**DEFAULTS[kind], **dict(reference or {})}
        self.path.check(self.reference)
        ref = [float(x) for x in self.path.lengths(self.reference)]
        total = sum(ref)
        self.semispan = float(semispan)
        self.bounds = np.concatenate([[0.0], np.cumsum(ref)]) * (self.semispan / total)
        self.placement = [self._place(y) for y in self.stations]
        start = self.bounds[1]
        self.ramp = np.clip((self.stations - start) / (self.semispan - start), 0.0, 1.0)

    def _place(self, y: float) -> tuple[int, float]:
        j = int(
            np.clip(np.searchsorted(self.bounds, y, side="right") - 1, 0, self.path.n_segments - 1)
        )
        u = (y - self.bounds[j]) / (self.bounds[j + 1] - self.bounds[j])
        return j, float(u)

    @property
    def inputs(self) -> tuple[str, ...]:
        return self.path.names

    @property
    def outputs(self) -> tuple[tuple[str, int], ...]:
        return tuple((f"{g.name}.{k}", 1) for g in self.groups for k in RIGID)

    def defaults(self) -> dict[str, float]:
        return {k: float(self.reference[k]) for k in self.path.names}

    def _rows(self, x: NDArray, *, jets: bool) -> list[Any]:
        xs = [float(a) for a in x]
        v = dict(zip(self.path.names, jet.Jet.variables(xs) if jets else xs))
        out: list[Any] = []
        deg = np.pi / 180.0
        for _g, y_k, (j, u), w in zip(self.groups, self.stations, self.placement, self.ramp):
            py, pz, phi = self.path.point(v, j, u)
            out += [
                0.0,
                py - y_k,
                pz,
                phi,
                v["tip_twist"] * (deg * w),
                0.0,
                1.0 + (v["tip_taper"] - 1.0) * w,
            ]
        return out

    def evaluate(self, x: NDArray) -> NDArray:
        return np.array(self._rows(x, jets=False), dtype=np.float64)

    def jacobian(self, x: NDArray) -> NDArray:
        return jet.stack(self._rows(x, jets=True), len(self.inputs))[1]


def wingtip_baseline(
    kind: str = "cwing",
    *,
    n_span: int = 85,
    n_chord: int = 100,
    code: str = "0012",
    reference: Mapping[str, float] | None = None,
) -> Geometry:
    """The straight wing whose semispan is the reference path length of ``kind``.

    The reference instance is then an isometric bend (no spanwise stretch).  Arguments as for
    :func:`~shapeparam.wing.baseline.straight_wing`.
    """
    path = WingtipPath(kind)
    ref = {**DEFAULTS[kind], **dict(reference or {})}
    path.check(ref)
    semispan = float(sum(float(x) for x in path.lengths(ref)))
    return straight_wing(
        code, semispan=semispan, n_span=n_span, n_chord=n_chord, name=f"wing-naca{code}-{kind}"
    )


class WingtipGenerator:
    """Winglets or C-wings from a straight wing, by rigid section groups on a parametric path.

    Parameters
    ----------
    wing : Geometry
        A straight baseline wing along ``+y`` from ``y = 0`` (e.g. :func:`wingtip_baseline`).
    kind : {"winglet", "cwing"}
    lattice_shape : (3,) tuple of int
        Lattice control points along ``x``, ``y``, ``z`` (default 4 × 20 × 3 = 240, the paper's
        size).
    energy : str
        ``"laplacian"`` (default, as in the paper), ``"elastic"`` or ``"least-squares"``.
    points_per_section : int or "all"
        Vertices pinned per constrained section (paper: 8–10).
    stations : sequence of (int, float), optional
        Constrained stations as (path segment, fraction); default :data:`STATIONS`.
    reference : mapping, optional
        Reference parameters (default :data:`DEFAULTS`).
    padding : (3,) sequence of float
        Lattice margin beyond the wing along ``x``, ``y``, ``z``, in chord units.
    min_spacing : float
        Candidate stations closer than this many spanwise knot spans of the lattice to a
        station already chosen are dropped (:attr:`dropped`): crowded sections make the
        constraint system ill-conditioned and the surface between them wild.  0 keeps all.
    solver : str
        Passed to :class:`ShapeModel`.

    Notes
    -----
    Construction is cheap; :meth:`prepare` runs the precomputation (embedding, energy,
    factorization) and yields after each stage, for progress bars.  :meth:`generate` is then a
    back-substitution and an application of the lattice.
    """

    def __init__(
        self,
        wing: Geometry,
        kind: str = "cwing",
        *,
        lattice_shape: Sequence[int] = (4, 20, 3),
        energy: str = "laplacian",
        points_per_section: int | str = 10,
        stations: Sequence[tuple[int, float]] | None = None,
        reference: Mapping[str, float] | None = None,
        padding: Sequence[float] = (0.1, 0.05, 0.1),
        min_spacing: float = 0.7,
        solver: str = "auto",
    ) -> None:
        if kind not in KINDS:
            raise InputError(f"`kind` must be one of {KINDS}, got {kind!r}")
        if wing.dim != 3 or wing.faces is None:
            raise InputError("`wing` must be a 3D triangulation")
        self.wing = wing
        self.kind = kind
        self.lattice_shape = tuple(int(n) for n in lattice_shape)
        self.energy = energy
        self.points_per_section = points_per_section
        self.station_spec = tuple(stations or STATIONS[kind])
        self.reference = {**DEFAULTS[kind], **dict(reference or {})}
        WingtipPath(kind).check(self.reference)
        self.padding = np.asarray(padding, dtype=np.float64)
        self.solver = solver
        self.model: ShapeModel | None = None
        self.design: Design | None = None
        self.groups: list[SectionGroup] = []
        self.map: WingtipMap | None = None
        self.timings: dict[str, float] = {}
        self.station_of: dict[str, tuple[int, float]] = {}
        self.dropped: list[tuple[int, float]] = []
        self.min_spacing = float(min_spacing)

    # ------------------------------------------------------------------ set-up
    @property
    def semispan(self) -> float:
        """Spanwise extent of the baseline wing."""
        return float(self.wing.bounds[1, 1] - self.wing.bounds[0, 1])

    def lattice(self) -> Lattice:
        """The lattice box around the baseline with :attr:`padding`."""
        lo, hi = self.wing.bounds
        return Lattice(lo - self.padding, hi - lo + 2 * self.padding, self.lattice_shape)

    def knot_spacing(self) -> float:
        """Spanwise knot spacing of the lattice (length of one B-spline span along ``y``)."""
        lat = self.lattice()
        n = lat.shape[1]
        return float(lat.lengths[1]) / (n - lat.degrees[1])

    def select_sections(self) -> list[tuple[Section, float]]:
        """Sections of the chosen stations (priority order; crowded candidates dropped)."""
        path = WingtipPath(self.kind)
        ref = [float(x) for x in path.lengths(self.reference)]
        bounds = np.concatenate([[0.0], np.cumsum(ref)]) * (self.semispan / sum(ref))
        y0 = float(self.wing.bounds[0, 1])
        gap = self.min_spacing * self.knot_spacing()
        out: list[tuple[Section, float]] = []
        self.station_of = {}
        self.dropped = []
        for seg, u in self.station_spec:
            if not 0 <= int(seg) < path.n_segments or not 0.0 <= float(u) <= 1.0:
                raise InputError(
                    f"bad wingtip station {(seg, u)}: segment in "
                    f"0..{path.n_segments - 1}, fraction in [0, 1]"
                )
            y = y0 + bounds[int(seg)] + float(u) * (bounds[int(seg) + 1] - bounds[int(seg)])
            if "span_stations" in self.wing.metadata:
                sec = station_section(self.wing, y)
            else:
                sec = slice_section(self.wing, (0.25, y, 0.0), (0, 1, 0), name=f"y={y:.4g}")
            y_sec = float(self.wing.points[sec.le_vertex, 1]) - y0
            if any(abs(y_sec - y_other) < gap for _, y_other in out):
                self.dropped.append((int(seg), float(u)))
                continue
            out.append((sec, y_sec))
            self.station_of[sec.name] = (int(seg), float(u))
        out.sort(key=lambda item: item[1])
        return out

    def prepare(self) -> Iterator[str]:
        """Run the precomputation, yielding the name of each stage when it is done.

        Stages: ``"embed"`` (lattice and basis of every vertex), ``"energy"`` (``K``),
        ``"sections"`` (groups and the wingtip map), ``"factorize"`` (the KKT factorization,
        cached for every later :meth:`generate`).
        """
        t = time.perf_counter()
        self.model = ShapeModel(self.wing, self.lattice(), energy=self.energy, solver=self.solver)
        self.timings["embed"] = time.perf_counter() - t
        yield "embed"
        t = time.perf_counter()
        _ = self.model.K
        self.timings["energy"] = time.perf_counter() - t
        yield "energy"
        t = time.perf_counter()
        self.design = Design(self.model)
        secs = self.select_sections()
        self.groups = [
            add_section_group(self.design, s, n=self.points_per_section) for s, _ in secs
        ]
        self.map = WingtipMap(
            self.kind, self.groups, [y for _, y in secs], self.semispan, self.reference
        )
        self.design.add(self.map)
        self.timings["sections"] = time.perf_counter() - t
        yield "sections"
        t = time.perf_counter()
        self.model.prepare()  # factorizes once; the model caches it for every later solve
        self.timings["factorize"] = time.perf_counter() - t
        yield "factorize"

    def setup(self) -> WingtipGenerator:
        """Run :meth:`prepare` to the end; returns ``self``."""
        for _ in self.prepare():
            pass
        return self

    @property
    def ready(self) -> bool:
        """Whether the precomputation has run."""
        return self.design is not None and "factorize" in self.timings

    def _require(self) -> Design:
        if not self.ready:
            self.setup()
        assert self.design is not None
        return self.design

    # ------------------------------------------------------------------ use
    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The named parameters of this kind."""
        return _names(self.kind)

    def parameters(self, **overrides: float) -> dict[str, float]:
        """The reference parameters with ``overrides`` (validated)."""
        bad = set(overrides) - set(self.parameter_names)
        if bad:
            raise InputError(
                f"unknown wingtip parameter(s) {sorted(bad)} for a {self.kind}; "
                f"known: {', '.join(self.parameter_names)}"
            )
        out = {k: float(self.reference[k]) for k in self.parameter_names}
        out.update({k: float(v) for k, v in overrides.items()})
        WingtipPath(self.kind).check(out)
        return out

    def generate(self, **params: float) -> SolveResult:
        """Deform the baseline into the wingtip with these parameters (others: reference).

        Returns
        -------
        SolveResult
            ``points`` is the deformed surface.
        """
        design = self._require()
        values = self.parameters(**params)
        return design.solve(values)

    def deformed(self, name: str | None = None) -> Geometry:
        """The current deformed surface (the baseline before the first :meth:`generate`)."""
        self._require()
        assert self.model is not None
        return self.model.deformed_geometry(name=name or f"{self.wing.name}-{self.kind}")

    def group_transform(self, group: SectionGroup) -> NDArray:
        """The current parameters ``(7,)`` of a group (from the design)."""
        design = self._require()
        q = design.quantities()
        return np.array([q[n][0] for n in group.inputs])

    def group_at(self, station: tuple[int, float] = SENSITIVITY_STATION) -> SectionGroup:
        """The group of a station spec ``(segment, fraction)``, or the nearest one in span."""
        self._require()
        assert self.map is not None
        key = (int(station[0]), float(station[1]))
        for g in self.groups:
            if self.station_of.get(g.name) == key:
                return g
        path = WingtipPath(self.kind)
        if not 0 <= key[0] < path.n_segments:
            raise InputError(f"wingtip station segment must be in 0..{path.n_segments - 1}")
        b = self.map.bounds
        y = b[key[0]] + key[1] * (b[key[0] + 1] - b[key[0]])
        return self.groups[int(np.argmin(np.abs(self.map.stations - y)))]

    def pilot_vertex(
        self, station: tuple[int, float] = SENSITIVITY_STATION, fraction: float = 0.3
    ) -> tuple[SectionGroup, int]:
        """A pinned vertex on the upper side of a group (``fraction`` of the chord).

        The upper side of the baseline faces inboard once the section has rolled up by 90°
        (winglet, the C-wing's vertical surface): the paper's Fig. 12 pilot point.
        """
        g = self.group_at(station)
        rest = g.rest
        le, te = rest[:, 0].argmin(), rest[:, 0].argmax()
        u = (rest[:, 0] - rest[le, 0]) / (rest[te, 0] - rest[le, 0])
        upper = np.flatnonzero(rest[:, 2] > 0)
        if upper.size == 0:
            raise InputError(f"group {g.name!r} pins no upper-surface vertex")
        j = int(upper[np.argmin(np.abs(u[upper] - fraction))])
        return g, int(g.vertices[j])

    def pilot_sensitivity(self, group: SectionGroup, vertex: int) -> NDArray:
        """Exact ``dT_i/dX_p`` ``(n, 3, 3)`` of every vertex to the target of one pinned vertex."""
        self._require()
        assert self.model is not None
        j = int(np.flatnonzero(group.vertices == vertex)[0])
        S = self.model.sensitivities([group.name])[:, 3 * j : 3 * j + 3]
        return S.reshape(-1, 3, 3)

    def preservation(self) -> dict[str, Any]:
        """Airfoil preservation of the current instance (paper Fig. 11), in % chord.

        Returns
        -------
        dict
            ``"constrained"``: a :class:`~shapeparam.wing.metrics.Preservation` per group;
            ``"unconstrained"``: one per gap between consecutive groups (the station midway);
            ``"tip"`` and ``"tip_midway"``: the paper's pair — the tip section and the section
            midway to the next inboard constrained one.
        """
        design = self._require()
        assert self.model is not None
        rest, pts = self.wing.points, self.model.points
        q = design.quantities()
        cons = [
            constrained_preservation(g, np.array([q[n][0] for n in g.inputs]), rest, pts)
            for g in self.groups
        ]
        ordered = sorted(self.groups, key=lambda g: rest[g.vertices, 1].mean())
        mids = []
        for a, b in itertools.pairwise(ordered):
            assert a.section is not None and b.section is not None
            mid = midway_section(self.wing, a.section, b.section)
            if mid.name not in (a.section.name, b.section.name):
                mids.append(unconstrained_preservation(mid, rest, pts))
        tip = ordered[-1]
        tip_c = next(c for c, g in zip(cons, self.groups) if g is tip)
        return {
            "constrained": cons,
            "unconstrained": mids,
            "tip": tip_c,
            "tip_midway": mids[-1] if mids else None,
        }

    def describe(self) -> dict[str, Any]:
        """Set-up summary for reports."""
        model = self.model
        out: dict[str, Any] = {
            "kind": self.kind,
            "n_vertices": self.wing.n_points,
            "lattice_shape": list(self.lattice_shape),
            "n_control": int(np.prod(self.lattice_shape)),
            "energy": self.energy,
            "points_per_section": self.points_per_section,
            "sections": [g.name for g in self.groups],
            "reference": dict(self.reference),
        }
        if model is not None and self.ready:
            n_dof = model.deformer.n_dof
            out["n_constraints"] = model.n_values
            out["system_size"] = n_dof + model.n_values
            out["n_dof"] = n_dof
        return out

r"""The constrained airfoil parameterization of paper §5.B (Fig. 13 and its enrichment, Fig. 15).

A NACA 0012 polyline in an 18 x 7 lattice with the elastic energy carries these shape parameters
(all linear, so each design is one back-substitution on a cached factorization):

=====================  =====================================  ==============================
parameter              what it reads                          design variables
=====================  =====================================  ==============================
``le``                 leading-edge vertex ``(x, y)``          none: pinned
``te-upper/-lower``    the two trailing-edge vertices          none: pinned
``thickness30/60``     ``v_up - v_lo`` at 30 / 60 % chord      ``t30``/``t60`` = the ``y``
                       (:class:`RelativePosition`, ``xy``)     component, bounded below by its
                                                               baseline; ``x`` held at baseline
``station30/60``       midpoint ``(v_up + v_lo) / 2``          ``x30, y30`` / ``x60, y60``:
                       (:class:`LinearConstraint`)             the station moves freely
``bluntness08``        ``y`` of ``v_up - v_lo`` at 8 % chord   ``t08``, bounded below
``upper15`` ...        pilot points ``(x, y)``                 ``upper15.x``, ``upper15.y``, ...
=====================  =====================================  ==============================

Phase I has 3 + 3 + 1 + 4 x 2 = 15 geometric design variables, as in the paper.  A thickness
station is thus fully described by its thickness and the position of its midpoint: the two
vertices sit at ``mid ± (dx0, t) / 2``, so the station moves horizontally and vertically while
its thickness can only grow (the lower bound is the optimizer's business: the parameterization
itself enforces the *value* exactly, never a penalty).

Design variables are **absolute target values** (a thickness in chords, a midpoint position),
composed with the engine's :class:`~shapeparam.core.design.Design` from one
:class:`~shapeparam.core.design.LinearMap` per parameter, so the exact chain rule

.. math::  \frac{dT}{dθ} = \frac{dT}{dX}\frac{dX}{dθ}

comes from :meth:`ShapeModel.gain` and the maps' jacobians.  Because every parameter is linear,
``T(θ + h e_k) = T(θ) + h\,(dT/dθ)_k`` exactly: finite-difference flow derivatives perturb the
surface along these exact modes.

Enrichment (:meth:`AirfoilParameterization.enrich`) is the engine's design-time
re-parameterization: :meth:`ShapeModel.rebase` makes the current surface the new baseline and
resets the lattice, every parameter keeps its current value as target, and new pilot points
near the trailing edge are added (23 geometric design variables).  The surface is unchanged by
it: solving the enriched model at the carried-over design gives the phase I surface back.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shapeparam.airfoil import naca4, station
from shapeparam.constraints.linear import LinearConstraint, PilotPoint, RelativePosition
from shapeparam.core.design import Design, LinearMap
from shapeparam.core.model import ShapeModel
from shapeparam.errors import InputError
from shapeparam.geometry import Geometry
from shapeparam.lattice.lattice import Lattice

__all__ = [
    "PHASE1_PILOTS",
    "PHASE2_PILOTS",
    "AirfoilParameterization",
    "Bounds",
    "PilotSpec",
]


@dataclass(frozen=True)
class PilotSpec:
    """A pilot point on one surface at a chord station.

    Parameters
    ----------
    surface : {"upper", "lower"}
    x : float
        Chord station (the nearest vertex of that surface is used).
    """

    surface: str
    x: float

    def __post_init__(self) -> None:
        if self.surface not in ("upper", "lower"):
            raise InputError(f"`surface` must be 'upper' or 'lower', got {self.surface!r}")
        if not 0.0 < float(self.x) < 1.0:
            raise InputError(f"`x` = {self.x!r} must lie strictly inside the chord (0, 1)")

    @property
    def name(self) -> str:
        """``"upper15"`` for the upper surface at 15 % chord."""
        return f"{self.surface}{round(100 * self.x):02d}"


#: Phase I pilot points (Fig. 13): two on each surface, fore and mid chord.
PHASE1_PILOTS: tuple[PilotSpec, ...] = (
    PilotSpec("upper", 0.15),
    PilotSpec("upper", 0.45),
    PilotSpec("lower", 0.15),
    PilotSpec("lower", 0.45),
)
#: Phase II additions (Fig. 15): two on each surface near the trailing edge.
PHASE2_PILOTS: tuple[PilotSpec, ...] = (
    PilotSpec("upper", 0.78),
    PilotSpec("upper", 0.92),
    PilotSpec("lower", 0.78),
    PilotSpec("lower", 0.92),
)


@dataclass(frozen=True)
class Bounds:
    """Box bounds of the geometric design variables, in chords.

    Thicknesses may grow by at most ``thickening`` and never shrink below their baseline (the
    structural constraint); station midpoints move by ``station_dx``/``station_dy``; pilot points
    by ``pilot_dx``/``pilot_dy`` around where they were added.  Only the thickness lower bounds
    come from the paper; the rest keep the flow solver in its range.
    """

    thickening: float = 0.03
    station_dx: float = 0.05
    station_dy: float = 0.02
    pilot_dx: float = 0.02
    pilot_dy: float = 0.03

    def __post_init__(self) -> None:
        for key in ("thickening", "station_dx", "station_dy", "pilot_dx", "pilot_dy"):
            value = float(getattr(self, key))
            if not (np.isfinite(value) and value > 0.0):
                raise InputError(f"`{key}` must be positive, got {getattr(self, key)!r}")


@dataclass(frozen=True)
class _Variable:
    name: str
    lower: float
    upper: float
    kind: str  # "thickness", "station", "pilot"

    def __post_init__(self) -> None:
        object.__setattr__(self, "lower", float(self.lower))
        object.__setattr__(self, "upper", float(self.upper))


class AirfoilParameterization:
    """The paper's constrained airfoil parameterization on a :class:`ShapeModel`.

    Parameters
    ----------
    n_points : int
        Vertices of the NACA 0012 polyline (:func:`shapeparam.airfoil.naca4`).
    lattice_shape : (2,) int
        Control points of the lattice (paper: 18 x 7).
    energy : str
        Lattice energy (paper: ``"elastic"``).
    thickness_stations : sequence of float
        Chord stations of the thickness parameters (paper: 0.3 and 0.6).
    bluntness_station : float
        Chord station of the minimum-thickness (bluntness) parameter (paper: 0.08).
    pilots : sequence of PilotSpec
        Free pilot points (default :data:`PHASE1_PILOTS`).
    bounds : Bounds, optional
    geometry : Geometry, optional
        Another airfoil with ``sections["upper"]``/``["lower"]`` and
        ``metadata["leading_edge"]`` instead of the NACA 0012.

    Attributes
    ----------
    model : ShapeModel
    design : Design
        Maps the design variables to the parameters' targets.
    baseline : Geometry
        The original airfoil (kept across :meth:`enrich`).

    Examples
    --------
    >>> space = AirfoilParameterization(n_points=121)
    >>> len(space.variables)
    15
    >>> theta = space.vector()
    >>> t30 = float(theta[space.index("t30")])
    >>> theta[space.index("t30")] += 0.01        # thicken the 30 % station by 1 % chord
    >>> P = space.shape(theta)
    >>> up, lo = space.station_vertices("thickness30")
    >>> round(float(P[up, 1] - P[lo, 1]) - t30, 12)
    0.01
    """

    def __init__(
        self,
        n_points: int = 201,
        *,
        lattice_shape: Sequence[int] = (18, 7),
        energy: str = "elastic",
        thickness_stations: Sequence[float] = (0.3, 0.6),
        bluntness_station: float = 0.08,
        pilots: Sequence[PilotSpec] = PHASE1_PILOTS,
        bounds: Bounds | None = None,
        geometry: Geometry | None = None,
    ) -> None:
        foil = naca4("0012", n=n_points) if geometry is None else geometry
        if "leading_edge" not in foil.metadata:
            raise InputError("`geometry` needs metadata['leading_edge'] (see airfoil.naca4)")
        self.bounds = bounds or Bounds()
        self.baseline = foil
        self.model = ShapeModel(
            foil, deformer=Lattice.around(foil, shape=tuple(lattice_shape)), energy=energy
        )
        self.design = Design(self.model)
        self._vars: list[_Variable] = []
        self._pilots: list[PilotSpec] = []
        self._history: list[str] = ["phase I"]
        model = self.model
        n = foil.n_points
        model.add(PilotPoint(int(foil.metadata["leading_edge"])), name="le")
        model.add(PilotPoint(0), name="te-upper")
        model.add(PilotPoint(n - 1), name="te-lower")
        for xs in thickness_stations:
            self._add_thickness_station(float(xs))
        self._add_bluntness(float(bluntness_station))
        for spec in pilots:
            self._add_pilot(spec)
        self._pinned = ["le", "te-upper", "te-lower"]

    # ------------------------------------------------------------------ building
    def _station_name(self, x: float) -> str:
        if not 0.0 < x < 1.0:
            raise InputError(f"chord station {x!r} must lie strictly inside (0, 1)")
        return f"{round(100 * x):02d}"

    def _add_thickness_station(self, x: float) -> None:
        tag = self._station_name(x)
        up, lo = station(self.model.deformed_geometry(), x)
        P = self.model.points
        dx0, t0 = P[up] - P[lo]
        mid = 0.5 * (P[up] + P[lo])
        self.model.add(RelativePosition(up, lo, components="xy"), name=f"thickness{tag}")
        self.model.add(
            LinearConstraint([up, lo], [[0.5, 0.0, 0.5, 0.0], [0.0, 0.5, 0.0, 0.5]]),
            name=f"station{tag}",
        )
        t, xv, yv = f"t{tag}", f"x{tag}", f"y{tag}"
        self.design.add(
            LinearMap(
                [t], [(f"thickness{tag}", 2)], [[0.0], [1.0]], offset=[dx0, 0.0], defaults={t: t0}
            )
        )
        self.design.add(
            LinearMap(
                [xv, yv], [(f"station{tag}", 2)], np.eye(2), defaults={xv: mid[0], yv: mid[1]}
            )
        )
        b = self.bounds
        self._vars += [
            _Variable(t, t0, t0 + b.thickening, "thickness"),
            _Variable(xv, mid[0] - b.station_dx, mid[0] + b.station_dx, "station"),
            _Variable(yv, mid[1] - b.station_dy, mid[1] + b.station_dy, "station"),
        ]

    def _add_bluntness(self, x: float) -> None:
        tag = self._station_name(x)
        up, lo = station(self.model.deformed_geometry(), x)
        P = self.model.points
        t0 = P[up, 1] - P[lo, 1]
        self.model.add(RelativePosition(up, lo, components="y"), name=f"bluntness{tag}")
        t = f"t{tag}"
        self.design.add(LinearMap([t], [(f"bluntness{tag}", 1)], [[1.0]], defaults={t: t0}))
        self._vars.append(_Variable(t, t0, t0 + self.bounds.thickening, "thickness"))

    def _add_pilot(self, spec: PilotSpec) -> None:
        name = spec.name
        if name in self.model:
            raise InputError(f"a pilot point named {name!r} is already in the parameterization")
        geometry = self.model.deformed_geometry()
        up, lo = station(geometry, spec.x)
        vertex = up if spec.surface == "upper" else lo
        used = {int(v) for p in self.model.parameters for v in p.vertices}
        if vertex in used:
            raise InputError(f"pilot point {name!r}: vertex {vertex} is already constrained")
        p0 = self.model.points[vertex]
        self.model.add(PilotPoint(vertex), name=name)
        xv, yv = f"{name}.x", f"{name}.y"
        self.design.add(
            LinearMap([xv, yv], [(name, 2)], np.eye(2), defaults={xv: p0[0], yv: p0[1]})
        )
        b = self.bounds
        self._vars += [
            _Variable(xv, p0[0] - b.pilot_dx, p0[0] + b.pilot_dx, "pilot"),
            _Variable(yv, p0[1] - b.pilot_dy, p0[1] + b.pilot_dy, "pilot"),
        ]
        self._pilots.append(spec)

    # ------------------------------------------------------------------ design vector
    @property
    def variables(self) -> list[str]:
        """Names of the geometric design variables, in the order of the design vector."""
        return [v.name for v in self._vars]

    @property
    def n_variables(self) -> int:
        """Number of geometric design variables (15 in phase I, 23 after :meth:`enrich`)."""
        return len(self._vars)

    def index(self, name: str) -> int:
        """Position of variable ``name`` in the design vector."""
        for i, v in enumerate(self._vars):
            if v.name == name:
                return i
        raise InputError(
            f"unknown design variable {name!r}; variables: {', '.join(self.variables)}"
        )

    @property
    def bounds_array(self) -> NDArray:
        """``(p, 2)`` lower and upper bounds of the design vector."""
        return np.array([[v.lower, v.upper] for v in self._vars], dtype=np.float64)

    def kinds(self) -> list[str]:
        """``"thickness"``, ``"station"`` or ``"pilot"`` per design variable."""
        return [v.kind for v in self._vars]

    @property
    def pilots(self) -> list[PilotSpec]:
        """The free pilot points, in the order they were added."""
        return list(self._pilots)

    @property
    def pinned(self) -> list[str]:
        """Names of the pinned parameters (leading and trailing edge)."""
        return list(self._pinned)

    def thickness_names(self) -> list[str]:
        """Names of the bounded thickness variables (``t30``, ``t60``, ``t08``)."""
        return [v.name for v in self._vars if v.kind == "thickness"]

    def vector(self, values: Mapping[str, float] | None = None) -> NDArray:
        """The design vector ``(p,)``: the current values, overridden by ``values``."""
        current = self.design.values
        for key, val in dict(values or {}).items():
            if key not in current:
                raise InputError(f"unknown design variable {key!r}")
            current[key] = float(val)
        return np.array([current[v.name] for v in self._vars], dtype=np.float64)

    def as_values(self, theta: ArrayLike) -> dict[str, float]:
        """The design vector as ``{name: value}``."""
        th = self._checked(theta)
        return {v.name: float(x) for v, x in zip(self._vars, th)}

    def _checked(self, theta: ArrayLike) -> NDArray:
        th = np.asarray(theta, dtype=np.float64).reshape(-1)
        if th.shape != (self.n_variables,):
            raise InputError(f"`theta` must have {self.n_variables} entries, got {th.size}")
        if not np.isfinite(th).all():
            bad = int(np.flatnonzero(~np.isfinite(th))[0])
            raise InputError(f"`theta` has a non-finite entry at {bad}")
        return th

    def targets(self, theta: ArrayLike) -> dict[str, NDArray]:
        """Targets of *every* parameter at ``theta`` (driven ones from the maps, pins as set)."""
        out = self.model.targets
        out.update(self.design.targets(self.as_values(theta)))
        return out

    def target_jacobian(self) -> NDArray:
        """``dX/dθ`` ``(m, p)``, rows in :meth:`ShapeModel.labels` order (constant: linear)."""
        return self.design.jacobian(self.variables)

    # ------------------------------------------------------------------ shapes and derivatives
    def shape(self, theta: ArrayLike) -> NDArray:
        """Solve the model at design ``theta``; returns the surface ``(n, 2)``."""
        res = self.design.solve(self.as_values(theta))
        return res.points

    def sensitivities(self) -> NDArray:
        """Exact ``dT/dθ`` ``(n, 2, p)`` at the current design (constant: linear parameters)."""
        S = self.design.sensitivities(self.variables)
        return S.reshape(self.model.geometry.n_points, 2, self.n_variables)

    def vjp(self, dJ_dT: ArrayLike) -> NDArray:
        """``dJ/dθ`` ``(p,)`` for a surface gradient ``dJ_dT`` ``(n, 2)`` (an adjoint's output)."""
        return self.design.vjp(dJ_dT, self.variables)

    def measure(self, points: ArrayLike) -> dict[str, NDArray]:
        """Every parameter's value measured on a surface ``(n, 2)``."""
        P = np.asarray(points, dtype=np.float64)
        return {
            p.name: np.asarray(p.value(P[p.vertices]), dtype=np.float64)
            for p in self.model.parameters
        }

    def check(self, theta: ArrayLike, points: ArrayLike) -> dict[str, Any]:
        """How exactly a surface realises design ``theta``.

        Returns
        -------
        dict
            ``max_residual`` — largest ``|F(T) - X(θ)|`` over every parameter (the pins
            included); ``thickness`` — the measured thickness of each bounded variable;
            ``margin`` — measured thickness minus its lower bound (>= 0 when the structural
            constraint holds).
        """
        measured = self.measure(points)
        targets = self.targets(theta)
        residual = max(
            (float(np.abs(measured[k] - targets[k]).max()) for k in measured), default=0.0
        )
        thickness, margin = {}, {}
        for v in self._vars:
            if v.kind != "thickness":
                continue
            pname = self._thickness_parameter(v.name)
            value = float(measured[pname][-1])  # the y component
            thickness[v.name] = value
            margin[v.name] = value - v.lower
        return {"max_residual": residual, "thickness": thickness, "margin": margin}

    def _thickness_parameter(self, variable: str) -> str:
        tag = variable[1:]
        return f"thickness{tag}" if f"thickness{tag}" in self.model else f"bluntness{tag}"

    def station_vertices(self, parameter: str) -> tuple[int, int]:
        """The (upper, lower) vertices of a thickness or bluntness parameter."""
        p = self.model[parameter]
        return int(p.vertices[0]), int(p.vertices[1])

    def moved_vertices(self) -> list[int]:
        """Vertices driven by design variables (stations and pilot points), for pictures."""
        pinned = set(self._pinned)
        return sorted(
            {int(v) for p in self.model.parameters if p.name not in pinned for v in p.vertices}
        )

    def pinned_vertices(self) -> list[int]:
        """Vertices of the pinned parameters."""
        return sorted({int(v) for name in self._pinned for v in self.model[name].vertices})

    # ------------------------------------------------------------------ enrichment
    def enrich(self, theta: ArrayLike, pilots: Sequence[PilotSpec] = PHASE2_PILOTS) -> NDArray:
        """Design-space enrichment (paper §5.B.4): rebase on the design ``theta``, add pilots.

        Solves the model at ``theta``, makes that surface the new baseline with a reset lattice
        (:meth:`ShapeModel.rebase`), and adds ``pilots`` with ``(x, y)`` design variables each.
        Every earlier parameter and design variable is kept, with its value, so the surface does
        not change.  Bounds are kept too: the thickness lower limits stay the *original*
        structural ones.

        Returns
        -------
        (p_new,) ndarray
            The design vector of the enriched parameterization that reproduces ``theta``'s
            surface (``theta`` followed by the new pilot points' current coordinates).
        """
        self.shape(theta)
        self.model.rebase()
        for spec in pilots:
            self._add_pilot(spec)
        self._history.append("enriched")
        return self.vector()

    @property
    def phase(self) -> int:
        """1 before :meth:`enrich`, then 2, 3, ..."""
        return len(self._history)

    def describe(self) -> dict[str, Any]:
        """A JSON-able summary: variables with bounds, pilots, lattice, energy."""
        return {
            "variables": [
                {"name": v.name, "kind": v.kind, "lower": v.lower, "upper": v.upper}
                for v in self._vars
            ],
            "pilots": [{"name": s.name, "surface": s.surface, "x": s.x} for s in self._pilots],
            "pinned": self.pinned,
            "lattice": list(getattr(self.model.deformer, "shape", ())),
            "energy": self.model.energy.name,
            "n_points": self.model.geometry.n_points,
            "n_constraint_rows": self.model.n_values,
        }

"""Benchmark problems, made in code and seeded: the same for every backend.

``airfoil``
    The paper's Fig. 3–7 problem: NACA 0012 (201 vertices), the upper pilot point at 40 % chord
    moved up, the leading edge, both trailing-edge vertices and the lower point at 40 % pinned.
``wing``
    The §5.A baseline: a straight NACA 0012 wing of 8,500 vertices
    (:func:`shapeparam.wing.straight_wing`) with 8 rigid section groups of 10 vertices
    (:class:`shapeparam.wing.SectionGroup`); the root is pinned, the others bend up and twist.
``large``
    Paper Table 1's largest surface: a 184,900-vertex wing (430 × 430) with 20 pilot points at
    random vertices, moved by a smooth random bend/twist/sweep field.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import UnknownNameError
from ..geometry import Geometry

__all__ = [
    "PROBLEMS",
    "Problem",
    "airfoil_problem",
    "large_problem",
    "scaled_problem",
    "wing_problem",
]


@dataclass
class Problem:
    """A benchmark problem: a geometry, how to add its parameters, and target sets.

    Attributes
    ----------
    name : str
    geometry : Geometry
    add : callable
        ``add(model) -> list[dict]``: adds the parameters to a fresh model and returns target
        sets (mappings of parameter handle to value), one per timed deformation.
    driven : (k,) ndarray of int
        Vertices whose targets change (for the spread measure).
    description : str
    """

    name: str
    geometry: Geometry
    add: Callable[[Any], list[dict]] = field(repr=False)
    driven: NDArray = field(repr=False)
    description: str = ""


def airfoil_problem(n_points: int = 201, repeat: int = 5, seed: int = 0) -> Problem:
    """Paper Fig. 3–7: lift the 40 % upper pilot point, pin LE, TE and the 40 % lower point."""
    from ..airfoil import naca4, station
    from ..constraints.linear import PilotPoint

    foil = naca4("0012", n=n_points)
    up, lo = station(foil, 0.4)
    le = int(foil.metadata["leading_edge"])
    rng = np.random.default_rng(seed)
    lifts = 0.05 * (1.0 + 0.2 * rng.uniform(-1, 1, repeat))

    def add(model: Any) -> list[dict]:
        for name, v in (("le", le), ("te", 0), ("te-lower", foil.n_points - 1), ("lower", lo)):
            model.add(PilotPoint(v), name=name)
        top = model.add(PilotPoint(up, components="y"), name="top")
        return [{top: foil.points[up, 1] + lift} for lift in lifts]

    return Problem(
        "airfoil",
        foil,
        add,
        np.array([up]),
        f"NACA 0012, {foil.n_points} vertices, 5 pilot points (Fig. 3-7)",
    )


def wing_problem(
    n_span: int = 85, n_chord: int = 100, n_groups: int = 8, repeat: int = 5, seed: int = 0
) -> Problem:
    """Paper §5.A: 8 rigid section groups (10 vertices each) on an 8,500-vertex wing."""
    from ..wing import SectionGroup, station_section, straight_wing

    wing = straight_wing(n_span=n_span, n_chord=n_chord)
    stations = np.unique(np.round(np.linspace(0, n_span - 1, n_groups)).astype(int))
    groups = [
        SectionGroup.from_section(
            station_section(wing, int(k)), wing.points, n=10, name=f"section-{i}"
        )
        for i, k in enumerate(stations)
    ]
    semispan = float(wing.metadata["semispan"])
    rng = np.random.default_rng(seed)
    poses = [(rng.uniform(0.2, 0.5), np.radians(rng.uniform(-5, 5))) for _ in range(repeat)]

    def add(model: Any) -> list[dict]:
        handles = [model.add(g.parameter(), target=g.evaluate(g.initial())) for g in groups]
        sets = []
        for lift, twist in poses:
            targets = {}
            for g, h in zip(groups[1:], handles[1:]):
                eta = float(g.pivot[1]) / semispan
                x = g.initial()
                x[g.index("tz")] = lift * eta**2 * semispan
                x[g.index("ry")] = twist * eta
                targets[h] = g.evaluate(x)
            sets.append(targets)
        return sets

    driven = np.concatenate([g.vertices for g in groups[1:]])
    return Problem(
        "wing",
        wing,
        add,
        driven,
        f"wing, {wing.n_points} vertices, {len(groups)} rigid section groups",
    )


def large_problem(
    n_span: int = 430, n_chord: int = 430, n_pilots: int = 20, repeat: int = 5, seed: int = 0
) -> Problem:
    """Paper Table 1: a 184,900-vertex wing with 20 pilot points.

    The pilot points (random vertices) are moved by a smooth random field — a spanwise bend,
    a twist and a sweep, ``u = (c η², 0, a η² + b η (x − ¼))`` for the span fraction ``η`` — so
    that every backend can meet the targets with a smooth deformation; independent random moves
    of nearby upper- and lower-surface points would ask a coarse volumetric backend for huge
    distortions and measure only that.
    """
    from ..constraints.linear import PilotPoint
    from ..wing import straight_wing

    wing = straight_wing(n_span=n_span, n_chord=n_chord)
    rng = np.random.default_rng(seed)
    verts = rng.choice(wing.n_points, size=n_pilots, replace=False)
    semispan = float(wing.metadata["semispan"])
    P = wing.points[verts]
    eta = P[:, 1] / semispan
    moves = []
    for _ in range(repeat):
        a, b, c = rng.uniform(0.1, 0.3), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)
        moves.append(
            np.stack(
                [c * eta**2, np.zeros_like(eta), a * eta**2 + b * eta * (P[:, 0] - 0.25)], axis=1
            )
        )

    def add(model: Any) -> list[dict]:
        handles = [model.add(PilotPoint(int(v)), name=f"pilot-{i}") for i, v in enumerate(verts)]
        return [{h: p + mv for h, p, mv in zip(handles, P, move)} for move in moves]

    return Problem(
        "large",
        wing,
        add,
        verts,
        f"wing, {wing.n_points} vertices, {n_pilots} pilot points (Table 1)",
    )


#: problem name -> builder (keyword ``repeat``; sizes scaled by :func:`scaled_problem`)
PROBLEMS: dict[str, Callable[..., Problem]] = {
    "airfoil": airfoil_problem,
    "wing": wing_problem,
    "large": large_problem,
}


def scaled_problem(name: str, scale: float = 1.0, repeat: int = 5) -> Problem:
    """Problem ``name`` with its vertex count multiplied by about ``scale`` (smoke runs)."""
    if name == "airfoil":
        return airfoil_problem(max(21, int(201 * scale)) | 1, repeat=repeat)
    s = float(np.sqrt(scale))
    if name == "wing":
        return wing_problem(max(8, int(85 * s)), max(8, 2 * int(50 * s)), repeat=repeat)
    if name == "large":
        return large_problem(max(8, int(430 * s)), max(8, 2 * int(215 * s)), repeat=repeat)
    raise UnknownNameError(f"unknown benchmark problem {name!r}; choose from {', '.join(PROBLEMS)}")

"""The three cases of ``shapeparam demo nonlinear``: the computation, without figures or output.

(a) *volume* — a closed ellipsoid whose nose is pulled forward and up by a third of its length
    while its tail is pinned; its enclosed volume stays at the rest value;
(b) *airfoil* — NACA 0012 whose camber changes through pilot points while its cross-section
    area and trailing-edge wedge angle are held; the exact sensitivities are checked against
    finite differences of re-solves;
(c) *wing* — a lofted, swept wing whose root is fixed and whose upper surface is pulled up at
    mid-span while its leading edge stays straight.

Each case is solved twice, with and without the nonlinear constraints.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Case", "airfoil_case", "lofted_wing", "run_all", "volume_case", "wing_case"]


@dataclass
class Case:
    """One demonstration: the constrained and the unconstrained model and what they measured."""

    name: str
    title: str
    model: Any
    free: Any
    numbers: dict[str, Any] = field(default_factory=dict)


def _solve_timed(model: Any, targets: dict) -> tuple[Any, float]:
    t0 = time.perf_counter()
    res = model.solve(targets)
    return res, time.perf_counter() - t0


def _result_numbers(res: Any, seconds: float) -> dict[str, Any]:
    return {
        "iterations": res.iterations,
        "history": [float(h) for h in res.history],
        "solve_s": seconds,
        "max_residual": res.max_residual,
        "energy": res.energy,
        "residuals": {k: v.tolist() for k, v in res.residuals.items()},
    }


# ---------------------------------------------------------------------- (a) volume
def volume_case(
    subdivisions: int = 4,
    lattice: tuple[int, int, int] = (5, 5, 5),
    pull: tuple[float, float, float] = (0.6, 0.0, 0.35),
) -> Case:
    """A closed ellipsoid keeps its volume while its nose moves by ``pull``."""
    import trimesh

    import shapeparam as sp
    from shapeparam.constraints.volume import EnclosedVolume

    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    g = sp.Geometry(m.vertices * np.array([1.0, 0.45, 0.3]), faces=m.faces, name="ellipsoid")
    nose_v, tail_v = g.nearest((1, 0, 0)), g.nearest((-1, 0, 0))
    target = g.points[nose_v] + np.asarray(pull)
    models = []
    for constrained in (True, False):
        model = sp.ShapeModel(g, sp.Lattice.around(g, shape=lattice), energy="elastic")
        if constrained:
            model.add(EnclosedVolume.of(g), name="volume")
        model.add(sp.PilotPoint(nose_v), name="nose")
        model.add(sp.PilotPoint(tail_v), name="tail")
        models.append(model)
    model, free = models
    V0 = float(g.to_trimesh().volume)
    res, secs = _solve_timed(model, {"nose": target})
    free_res, _ = _solve_timed(free, {"nose": target})
    v_free = float(trimesh.Trimesh(free_res.points, g.faces, process=False).volume)
    v_held = float(trimesh.Trimesh(res.points, g.faces, process=False).volume)  # independent
    numbers = _result_numbers(res, secs)
    numbers.update(
        n_points=g.n_points,
        n_faces=len(g.faces),
        lattice=list(lattice),
        pull=list(pull),
        pull_fraction_of_length=float(np.linalg.norm(pull) / 2.0),
        rest_volume=V0,
        volume=v_held,
        volume_relative_error=abs(v_held - V0) / V0,
        unconstrained_volume=v_free,
        unconstrained_volume_change=(v_free - V0) / V0,
        max_displacement=float(np.abs(res.points - g.points).max()),
    )
    return Case("volume", "closed body: volume held while the nose moves", model, free, numbers)


# ---------------------------------------------------------------------- (b) airfoil
def airfoil_case(
    n: int = 201,
    lattice: tuple[int, int] = (18, 7),
    moves: tuple[tuple[float, float, float], ...] = (
        (0.3, 0.05, 0.03),
        (0.6, 0.06, 0.04),
        (0.85, 0.04, 0.03),
    ),
    fd_step: float = 1e-6,
) -> Case:
    """NACA 0012: camber through pilot points, area and trailing-edge angle held.

    ``moves`` are ``(chord station, upper Δy, lower Δy)``: the mean line rises and the section
    thickens there, which alone would add area and open the trailing-edge wedge.  The wedge
    angle is measured between the trailing-edge vertices and the vertices at 91 % chord.
    """
    import shapeparam as sp
    from shapeparam.constraints.angle import Angle
    from shapeparam.constraints.area import EnclosedArea

    foil = sp.airfoil.naca4("0012", n=n)
    k = int(np.sum(foil.points[foil.sections["upper"], 0] > 0.92))  # last ~8 % of the chord
    models = []
    for constrained in (True, False):
        model = sp.ShapeModel(
            foil, sp.Lattice.around(foil, shape=lattice), energy="elastic", tol=1e-13
        )
        if constrained:
            model.add(EnclosedArea.of(foil), name="area")
            model.add(Angle((0, k), (n - 1, n - 1 - k)), name="te-angle")
        model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
        model.add(sp.PilotPoint(0), name="te-upper")
        for x, _, _ in moves:
            iu, il = sp.airfoil.station(foil, x)
            model.add(sp.PilotPoint(iu, components="y"), name=f"up{int(100 * x)}")
            model.add(sp.PilotPoint(il, components="y"), name=f"lo{int(100 * x)}")
        models.append(model)
    model, free = models
    targets = {}
    for x, du, dl in moves:
        iu, il = sp.airfoil.station(foil, x)
        targets[f"up{int(100 * x)}"] = foil.points[iu, 1] + du
        targets[f"lo{int(100 * x)}"] = foil.points[il, 1] + dl
    A0 = float(model.targets["area"][0])
    W0 = float(model.targets["te-angle"][0])
    res, secs = _solve_timed(model, targets)
    _solve_timed(free, targets)
    area_p, angle_p = model["area"], model["te-angle"]
    free_area = float(area_p.value(free.points[area_p.vertices])[0])
    free_angle = float(angle_p.value(free.points[angle_p.vertices])[0])
    t0 = time.perf_counter()
    S = model.sensitivities()
    sens_s = time.perf_counter() - t0
    fd_err = _fd_check(model, S, fd_step)
    numbers = _result_numbers(res, secs)
    numbers.update(
        n_points=n,
        lattice=list(lattice),
        moves=[list(m) for m in moves],
        wedge_vertices=k,
        rest_area=A0,
        area=float(res.values["area"][0]),
        area_relative_error=abs(float(res.values["area"][0]) - A0) / A0,
        unconstrained_area_change=(free_area - A0) / A0,
        rest_te_angle_deg=float(np.degrees(W0)),
        te_angle_deg=float(np.degrees(res.values["te-angle"][0])),
        te_angle_relative_error=abs(float(res.values["te-angle"][0]) - W0) / W0,
        unconstrained_te_angle_deg=float(np.degrees(free_angle)),
        sensitivities_s=sens_s,
        sensitivity_fd_max_relative_error=fd_err,
        mean_camber_change=float(np.mean([(du + dl) / 2 for _, du, dl in moves])),
        mean_thickness_change=float(np.mean([du - dl for _, du, dl in moves])),
    )
    return Case(
        "airfoil",
        "NACA 0012: camber changes, area and trailing-edge angle held",
        model,
        free,
        numbers,
    )


def _fd_check(model: Any, S: np.ndarray, h: float) -> float:
    """Largest relative difference between ``dT/dX`` and central differences of re-solves."""
    base = model.targets
    worst = 0.0
    for name, sl in model.slices().items():
        for j in range(sl.stop - sl.start):
            pts = []
            for sign in (1, -1):
                t = dict(base)
                t[name] = base[name].copy()
                t[name][j] += sign * h
                pts.append(model.solve(t).points)
            fd = (pts[0] - pts[1]).reshape(-1) / (2 * h)
            col = S[:, sl.start + j]
            worst = max(worst, float(np.abs(fd - col).max() / max(np.abs(col).max(), 1e-300)))
    model.solve(base)
    return worst


# ---------------------------------------------------------------------- (c) wing
def lofted_wing(
    n_section: int = 41,
    n_span: int = 13,
    span: float = 3.0,
    taper: float = 0.6,
    sweep_deg: float = 20.0,
) -> Any:
    """A closed, swept, tapered NACA 0012 wing: lofted sections plus flat root and tip caps.

    Returns a :class:`~shapeparam.geometry.Geometry` with sections ``"s0"`` ... and metadata
    ``leading_edge`` (the leading-edge vertex of every section, root to tip).
    """
    import shapeparam as sp

    foil = sp.airfoil.naca4("0012", n=n_section)
    xy = foil.points
    le = foil.nearest((0, 0))
    eta = np.linspace(0.0, 1.0, n_span)
    chord = 1.0 - (1.0 - taper) * eta
    x_le = eta * span * np.tan(np.radians(sweep_deg))
    pts = [
        np.c_[x_le[s] + chord[s] * xy[:, 0], np.full(n_section, span * eta[s]), chord[s] * xy[:, 1]]
        for s in range(n_span)
    ]
    P = np.vstack(pts)
    faces = []
    for s in range(n_span - 1):
        a, b = s * n_section, (s + 1) * n_section
        for i in range(n_section):
            j = (i + 1) % n_section
            faces += [[a + i, b + i, a + j], [a + j, b + i, b + j]]
    centres = []
    for s, flip in ((0, False), (n_span - 1, True)):
        c = P.shape[0] + len(centres)
        centres.append(pts[s].mean(axis=0))
        base = s * n_section
        for i in range(n_section):
            j = (i + 1) % n_section
            tri = [c, base + i, base + j]
            faces.append(tri[::-1] if flip else tri)
    P = np.vstack([P, np.array(centres)])
    sections = {f"s{s}": np.arange(s * n_section, (s + 1) * n_section) for s in range(n_span)}
    return sp.Geometry(
        P,
        faces=np.array(faces),
        sections=sections,
        name="wing",
        metadata={
            "leading_edge": [s * n_section + le for s in range(n_span)],
            "span": span,
            "chord": chord.tolist(),
        },
    )


def wing_case(
    lattice: tuple[int, int, int] = (5, 8, 4), lift: float = 0.12, *, wing: Any = None
) -> Case:
    """The leading edge stays straight while a mid-span upper-surface point is pulled up.

    The root section is fixed and the tip free: the wing bends like a cantilever.  Without the
    collinearity the leading edge bows; with it, it stays a straight line (which may turn
    about the root).
    """
    import shapeparam as sp
    from shapeparam.constraints.collinear import Collinearity

    wing = lofted_wing() if wing is None else wing
    le = np.asarray(wing.metadata["leading_edge"])
    mid = len(le) // 2
    sec = wing.sections[f"s{mid}"]
    P = wing.points[sec]
    x_le, c = P[:, 0].min(), np.ptp(P[:, 0])
    upper = sec[(P[:, 2] > 0)]
    pilot = int(upper[np.argmin(np.abs(wing.points[upper, 0] - (x_le + 0.15 * c)))])
    target = wing.points[pilot] + np.array([0.0, 0.0, lift])
    models = []
    for constrained in (True, False):
        model = sp.ShapeModel(
            wing, sp.Lattice.around(wing, shape=lattice, padding=0.1), energy="elastic"
        )
        if constrained:
            model.add(Collinearity(le), name="le-straight", target=0.0)
        model.add(sp.FixedRegion(wing.sections["s0"]), name="root")
        model.add(sp.PilotPoint(pilot), name="pull")
        models.append(model)
    model, free = models
    res, secs = _solve_timed(model, {"pull": target})
    _solve_timed(free, {"pull": target})
    numbers = _result_numbers(res, secs)
    numbers.update(
        n_points=wing.n_points,
        n_faces=len(wing.faces),
        lattice=list(lattice),
        lift=lift,
        pilot_vertex=pilot,
        leading_edge_vertices=le.tolist(),
        le_max_offset=_line_offset(res.points[le]),
        unconstrained_le_max_offset=_line_offset(free.points[le]),
        max_displacement=float(np.abs(res.points - wing.points).max()),
    )
    return Case(
        "wing", "wing: leading edge kept straight while mid-span pulls up", model, free, numbers
    )


def _line_offset(points: np.ndarray) -> float:
    """Largest distance of ``points`` from the line through the first and the last."""
    e = points[-1] - points[0]
    e = e / np.linalg.norm(e)
    d = points - points[0]
    return float(np.linalg.norm(d - np.outer(d @ e, e), axis=1).max())


def run_all(quick: bool = False) -> list[Case]:
    """The three demonstrations (``quick``: smaller meshes and lattices, for a smoke test)."""
    if quick:
        return [
            volume_case(subdivisions=2, lattice=(4, 4, 4)),
            airfoil_case(n=81, lattice=(10, 5)),
            wing_case(lattice=(4, 5, 3), wing=lofted_wing(n_section=21, n_span=7)),
        ]
    return [volume_case(), airfoil_case(), wing_case()]

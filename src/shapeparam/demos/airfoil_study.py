r"""The paper's Fig. 3–7 study: one constrained airfoil deformation, three energies, two lattices.

NACA 0012; the upper-surface pilot point at 40 % chord is moved up while the leading edge, the
trailing edge and the lower-surface point at 40 % chord are pinned.  The same parameters are
solved with the least-squares (Eq. 3), lattice Laplacian (Eq. 9–10) and elastic (Eq. 11–13)
energies on a coarse and a fine lattice.

Two measures make the paper's qualitative claims quantitative:

*resolution sensitivity*
    ``‖u_fine − u_coarse‖ / ‖u_fine‖`` over the surface displacements ``u``: how much the result
    changes when only the hidden lattice is refined (paper: strong for least-squares, Fig. 3;
    hardly any for the Laplacian, Fig. 5).
*far field*
    the largest surface displacement farther than 0.3 chords from the moved pilot point, as a
    fraction of the pilot point's move: smaller is more local (paper: the elastic deformation is
    more local than the Laplacian one, Fig. 6–7).  The mean displacement over the surface, also
    as a fraction of the move, is reported beside it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..airfoil import naca4, station
from ..constraints.linear import PilotPoint
from ..core.model import ShapeModel
from ..geometry import Geometry
from ..lattice.lattice import Lattice

__all__ = [
    "ENERGIES",
    "FAR_RADIUS",
    "Study",
    "StudyCase",
    "far_field",
    "resolution_change",
    "run_study",
]

#: radius (chords) beyond which a displacement counts as far field
FAR_RADIUS = 0.3

#: energy name -> paper figure
ENERGIES: dict[str, str] = {"least-squares": "Fig. 3", "laplacian": "Fig. 5", "elastic": "Fig. 6"}


@dataclass
class StudyCase:
    """One energy on one lattice.

    Attributes
    ----------
    energy : str
    lattice_shape : tuple of int
    model : ShapeModel
        Solved; ``model.points`` is the deformed airfoil, ``model.D`` the lattice displacement.
    setup_s, solve_s : float
        Seconds for set-up (embedding, energy, factorization) and for one deformation.
    max_residual, energy_value : float
    far_field, mean_displacement : float
        Locality measures, as fractions of the pilot point's move (see the module docstring).
    """

    energy: str
    lattice_shape: tuple[int, ...]
    model: ShapeModel
    setup_s: float
    solve_s: float
    max_residual: float
    energy_value: float
    far_field: float
    mean_displacement: float

    @property
    def displacement(self) -> NDArray:
        """Surface displacements ``(n, 2)``."""
        return self.model.points - self.model.geometry.points


@dataclass
class Study:
    """All cases plus the inputs that define them."""

    airfoil: Geometry
    moved_vertex: int
    pinned_vertices: list[int]
    lift: float
    shapes: dict[str, tuple[int, ...]]
    cases: dict[tuple[str, str], StudyCase] = field(default_factory=dict)

    def case(self, energy: str, resolution: str) -> StudyCase:
        """The case for ``energy`` on the ``"coarse"`` or ``"fine"`` lattice."""
        return self.cases[(energy, resolution)]

    def resolution_changes(self) -> dict[str, float]:
        """Per energy: relative change of the surface displacement from coarse to fine."""
        return {
            e: resolution_change(
                self.case(e, "coarse").displacement, self.case(e, "fine").displacement
            )
            for e in ENERGIES
        }

    def summary(self) -> dict[str, Any]:
        """JSON-able numbers for the report."""
        rows = []
        for (e, res), c in self.cases.items():
            rows.append(
                {
                    "energy": e,
                    "lattice": res,
                    "shape": list(c.lattice_shape),
                    "setup_s": c.setup_s,
                    "solve_s": c.solve_s,
                    "max_residual": c.max_residual,
                    "energy_value": c.energy_value,
                    "far_field": c.far_field,
                    "mean_displacement": c.mean_displacement,
                }
            )
        return {
            "airfoil": self.airfoil.name,
            "n_points": self.airfoil.n_points,
            "moved_vertex": self.moved_vertex,
            "pinned_vertices": self.pinned_vertices,
            "lift": self.lift,
            "lattices": {k: list(v) for k, v in self.shapes.items()},
            "cases": rows,
            "resolution_change": self.resolution_changes(),
        }


def resolution_change(u_coarse: NDArray, u_fine: NDArray) -> float:
    """``‖u_fine − u_coarse‖ / ‖u_fine‖`` (Frobenius norms of ``(n, d)`` displacements)."""
    return float(np.linalg.norm(u_fine - u_coarse) / np.linalg.norm(u_fine))


def far_field(
    points: NDArray, displacement: NDArray, center: NDArray, *, radius: float = FAR_RADIUS
) -> float:
    """Largest ``|u_i|`` over the points farther than ``radius`` from ``center``."""
    mag = np.linalg.norm(displacement, axis=1)
    far = np.linalg.norm(points - center, axis=1) > radius
    return float(mag[far].max()) if far.any() else 0.0


def run_study(
    *,
    n_points: int = 201,
    coarse: tuple[int, int] = (6, 4),
    fine: tuple[int, int] = (18, 10),
    lift: float = 0.05,
    station_x: float = 0.4,
    padding: float = 0.15,
    energies: tuple[str, ...] = tuple(ENERGIES),
) -> Study:
    """Solve the Fig. 3–7 problem for each energy on both lattices.

    Parameters
    ----------
    n_points : int
        Airfoil vertices.
    coarse, fine : (int, int)
        Lattice control points per axis.
    lift : float
        Upward displacement of the moved pilot point, in chords.
    station_x : float
        Chord station of the moved (upper) and the pinned (lower) pilot points.
    padding : float
        Lattice padding around the airfoil, as a fraction of the chord.

    Returns
    -------
    Study
    """
    foil = naca4("0012", n=n_points)
    up, lo = station(foil, station_x)
    le = int(foil.metadata["leading_edge"])
    te = 0  # upper trailing-edge vertex
    te_low = foil.n_points - 1
    study = Study(foil, up, [le, te, te_low, lo], lift, {"coarse": coarse, "fine": fine})
    for resolution, shape in (("coarse", coarse), ("fine", fine)):
        for energy in energies:
            t0 = time.perf_counter()
            lattice = Lattice.around(foil, shape=shape, padding=padding)
            model = ShapeModel(foil, lattice, energy=energy)
            for name, v in (("le", le), ("te", te), ("te-lower", te_low), ("lower", lo)):
                model.add(PilotPoint(v), name=name)
            top = model.add(PilotPoint(up, components="y"), name="top")
            model.prepare()  # set-up: basis rows, energy, factorization
            t1 = time.perf_counter()
            res = model.solve({top: foil.points[up, 1] + lift})
            t2 = time.perf_counter()
            study.cases[(energy, resolution)] = StudyCase(
                energy=energy,
                lattice_shape=tuple(shape),
                model=model,
                setup_s=t1 - t0,
                solve_s=t2 - t1,
                max_residual=res.max_residual,
                energy_value=res.energy,
                far_field=far_field(foil.points, res.points - foil.points, foil.points[up]) / lift,
                mean_displacement=float(
                    np.linalg.norm(res.points - foil.points, axis=1).mean() / lift
                ),
            )
    return study

r"""A shapeparam parameterization of an extruded 2D airfoil mesh, and the gradient chain.

The wall of a 2D OpenFOAM mesh (one cell layer in z) is the airfoil loop twice, at the front
and the back plane.  The shape model lives on the front loop in the plane (a 2D lattice, 2D
shape parameters); the volume mesh is a point set of the same deformation, moved in ``x, y``
only (:class:`~shapeparam.volume.deform.MeshDeformation` with ``coordinates=(0, 1)``).

The chain from OpenFOAM's wall-point sensitivities ``dJ/dx`` to the design variables:

.. math::

    \frac{dJ}{dX} = \left(\frac{dD}{dX}\right)^{\mathsf T} W_{\text{mesh}}^{\mathsf T}
    \frac{\partial J}{\partial x},

with ``W_mesh`` the mesh points' lattice basis (:meth:`MeshDeformation.apply_transpose`) and
``dD/dX`` the model's exact gain (:meth:`ShapeModel.gain`, through the implicit-function
theorem when the area constraint makes the solve nonlinear).  Both z-planes' points move with
their ``(x, y)``, so their sensitivities add up.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

import shapeparam as sp
from shapeparam.errors import InputError
from shapeparam.io.volume_mesh import VolumeMesh
from shapeparam.volume.check import deform_checked
from shapeparam.volume.deform import MeshDeformation

__all__ = ["AirfoilMeshParameterization", "wall_loop"]


def wall_loop(mesh: VolumeMesh, patches: Sequence[str]) -> NDArray:
    """The wall points of the front plane (smallest z) in loop order around the airfoil.

    Returns
    -------
    (k,) int ndarray
        Mesh point indices, counter-clockwise from the trailing edge.
    """
    idx = np.unique(np.concatenate([mesh.marker_points(p) for p in patches]))
    z = mesh.points[idx, 2]
    front = idx[np.abs(z - z.min()) <= 1e-9 * max(1.0, abs(z.min()))]
    xy = mesh.points[front, :2]
    centre = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
    ang = np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0])
    start = np.argmax(xy[:, 0])
    ang = np.mod(ang - ang[start], 2 * np.pi)
    return front[np.argsort(ang, kind="stable")]


class AirfoilMeshParameterization:
    """Pilot points on an airfoil wall, its area held, the volume mesh carried along.

    Parameters
    ----------
    mesh : VolumeMesh
        The baseline OpenFOAM mesh (extruded 2D).
    wall_patches : sequence of str
    stations : sequence of float
        Chord stations (fractions of the chord) of the design pilot points, one on the upper
        and one on the lower side at each; their ``y`` is a design variable.
    lattice_shape : (int, int)
    padding : float
        Lattice margin (fraction of the chord); room for the frozen outer layers.
    hold_area : bool
        Hold the enclosed area (the 2D volume) at its baseline value inside the
        parameterization.
    energy : str
    freeze_layers : int
    volume : {"lattice", "laplace"}
        How the volume mesh follows the wall: moved by the lattice (default), or by OpenFOAM's
        ``displacementLaplacian`` from the lattice's wall motion
        (:func:`.motion.laplacian_points`) — the interior motion OpenFOAM's E-SI
        sensitivities assume.  The wall, and so the chain, is the same either way.

    Attributes
    ----------
    model : ShapeModel
        On the front wall loop (2D).
    loop : (k,) int ndarray
        Mesh indices of the loop's points.
    design : list of ParameterHandle
        The design pilot points (upper then lower, by station).
    """

    def __init__(
        self,
        mesh: VolumeMesh,
        wall_patches: Sequence[str],
        *,
        stations: Sequence[float] = (0.1, 0.3, 0.5, 0.7),
        lattice_shape: tuple[int, int] = (12, 8),
        padding: float = 0.5,
        hold_area: bool = True,
        energy: str = "elastic",
        freeze_layers: int = 2,
        volume: str = "lattice",
    ) -> None:
        if volume not in ("lattice", "laplace"):
            raise InputError(f"`volume` must be 'lattice' or 'laplace', got {volume!r}")
        self.volume = volume
        self.mesh = mesh
        self.wall_patches = list(wall_patches)
        self.loop = wall_loop(mesh, self.wall_patches)
        xy = mesh.points[self.loop, :2]
        self.geometry = sp.Geometry(xy, closed=True, name="wall")
        self.lattice = sp.Lattice.around(self.geometry, shape=lattice_shape, padding=padding)
        self.model = sp.ShapeModel(self.geometry, deformer=self.lattice, energy=energy)
        chord = float(xy[:, 0].max() - xy[:, 0].min())
        x0 = float(xy[:, 0].min())
        le = int(np.argmin(xy[:, 0]))
        te = int(np.argmax(xy[:, 0]))
        self.model.add(sp.PilotPoint([le], name="le"))
        self.model.add(sp.PilotPoint([te], name="te"))
        self.design = []
        for side, sign in (("upper", 1.0), ("lower", -1.0)):
            for s in stations:
                target = (x0 + s * chord, sign * 0.06 * chord)
                v = int(np.argmin(np.linalg.norm(xy - target, axis=1)))
                if np.sign(xy[v, 1]) != sign:
                    raise InputError(f"no {side} wall point near station {s}")
                self.design.append(
                    self.model.add(sp.PilotPoint([v], components="y", name=f"{side}-{s:g}"))
                )
        if hold_area:
            self.area = self.model.add(sp.EnclosedArea(np.arange(len(self.loop)), name="area"))
        else:
            self.area = None
        self.baseline = {h.name: float(self.model.targets[h.name][0]) for h in self.design}
        self.baseline_area = None if self.area is None else float(self.model.targets["area"][0])
        self.md = MeshDeformation(
            self.lattice, mesh, coordinates=(0, 1), freeze_layers=freeze_layers
        )
        self.md.check_surface(xy)
        # every wall point (both planes) -> its place in the loop, by its (x, y)
        from scipy.spatial import cKDTree

        self.wall = np.unique(np.concatenate([mesh.marker_points(p) for p in self.wall_patches]))
        dist, pos = cKDTree(xy).query(mesh.points[self.wall, :2])
        if dist.max() > 1e-9 * chord:
            i = int(self.wall[np.argmax(dist)])
            raise InputError(
                f"wall point {i} has no partner on the front plane: the mesh is not "
                "an extrusion of a 2D mesh"
            )
        self._loop_of_wall = pos

    @property
    def n_design(self) -> int:
        """Number of design variables."""
        return len(self.design)

    @property
    def labels(self) -> list[str]:
        """Design variable names."""
        return [h.name for h in self.design]

    def solve(self, x: ArrayLike, *, allow_inverted: bool = False):
        """Deform for design variables ``x`` (pilot-point ``y`` offsets from the baseline).

        Returns
        -------
        mesh : VolumeMesh
            The deformed volume mesh (quality checked).
        result : SolveResult
        report : QualityReport
        """
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.n_design,):
            raise InputError(f"`x` must have {self.n_design} entries, got shape {x.shape}")
        targets = {h: self.baseline[h.name] + xi for h, xi in zip(self.design, x)}
        res = self.model.solve(targets)
        mesh, report = deform_checked(self.md, res.D, allow_inverted=allow_inverted)
        if self.volume == "laplace":
            mesh, report = self._laplace(mesh, report, allow_inverted)
        return mesh, res, report

    def _laplace(self, moved: VolumeMesh, report, allow_inverted: bool):
        """The volume re-moved by OpenFOAM's Laplacian from the lattice's wall motion."""
        from shapeparam.errors import MeshQualityError
        from shapeparam.volume.check import QualityReport
        from shapeparam.volume.quality import mesh_quality

        from .motion import laplacian_points

        pts = laplacian_points(self.mesh, moved.points, self.wall_patches)
        mesh = self.mesh.with_points(pts)
        after = mesh_quality(mesh)
        report = QualityReport(report.before, after, report.fold)
        if after.n_inverted > report.before.n_inverted and not allow_inverted:
            raise MeshQualityError(
                f"the Laplacian volume motion inverts {after.n_inverted - report.before.n_inverted}"
                f" cell(s) of the {after.n_cells}; nothing was written",
                report=report,
            )
        return mesh, report

    def gradient(self, dJ_dx: ArrayLike, surface_points: ArrayLike) -> NDArray:
        """Design gradient ``dJ/dX`` ``(n_design,)`` from wall-point sensitivities.

        Parameters
        ----------
        dJ_dx : (k, 3) array_like
            ``dJ/dx`` on the mesh points ``surface_points``.
        surface_points : (k,) array_like of int
            Wall points of the mesh.

        Notes
        -----
        The wall is a point set of the deformation: its rows of the mesh basis are the model's
        surface basis, so :meth:`ShapeModel.vjp` on the summed planes is the exact chain.
        """
        idx = np.asarray(surface_points, dtype=np.int64)
        G = np.asarray(dJ_dx, dtype=np.float64)
        if G.shape != (idx.shape[0], 3):
            raise InputError(f"`dJ_dx` must have shape {(idx.shape[0], 3)}, got {G.shape}")
        where = np.searchsorted(self.wall, idx)
        if (where >= self.wall.size).any() or (
            self.wall[np.minimum(where, self.wall.size - 1)] != idx
        ).any():
            raise InputError("`surface_points` must be wall points of the mesh")
        G2 = np.zeros((len(self.loop), 2))
        np.add.at(G2, self._loop_of_wall[where], G[:, :2])  # both planes move together
        return self.model.vjp(G2, self.design)

    def area_value(self, points2d: ArrayLike | None = None) -> float:
        """Enclosed area of the wall loop (shoelace)."""
        p = self.geometry.points if points2d is None else np.asarray(points2d)
        x, y = p[:, 0], p[:, 1]
        return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))

"""Meshes for the NACA 0012 cases: the tutorial's own, or a small O-grid made in code.

The tutorial mesh (``resources/meshes/naca0012`` of ``openfoam-examples``: 37,800 hexahedra,
76,806 points, farfield at 15 chords) is what the reference runs use.  Tests and ``--quick``
runs use :func:`naca0012_ogrid`: an O-grid around the same unit-chord NACA 0012 with the same
patch names (``frontBack`` empty, ``inlet`` farfield, ``pressure`` and ``suction`` walls) and
the same span (z from 0 to 1), so the tutorial's boundary conditions apply unchanged.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from shapeparam.airfoil import naca4
from shapeparam.errors import InputError
from shapeparam.io.volume_mesh import CellBlock, VolumeMesh
from shapeparam.volume.build import polymesh_from_elements, structured_hex_mesh

from .env import tutorials_dir

__all__ = ["PATCH_TYPES", "naca0012_ogrid", "tutorial_mesh_dir", "write_ogrid_case_mesh"]

#: OpenFOAM patch types of the NACA 0012 meshes, in the tutorial's patch order
PATCH_TYPES = {"frontBack": "empty", "inlet": "patch", "pressure": "wall", "suction": "wall"}


def tutorial_mesh_dir() -> Path | None:
    """``resources/meshes/naca0012/polyMesh`` of the installed tutorials, or ``None``."""
    root = tutorials_dir()
    if root is None:
        return None
    d = root / "incompressible" / "adjointOptimisationFoam" / "resources" / "meshes" / "naca0012"
    return d / "polyMesh" if (d / "polyMesh").is_dir() else None


def naca0012_ogrid(
    n_around: int = 96, n_radial: int = 32, *, radius: float = 15.0, first_height: float = 4e-3
) -> VolumeMesh:
    """An O-grid of hexahedra around a NACA 0012 (unit chord, closed trailing edge).

    Parameters
    ----------
    n_around : int
        Points around the airfoil (cells around = points, the grid is periodic).
    n_radial : int
        Points from the wall to the farfield.
    radius : float
        Farfield radius about mid-chord.
    first_height : float
        Height of the first cell layer on the wall (geometric growth outward).

    Returns
    -------
    VolumeMesh
        ``2 * n_around * n_radial`` points (z = 0 and 1), markers ``frontBack``, ``inlet``,
        ``pressure`` (lower side), ``suction`` (upper side).
    """
    foil = naca4("0012", n=n_around + 1, closed_te=True).points[:-1][::-1]  # clockwise
    m = n_radial - 1
    span = radius - 0.5

    def total(r):
        return first_height * (r**m - 1) / (r - 1) - span

    if n_around < 8 or n_radial < 3:
        raise InputError(
            f"an O-grid needs n_around >= 8 and n_radial >= 3, got {n_around}, {n_radial}"
        )
    if total(4.0) < 0:
        raise InputError(
            f"{n_radial} radial points cannot reach radius {radius} from a first "
            f"layer of {first_height} (growth ratio above 4); use more points"
        )
    ratio = brentq(total, 1.0 + 1e-9, 4.0)
    heights = first_height * ratio ** np.arange(m)
    # march outward along smoothed normals (near-orthogonal layers), smoothing each layer a
    # little along itself so that the point clustering relaxes with the distance
    layers = [foil]
    for j, h in enumerate(heights):
        P = layers[-1]
        t = np.roll(P, -1, axis=0) - np.roll(P, 1, axis=0)
        n = np.column_stack([-t[:, 1], t[:, 0]])
        n /= np.linalg.norm(n, axis=1)[:, None]
        for _ in range(4):
            n = n + 0.5 * (np.roll(n, 1, axis=0) + np.roll(n, -1, axis=0))
            n /= np.linalg.norm(n, axis=1)[:, None]
        Q = P + h * n
        w = min(0.5, 0.02 * (j + 1))
        Q = (1 - w) * Q + 0.5 * w * (np.roll(Q, 1, axis=0) + np.roll(Q, -1, axis=0))
        layers.append(Q)
    xy = np.stack(layers, axis=1)  # (ni, nj, 2)
    grid = np.empty((n_around, n_radial, 2, 3))
    grid[..., :2] = xy[:, :, None, :]
    grid[..., 0, 2], grid[..., 1, 2] = 0.0, 1.0
    block = structured_hex_mesh(grid, periodic_i=True)
    wall = block.markers["jmin"][0].connectivity
    y_mid = block.points[wall][:, :, 1].mean(axis=1)
    front = np.vstack(
        [block.markers["kmin"][0].connectivity, block.markers["kmax"][0].connectivity]
    )
    markers = {
        "frontBack": (CellBlock("quad", front),),
        "inlet": block.markers["jmax"],
        "pressure": (CellBlock("quad", wall[y_mid < 0]),),
        "suction": (CellBlock("quad", wall[y_mid >= 0]),),
    }
    return VolumeMesh(block.points, block.cells, markers)


def write_ogrid_case_mesh(case: Path, **kwargs) -> Path:
    """Write :func:`naca0012_ogrid` as ``case/constant/polyMesh``; returns that directory."""
    return polymesh_from_elements(case, naca0012_ogrid(**kwargs), PATCH_TYPES)

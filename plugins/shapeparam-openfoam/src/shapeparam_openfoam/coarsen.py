"""Coarsened copies of the tutorial's NACA 0012 mesh, by subsampling its grid lines.

The tutorial mesh (``resources/meshes/naca0012``: 37,800 hexahedra, one cell layer in z) is a
single structured C-grid of 701 x 55 points whose wake cut is merged: the grid line ``j = 0``
runs along the lower wake from the outflow to the trailing edge, around the airfoil (pressure
side, leading edge, suction side) and back along the same wake points to the outflow; ``j``
grows outward to the farfield (patch ``inlet``, which also closes the outflow).  The file does
not say so; :func:`cgrid_structure` recovers the ``(i, j)`` numbering from the cells alone
(walking from the wall outward, one quad at a time) and checks that every cell was visited once.

:func:`coarsen_cgrid` keeps a subset of the ``i`` and ``j`` lines (the boundaries and the wall's
ends always, the rest evenly spaced in index, mirrored about the leading edge), so the coarse
points are points of the tutorial mesh, the clustering of the lines is the tutorial's, and the
patches (``frontBack``, ``inlet``, ``pressure``, ``suction``) are kept.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from shapeparam.errors import InputError
from shapeparam.io.volume_mesh import CellBlock, VolumeMesh
from shapeparam.volume.build import polymesh_from_elements

from .mesh import PATCH_TYPES

__all__ = ["CGrid", "cgrid_structure", "coarsen_cgrid", "write_coarse_tutorial_mesh"]

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class CGrid:
    """The structured numbering of a merged-wake C-grid.

    Attributes
    ----------
    front : (ni, nj) int ndarray
        Mesh point index of grid point ``(i, j)`` on the front plane (smallest z); the wake
        points appear twice in row ``j = 0`` (``i`` and ``ni - 1 - i``).
    back : (ni, nj) int ndarray
        Its partner on the back plane (same x, y).
    wall : (int, int)
        ``i`` of the trailing edge at the start and at the end of the wall on ``j = 0``.
    """

    front: NDArray
    back: NDArray
    wall: tuple[int, int]

    @property
    def shape(self) -> tuple[int, int]:
        """``(ni, nj)``."""
        return self.front.shape  # type: ignore[return-value]


def _front_quads(mesh: VolumeMesh) -> tuple[NDArray, NDArray]:
    topo = mesh.topology
    if topo is None or "frontBack" not in topo.patches:
        raise InputError(
            f"{mesh.source}: not an extruded 2D OpenFOAM mesh (no frontBack patch); patches: "
            f"{', '.join(mesh.marker_names)}"
        )
    faces = topo.patch_faces("frontBack")
    sizes = topo.face_sizes()[faces]
    if (sizes != 4).any():
        raise InputError(f"{mesh.source}: frontBack has faces that are not quads")
    q = topo.face_points[topo.face_offsets[faces][:, None] + np.arange(4)]
    z = mesh.points[q[:, 0], 2]
    zmin = z.min()
    front = q[np.abs(z - zmin) <= 1e-9 * max(1.0, abs(zmin))]
    back = q[np.abs(z - zmin) > 1e-9 * max(1.0, abs(zmin))]
    return front, back


def cgrid_structure(mesh: VolumeMesh, wall_patches=("pressure", "suction")) -> CGrid:
    """Recover the C-grid numbering of an extruded 2D airfoil mesh.

    Parameters
    ----------
    mesh : VolumeMesh
        An OpenFOAM mesh (:func:`shapeparam.io.foam.read_polymesh`).
    wall_patches : sequence of str

    Returns
    -------
    CGrid

    Raises
    ------
    InputError
        The mesh is not a single merged-wake C-grid (the first place where it is not is named).
    """
    pts = np.asarray(mesh.points)
    quads, back_quads = _front_quads(mesh)
    n_q = quads.shape[0]
    # directed edge (a, b) -> the quad holding it in that direction (orientation is shared)
    nxt = np.roll(quads, -1, axis=1)
    key = quads.astype(np.int64) * pts.shape[0] + nxt
    order = np.argsort(key.ravel())
    skeys = key.ravel()[order]
    if (np.diff(skeys) == 0).any():
        raise InputError(f"{mesh.source}: a directed edge belongs to two front quads")

    def quad_of(a: NDArray, b: NDArray) -> NDArray:
        k = a.astype(np.int64) * pts.shape[0] + b
        pos = np.searchsorted(skeys, k)
        pos = np.minimum(pos, skeys.size - 1)
        hit = skeys[pos] == k
        return np.where(hit, order[pos] // 4, -1)

    # the wall loop on the front plane, from the trailing edge along the pressure side
    wall = np.unique(np.concatenate([mesh.marker_points(p) for p in wall_patches]))
    fset = np.unique(quads)
    wall = np.intersect1d(wall, fset)
    te = int(wall[np.argmax(pts[wall, 0])])
    edges = np.concatenate([quads[:, [0, 1]], quads[:, [1, 2]], quads[:, [2, 3]], quads[:, [3, 0]]])
    und = np.sort(edges, axis=1)
    u, cnt = np.unique(und, axis=0, return_counts=True)
    is_wall = np.isin(u, wall).all(axis=1) & (cnt == 1)
    nbr: dict[int, list[int]] = {}
    for a, b in u[is_wall]:
        nbr.setdefault(int(a), []).append(int(b))
        nbr.setdefault(int(b), []).append(int(a))
    if len(nbr.get(te, [])) != 2:
        raise InputError(f"{mesh.source}: the trailing-edge point {te} is not on a closed wall")
    start = min(nbr[te], key=lambda v: pts[v, 1])  # the pressure (lower) side first
    loop = [te, start]
    while loop[-1] != te:
        a, b = nbr[loop[-1]]
        loop.append(b if a == loop[-2] else a)
        if len(loop) > wall.size + 1:
            raise InputError(f"{mesh.source}: the wall is not one closed loop")
    # the wake: from the trailing edge along internal edges that stay on its line
    adj: dict[int, set[int]] = {}
    for a, b in u:
        adj.setdefault(int(a), set()).add(int(b))
        adj.setdefault(int(b), set()).add(int(a))
    tol = 1e-9 * float(np.ptp(pts[:, 0]))
    wake = [te]
    while True:
        here = wake[-1]
        cand = [
            v
            for v in adj[here]
            if abs(pts[v, 1] - pts[te, 1]) <= tol and pts[v, 0] > pts[here, 0] and v not in wall
        ]
        if not cand:
            break
        wake.append(min(cand, key=lambda v: pts[v, 0]))
    nw = len(wake) - 1
    if nw == 0:
        raise InputError(
            f"{mesh.source}: no wake line leaves the trailing edge (point {te}): not a C-grid"
        )
    row = np.array(wake[:0:-1] + loop + wake[1:], dtype=np.int64)
    # orientation: the wall's quad holds the edge (row[i], row[i+1]) in this direction
    i0 = nw
    direct = quad_of(row[i0 : i0 + 1], row[i0 + 1 : i0 + 2])[0] >= 0
    rows = [row]
    used = np.zeros(n_q, dtype=bool)
    while True:
        a, b = (row[:-1], row[1:]) if direct else (row[1:], row[:-1])
        q = quad_of(a, b)
        if (q < 0).all():
            break
        if (q < 0).any():
            i = int(np.flatnonzero(q < 0)[0])
            raise InputError(
                f"{mesh.source}: not a structured C-grid: grid line j={len(rows) - 1} ends "
                f"at i={i} (point {int(row[i])})"
            )
        if used[q].any():
            raise InputError(f"{mesh.source}: a cell was reached twice (not a C-grid)")
        used[q] = True
        Q = quads[q]
        # position of a in each quad; the next row: the points after b (for a) ...
        pos_a = np.argmax(Q == a[:, None], axis=1)
        r = np.arange(Q.shape[0])
        opp_b = Q[r, (pos_a + 2) % 4]  # adjacent to b
        opp_a = Q[r, (pos_a + 3) % 4]  # adjacent to a
        lo, hi = (opp_a, opp_b) if direct else (opp_b, opp_a)
        if (lo[1:] != hi[:-1]).any():
            i = int(np.flatnonzero(lo[1:] != hi[:-1])[0]) + 1
            raise InputError(f"{mesh.source}: not a C-grid at j={len(rows)}, i={i}")
        row = np.concatenate([lo, hi[-1:]])
        rows.append(row)
    if not used.all():
        raise InputError(
            f"{mesh.source}: {int((~used).sum())} of {n_q} cells are not in the C-grid "
            "grown from the wall"
        )
    front = np.stack(rows, axis=1)
    # back-plane partners by (x, y)
    bpts = np.unique(back_quads)
    from scipy.spatial import cKDTree

    dist, pos = cKDTree(pts[bpts, :2]).query(pts[front.ravel(), :2])
    if dist.max() > tol:
        raise InputError(f"{mesh.source}: the back plane is not a copy of the front plane")
    back = bpts[pos].reshape(front.shape)
    return CGrid(front, back, (nw, nw + len(loop) - 1))


def _even(lo: int, hi: int, n: int) -> NDArray:
    """``n + 1`` distinct integers from ``lo`` to ``hi`` inclusive, evenly spaced."""
    if n < 1 or n > hi - lo:
        raise InputError(f"cannot keep {n} intervals of the {hi - lo} between lines {lo} and {hi}")
    return np.unique(np.round(np.linspace(lo, hi, n + 1)).astype(np.int64))


def coarsen_cgrid(
    mesh: VolumeMesh,
    *,
    n_wall: int = 64,
    n_wake: int = 16,
    n_normal: int = 16,
    grid: CGrid | None = None,
) -> VolumeMesh:
    """A coarse copy of a merged-wake C-grid: a subset of its grid lines.

    Parameters
    ----------
    mesh : VolumeMesh
        The fine OpenFOAM mesh.
    n_wall : int
        Cells along the wall (even: half on each side of the leading edge).
    n_wake : int
        Cells along the wake, on each side.
    n_normal : int
        Cells from the wall to the farfield.
    grid : CGrid, optional
        The fine mesh's structure (default :func:`cgrid_structure`).

    Returns
    -------
    VolumeMesh
        Hexahedra, points taken from ``mesh``; markers ``frontBack``, ``inlet``, ``pressure``,
        ``suction`` (write with :func:`shapeparam.volume.build.polymesh_from_elements`).
    """
    g = cgrid_structure(mesh) if grid is None else grid
    ni, nj = g.shape
    i1, i2 = g.wall
    if n_wall % 2:
        raise InputError(f"`n_wall` must be even (both sides alike), got {n_wall}")
    mid = (ni - 1) // 2
    if i1 + i2 != ni - 1 or 2 * mid != ni - 1:
        raise InputError(f"{mesh.source}: the C-grid is not symmetric about its leading edge")
    lower = np.concatenate([_even(0, i1, n_wake), _even(i1, mid, n_wall // 2)])
    keep_i = np.unique(np.concatenate([lower, ni - 1 - lower]))
    keep_j = _even(0, nj - 1, n_normal)
    F = g.front[np.ix_(keep_i, keep_j)]
    B = g.back[np.ix_(keep_i, keep_j)]
    used, inv = np.unique(np.concatenate([F.ravel(), B.ravel()]), return_inverse=True)
    F = inv[: F.size].reshape(F.shape)
    B = inv[F.size :].reshape(B.shape)
    pts = np.asarray(mesh.points)[used]
    a, b = F[:-1, :-1], F[1:, :-1]
    c, d = F[1:, 1:], F[:-1, 1:]
    e, f = B[:-1, :-1], B[1:, :-1]
    h, k = B[1:, 1:], B[:-1, 1:]
    hexes = np.stack([a, b, c, d, e, f, h, k], axis=-1).reshape(-1, 8)
    # right-handed corners (positive volumes): the in-plane turn must agree with +z
    p = pts[hexes[0]]
    turn = np.cross(p[1] - p[0], p[3] - p[0])
    if np.dot(turn, p[4] - p[0]) < 0:
        hexes = hexes[:, [0, 3, 2, 1, 4, 7, 6, 5]]

    def quads(p00, p10, p11, p01):
        return np.stack([p00, p10, p11, p01], axis=-1).reshape(-1, 4)

    ii = keep_i
    on_wall = (ii[:-1] >= i1) & (ii[1:] <= i2)
    j0 = quads(F[:-1, 0], F[1:, 0], B[1:, 0], B[:-1, 0])[on_wall]
    y_mid = pts[j0][:, :, 1].mean(axis=1)
    outer = np.vstack(
        [
            quads(F[:-1, -1], F[1:, -1], B[1:, -1], B[:-1, -1]),
            quads(F[0, :-1], F[0, 1:], B[0, 1:], B[0, :-1]),
            quads(F[-1, :-1], F[-1, 1:], B[-1, 1:], B[-1, :-1]),
        ]
    )
    markers = {
        "frontBack": (CellBlock("quad", np.vstack([quads(a, b, c, d), quads(e, f, h, k)])),),
        "inlet": (CellBlock("quad", outer),),
        "pressure": (CellBlock("quad", j0[y_mid < 0]),),
        "suction": (CellBlock("quad", j0[y_mid >= 0]),),
    }
    return VolumeMesh(pts, (CellBlock("hexahedron", hexes),), markers)


def write_coarse_tutorial_mesh(
    case: PathLike, source: PathLike | None = None, *, overwrite: bool = False, **kwargs
) -> Path:
    """Write a coarsened copy of the tutorial NACA 0012 mesh as ``case/constant/polyMesh``.

    Parameters
    ----------
    case : str or os.PathLike
        Case (or polyMesh) directory to write.
    source : str or os.PathLike, optional
        The fine mesh (default: the installed tutorial's ``resources/meshes/naca0012``).
    overwrite : bool
    **kwargs
        ``n_wall``, ``n_wake``, ``n_normal`` of :func:`coarsen_cgrid`.

    Returns
    -------
    pathlib.Path
        The polyMesh directory.
    """
    from shapeparam.io.foam import read_polymesh

    from .mesh import tutorial_mesh_dir

    if source is None:
        source = tutorial_mesh_dir()
        if source is None:
            raise InputError(
                "OpenFOAM's tutorials are not installed (Debian/Ubuntu: apt-get install "
                "openfoam-examples); they provide the NACA 0012 mesh"
            )
    coarse = coarsen_cgrid(read_polymesh(source), **kwargs)
    return polymesh_from_elements(case, coarse, PATCH_TYPES, overwrite=overwrite)

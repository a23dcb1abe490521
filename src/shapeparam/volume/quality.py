r"""Mesh quality: cell volumes, inverted cells, scaled Jacobian, skewness, non-orthogonality.

The face and cell geometry follows OpenFOAM's definitions, so that the numbers agree with
``checkMesh`` on the same mesh:

* a face of ``k`` points is split into ``k`` triangles around the mean of its points; its
  area vector :math:`S_f` is the sum of theirs, its centre the area-weighted mean of theirs;
* a cell is split into pyramids from an estimated centre (the mean of its face centres) to
  its faces; its volume is the sum of the pyramids', its centre their volume-weighted mean;
* non-orthogonality of an internal face is the angle between :math:`S_f` and the line
  :math:`d` joining the two cell centres;
* skewness is the distance from the face centre to where :math:`d` crosses the face plane,
  divided by the face's extent in that direction (at least :math:`0.2 |d|`; for a boundary
  face, :math:`d` is the normal distance from the cell centre and the floor ``0.4 |d|``).

Element meshes (tetrahedra, pyramids, prisms, hexahedra; 2D triangles and quads extruded by a
unit depth) go through :func:`~shapeparam.volume.topology.element_topology` first; they also
get the *scaled Jacobian* of every corner, :math:`\det[e_1, e_2, e_3] / (|e_1||e_2||e_3|)`
with :math:`e_i` the corner's edges in right-handed order: 1 for a right-angled corner, 0 for
a degenerate one, negative for an inverted one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from ..io.foam import PolyTopology
from ..io.volume_mesh import VolumeMesh
from .topology import CORNER_EDGES, element_topology, extrude_2d

__all__ = [
    "MeshQuality",
    "cell_geometry",
    "face_geometry",
    "mesh_quality",
    "non_orthogonality",
    "scaled_jacobians",
    "skewness",
]

_VSMALL = 1e-300
_ROOTVSMALL = 1e-150


def face_geometry(points: NDArray, topo: PolyTopology) -> tuple[NDArray, NDArray]:
    """Face centres and area vectors, as OpenFOAM computes them.

    Parameters
    ----------
    points : (n, 3) ndarray
    topo : PolyTopology

    Returns
    -------
    centres : (n_faces, 3) ndarray
    areas : (n_faces, 3) ndarray
        Area vectors (normal times area), oriented by the face's point order.
    """
    sizes = topo.face_sizes()
    nf = sizes.shape[0]
    centres = np.empty((nf, 3))
    areas = np.empty((nf, 3))
    for k in np.unique(sizes):
        faces = np.flatnonzero(sizes == k)
        idx = topo.face_offsets[faces][:, None] + np.arange(k)[None, :]
        P = points[topo.face_points[idx]]  # (m, k, 3)
        if k == 3:
            centres[faces] = P.mean(axis=1)
            areas[faces] = 0.5 * np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
            continue
        pc = P.mean(axis=1)
        nxt = np.roll(P, -1, axis=1)
        n = np.cross(nxt - P, pc[:, None, :] - P)
        a = np.linalg.norm(n, axis=2)
        c = P + nxt + pc[:, None, :]
        sum_a = a.sum(axis=1)
        centres[faces] = (a[:, :, None] * c).sum(axis=1) / (3.0 * (sum_a[:, None] + _VSMALL))
        areas[faces] = 0.5 * n.sum(axis=1)
    return centres, areas


def cell_geometry(topo: PolyTopology, fc: NDArray, fa: NDArray) -> tuple[NDArray, NDArray]:
    """Cell centres and volumes from face centres and areas (OpenFOAM's pyramid split).

    Returns
    -------
    centres : (n_cells, 3) ndarray
    volumes : (n_cells,) ndarray
        Negative for an inverted cell.
    """
    nc = topo.n_cells
    own, nei = topo.owner, topo.neighbour
    ni = nei.shape[0]
    count = np.bincount(own, minlength=nc) + np.bincount(nei, minlength=nc)
    c_est = np.zeros((nc, 3))
    for j in range(3):
        c_est[:, j] = np.bincount(own, fc[:, j], nc) + np.bincount(nei, fc[:ni, j], nc)
    c_est /= np.maximum(count, 1)[:, None]
    v_own = np.einsum("ij,ij->i", fa, fc - c_est[own])
    v_nei = np.einsum("ij,ij->i", fa[:ni], c_est[nei] - fc[:ni])
    pc_own = 0.75 * fc + 0.25 * c_est[own]
    pc_nei = 0.75 * fc[:ni] + 0.25 * c_est[nei]
    vol3 = np.bincount(own, v_own, nc) + np.bincount(nei, v_nei, nc)
    ctr = np.zeros((nc, 3))
    for j in range(3):
        ctr[:, j] = np.bincount(own, v_own * pc_own[:, j], nc) + np.bincount(
            nei, v_nei * pc_nei[:, j], nc
        )
    safe = np.where(np.abs(vol3) > _VSMALL, vol3, 1.0)
    ctr = np.where(np.abs(vol3[:, None]) > _VSMALL, ctr / safe[:, None], c_est)
    return ctr, vol3 / 3.0


def non_orthogonality(topo: PolyTopology, cc: NDArray, fa: NDArray) -> NDArray:
    """Non-orthogonality angle of every internal face, in degrees ``(n_internal,)``."""
    ni = topo.n_internal_faces
    d = cc[topo.neighbour] - cc[topo.owner[:ni]]
    S = fa[:ni]
    cos = np.einsum("ij,ij->i", d, S) / (
        np.linalg.norm(d, axis=1) * np.linalg.norm(S, axis=1) + _VSMALL
    )
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def skewness(points: NDArray, topo: PolyTopology, cc: NDArray, fc: NDArray, fa: NDArray) -> NDArray:
    """OpenFOAM's face skewness of every face ``(n_faces,)`` (internal and boundary)."""
    ni = topo.n_internal_faces
    own = topo.owner
    cpf = fc - cc[own]
    d = np.empty_like(cpf)
    d[:ni] = cc[topo.neighbour] - cc[own[:ni]]
    normal = fa / (np.linalg.norm(fa, axis=1)[:, None] + _ROOTVSMALL)
    d[ni:] = normal[ni:] * np.einsum("ij,ij->i", normal[ni:], cpf[ni:])[:, None]
    t = np.einsum("ij,ij->i", fa, cpf) / (np.einsum("ij,ij->i", fa, d) + _ROOTVSMALL)
    sv = cpf - t[:, None] * d
    msv = np.linalg.norm(sv, axis=1)
    sv_hat = sv / (msv[:, None] + _ROOTVSMALL)
    floor = np.where(np.arange(topo.n_faces) < ni, 0.2, 0.4)
    fd = floor * np.linalg.norm(d, axis=1) + _ROOTVSMALL
    sizes = topo.face_sizes()
    for k in np.unique(sizes):
        faces = np.flatnonzero(sizes == k)
        idx = topo.face_offsets[faces][:, None] + np.arange(k)[None, :]
        rel = points[topo.face_points[idx]] - fc[faces][:, None, :]
        ext = np.abs(np.einsum("mkj,mj->mk", rel, sv_hat[faces])).max(axis=1)
        fd[faces] = np.maximum(fd[faces], ext)
    return msv / fd


def scaled_jacobians(mesh: VolumeMesh) -> NDArray:
    """Minimum corner scaled Jacobian of every element cell ``(n_cells,)`` (block order).

    2D meshes are extruded first; cells without a corner table (none today) get ``nan``.
    """
    m = extrude_2d(mesh) if mesh.dim == 2 else mesh
    out = []
    for b in m.cells:
        table = CORNER_EDGES.get(b.type)
        if table is None:
            out.append(np.full(len(b), np.nan))
            continue
        P = m.points[b.connectivity]  # (c, k, 3)
        best = np.full(len(b), np.inf)
        for corner, i, j, k in table:
            e = [P[:, q] - P[:, corner] for q in (i, j, k)]
            det = np.einsum("ij,ij->i", e[0], np.cross(e[1], e[2]))
            norm = np.prod([np.linalg.norm(v, axis=1) for v in e], axis=0)
            best = np.minimum(best, det / np.maximum(norm, _VSMALL))
        out.append(best)
    return np.concatenate(out) if out else np.zeros(0)


def _face_mean(topo: PolyTopology, fc: NDArray, cells: NDArray) -> NDArray:
    """Mean of the face centres of some cells ``(k, 3)`` (a location that stays inside an
    inverted cell, unlike its volume-weighted centre)."""
    out = np.zeros((cells.size, 3))
    if not cells.size:
        return out
    pos = {int(c): i for i, c in enumerate(cells)}
    count = np.zeros(cells.size)
    ni = topo.n_internal_faces
    for f, c in enumerate(topo.owner):
        i = pos.get(int(c))
        if i is not None:
            out[i] += fc[f]
            count[i] += 1
    for f, c in enumerate(topo.neighbour[:ni]):
        i = pos.get(int(c))
        if i is not None:
            out[i] += fc[f]
            count[i] += 1
    return out / np.maximum(count, 1)[:, None]


def _mean_angle(angles: NDArray) -> float:
    """OpenFOAM's "average" non-orthogonality: the angle of the mean cosine (faces with a
    positive cosine)."""
    cos = np.cos(np.radians(angles))
    cos = cos[cos > 1e-15]
    return float(np.degrees(np.arccos(min(1.0, cos.mean())))) if cos.size else 0.0


@dataclass(frozen=True)
class MeshQuality:
    """Quality summary of a mesh.

    Attributes
    ----------
    n_cells : int
    min_volume, max_volume, total_volume : float
        Cell volumes (areas times unit depth for a 2D mesh).
    n_inverted : int
        Cells with a volume <= 0, a negative face pyramid, or a corner scaled Jacobian <= 0.
    inverted : tuple of int
        The first (at most 20) inverted cells.
    inverted_centres : tuple of tuple of float
        Their centres (where they are).
    min_scaled_jacobian : float or None
        Over all corners of all element cells (``None`` for OpenFOAM polyhedra).
    max_skewness : float
    max_non_orthogonality, mean_non_orthogonality : float
        Degrees, over internal faces; the mean is OpenFOAM's (angle of the mean cosine).
    """

    n_cells: int
    min_volume: float
    max_volume: float
    total_volume: float
    n_inverted: int
    inverted: tuple[int, ...]
    inverted_centres: tuple[tuple[float, ...], ...]
    min_scaled_jacobian: float | None
    max_skewness: float
    max_non_orthogonality: float
    mean_non_orthogonality: float

    def as_dict(self) -> dict:
        """JSON-able dict."""
        return asdict(self)


def mesh_quality(mesh: VolumeMesh, *, topology: PolyTopology | None = None) -> MeshQuality:
    """Quality of a volume mesh (OpenFOAM polyhedra or element cells).

    Parameters
    ----------
    mesh : VolumeMesh
    topology : PolyTopology, optional
        The face topology if already built (it depends only on the cells, not the points, so
        a caller checking many deformed copies builds it once).

    Returns
    -------
    MeshQuality
    """
    m3 = extrude_2d(mesh) if mesh.dim == 2 else mesh
    topo = topology
    if topo is None:
        topo = m3.topology if m3.topology is not None else element_topology(m3)[0]
    pts = np.asarray(m3.points)
    fc, fa = face_geometry(pts, topo)
    cc, vol = cell_geometry(topo, fc, fa)
    bad = vol <= 0.0
    # face pyramids from the cell centre (OpenFOAM's checkFacePyramids)
    ni = topo.n_internal_faces
    pyr_own = np.einsum("ij,ij->i", fa, fc - cc[topo.owner])
    bad[topo.owner[pyr_own <= 0.0]] = True
    pyr_nei = np.einsum("ij,ij->i", fa[:ni], cc[topo.neighbour] - fc[:ni])
    bad[topo.neighbour[pyr_nei <= 0.0]] = True
    sj = None
    if m3.topology is None:
        sjac = scaled_jacobians(m3)
        if sjac.size:
            sj = float(np.nanmin(sjac))
            bad |= sjac <= 0.0
    nonorth = non_orthogonality(topo, cc, fa)
    skew = skewness(pts, topo, cc, fc, fa)
    inv = np.flatnonzero(bad)
    where = _face_mean(topo, fc, inv[:20])
    return MeshQuality(
        n_cells=int(vol.shape[0]),
        min_volume=float(vol.min(initial=np.inf)),
        max_volume=float(vol.max(initial=-np.inf)),
        total_volume=float(vol.sum()),
        n_inverted=int(inv.size),
        inverted=tuple(int(i) for i in inv[:20]),
        inverted_centres=tuple(tuple(float(v) for v in row) for row in where),
        min_scaled_jacobian=sj,
        max_skewness=float(skew.max(initial=0.0)),
        max_non_orthogonality=float(nonorth.max(initial=0.0)),
        mean_non_orthogonality=_mean_angle(nonorth),
    )

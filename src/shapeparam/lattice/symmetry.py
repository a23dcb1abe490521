r"""Symmetry planes: mirrored lattice blocks and symmetric control displacements (pyGeo's
``symmPlane``).

pyGeo (``pyBlock(..., symmPlane="y")``) duplicates every block of an FFD file in the mirror
plane: coordinates within ``tol`` of the plane are set exactly onto it, the normal coordinate
is negated, and the first index is reversed so the mirrored block stays right-handed; the
doubled set of blocks shares the controls on the plane.  :func:`mirror_lattices` does the
same, and a :class:`~shapeparam.lattice.multiblock.MultiBlockLattice` of the result merges
the plane's controls.

A displacement field is symmetric when each control and its mirror image move as mirror images,
``D_b = S D_a`` with ``S`` the reflection, and controls on the plane do not leave it; then the
deformation commutes with the reflection, ``T(S x) = S T(x)``.  :func:`symmetric_pairs` finds
the pairs (pyGeo's ``getSymmetricCoefList``) and :func:`symmetrize` imposes the symmetry on a
displacement given on one half.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ..core.deformer import Deformer
from ..errors import InputError
from .curvilinear import CurvilinearLattice

__all__ = ["PLANES", "mirror_lattice", "mirror_lattices", "symmetric_pairs", "symmetrize"]

#: the symmetry planes, by the axis normal to them
PLANES = {"x": 0, "y": 1, "z": 2}
#: pyGeo's default: coordinates this close to the plane are put on it
SYMM_TOL = 1e-8


def _axis(plane: str, dim: int) -> int:
    if not isinstance(plane, str) or plane.lower() not in PLANES:
        raise InputError(f"symmetry `plane` must be one of {sorted(PLANES)}, got {plane!r}")
    axis = PLANES[plane.lower()]
    if axis >= dim:
        raise InputError(f"symmetry plane {plane!r} needs a 3D lattice, this one is {dim}D")
    return axis


def mirror_lattice(lattice: CurvilinearLattice, plane: str, *, tol: float = SYMM_TOL):
    """The mirror image of a curvilinear lattice in a coordinate plane, as pyGeo builds it.

    Parameters
    ----------
    lattice : CurvilinearLattice
    plane : {"x", "y", "z"}
        The plane through the origin normal to this axis.
    tol : float
        Absolute distance under which a control is put exactly on the plane (on both the
        original's copy and the mirror, so the two share it).

    Returns
    -------
    CurvilinearLattice
        Same basis, degrees and ``outside``; control ``(i, j, k)`` is the mirror of the
        original's ``(n_i - 1 - i, j, k)``.

    Raises
    ------
    InputError
        An unknown plane, or a lattice that is not curvilinear.
    """
    if not isinstance(lattice, CurvilinearLattice):
        raise InputError(f"mirror_lattice needs a CurvilinearLattice, got {type(lattice).__name__}")
    params = lattice.get_params()
    G = np.array(params.pop("control_grid"), dtype=np.float64)
    axis = _axis(plane, G.shape[-1])
    near = np.abs(G[..., axis]) <= tol
    G[..., axis] = np.where(near, 0.0, -G[..., axis])
    return CurvilinearLattice(G[::-1], **params)


def mirror_lattices(
    lattices: Sequence[CurvilinearLattice], plane: str, *, tol: float = SYMM_TOL
) -> list[CurvilinearLattice]:
    """The blocks followed by their mirror images (pyGeo's order: ``nVol`` originals, then
    ``nVol`` mirrors); the originals' controls within ``tol`` of the plane are put on it.

    Parameters
    ----------
    lattices : sequence of CurvilinearLattice
    plane : {"x", "y", "z"}
    tol : float

    Returns
    -------
    list of CurvilinearLattice
        ``2 * len(lattices)`` blocks; build a
        :class:`~shapeparam.lattice.multiblock.MultiBlockLattice` of them to share the plane's
        controls.
    """
    out = []
    for lat in lattices:
        params = lat.get_params()
        G = np.array(params.pop("control_grid"), dtype=np.float64)
        axis = _axis(plane, G.shape[-1])
        G[..., axis] = np.where(np.abs(G[..., axis]) <= tol, 0.0, G[..., axis])
        out.append(CurvilinearLattice(G, **params))
    return out + [mirror_lattice(lat, plane, tol=tol) for lat in out]


def symmetric_pairs(
    deformer: Deformer, plane: str, *, tol: float = SYMM_TOL, on_plane: bool = False
) -> tuple[NDArray, NDArray]:
    """Pairs of controls that are mirror images (pyGeo's ``getSymmetricCoefList``).

    Parameters
    ----------
    deformer : Deformer
        Any deformer with control points (typically a multi-block lattice of
        :func:`mirror_lattices`).
    plane : {"x", "y", "z"}
    tol : float
        Absolute matching distance; controls closer than this to the plane are on it.
    on_plane : bool
        Also return each control on the plane, paired with itself.

    Returns
    -------
    a, b : (m,) int ndarrays
        Control ``a[n]`` is on the positive side, ``b[n]`` its mirror image.

    Raises
    ------
    InputError
        A control off the plane with no mirror image (or several), named by index.
    """
    P = np.asarray(deformer.control_points, dtype=np.float64)
    axis = _axis(plane, P.shape[1])
    folded = P.copy()
    folded[:, axis] = np.abs(folded[:, axis])
    tree = cKDTree(folded)
    a, b = [], []
    for i, p in enumerate(P):
        if abs(p[axis]) <= tol:
            if on_plane:
                a.append(i)
                b.append(i)
            continue
        if p[axis] < 0:
            continue
        match = [j for j in tree.query_ball_point(folded[i], tol) if j != i]
        mirror = [j for j in match if P[j, axis] < 0]
        if len(mirror) != 1:
            raise InputError(
                f"control {i} at {p.tolist()} has {len(mirror)} mirror images in the "
                f"{plane!r} plane within {tol:g} (expected 1): the controls are not symmetric"
            )
        a.append(i)
        b.append(mirror[0])
    return np.array(a, dtype=np.int64), np.array(b, dtype=np.int64)


def symmetrize(deformer: Deformer, D: ArrayLike, plane: str, *, tol: float = SYMM_TOL) -> NDArray:
    """A symmetric displacement from one given on the positive half.

    Parameters
    ----------
    deformer : Deformer
    D : (n_control, d) array_like
        Displacements; those of the positive half and of the plane are used.
    plane : {"x", "y", "z"}
    tol : float

    Returns
    -------
    (n_control, d) ndarray
        ``D_b = S D_a`` for every mirror pair, the normal component zero on the plane, so
        that ``T(S x) = S T(x)``.
    """
    D = deformer.check_parameters(D).copy()
    axis = _axis(plane, deformer.dim)
    a, b = symmetric_pairs(deformer, plane, tol=tol)
    S = np.ones(deformer.dim)
    S[axis] = -1.0
    D[b] = D[a] * S
    P = np.asarray(deformer.control_points)
    D[np.abs(P[:, axis]) <= tol, axis] = 0.0
    return D

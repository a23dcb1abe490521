r"""Blender lattices: a lattice object's resolution, interpolation types, transform and deformed
points, as a curvilinear lattice and control displacements.

Blender stores a lattice's points in its object space on a regular grid over ``[-0.5, 0.5]``
(point ``(u, v, w)`` at index ``(w * nv + v) * nu + u``), with one interpolation type per
direction (``KEY_LINEAR``, ``KEY_CARDINAL``, ``KEY_CATMULL_ROM``, ``KEY_BSPLINE``) and, per point,
a rest position ``co`` and a deformed one ``co_deform``.  The lattice modifier moves a point by
the blend of ``co_deform - co`` with Blender's weights, in the lattice object's space.  Here the
rest grid is taken to world space by the object's matrix, the displacements by its linear part,
and the four types become the ``blender-*`` bases of :mod:`shapeparam.lattice.bases`
(``outside="extrapolate"``, as Blender deforms points outside the lattice too).

:func:`read_blend_lattice` opens a ``.blend`` file through ``bpy`` (the optional extra
``shapeparam[blender]``; Blender's own module, a 370 MB wheel that pins numpy 1.26);
:func:`lattice_from_blender` does the conversion from plain data and needs no Blender.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FileFormatError, InputError

__all__ = ["BLENDER_KINDS", "lattice_from_blender", "read_blend_lattice"]

#: Blender's interpolation types and the basis kinds that reproduce them
BLENDER_KINDS = {
    "KEY_LINEAR": "blender-linear",
    "KEY_CARDINAL": "blender-cardinal",
    "KEY_CATMULL_ROM": "blender-catmull-rom",
    "KEY_BSPLINE": "blender-bspline",
}


def lattice_from_blender(
    points_uvw: ArrayLike,
    interpolation: ArrayLike,
    matrix_world: ArrayLike,
    co: ArrayLike,
    co_deform: ArrayLike | None = None,
) -> tuple[Any, NDArray]:
    """A Blender lattice object as a lattice and world control displacements.

    Parameters
    ----------
    points_uvw : (3,) int
        ``points_u, points_v, points_w`` (each >= 2).
    interpolation : (3,) str
        ``interpolation_type_u/v/w``, keys of :data:`BLENDER_KINDS`.
    matrix_world : (4, 4) array_like
        The lattice object's world matrix.
    co, co_deform : (nu * nv * nw, 3) array_like
        Rest and deformed point positions in object space, Blender's order (u fastest).

    Returns
    -------
    lattice : CurvilinearLattice
        On the world rest grid, control ``(u, v, w)`` in C order.
    D : (n_control, 3) ndarray
        World displacements of the controls.

    Raises
    ------
    InputError
        Wrong counts, an unknown interpolation type, a singular matrix.
    """
    from ..lattice.curvilinear import CurvilinearLattice

    n = tuple(int(v) for v in np.asarray(points_uvw).ravel())
    if len(n) != 3 or min(n) < 2:
        raise InputError(f"`points_uvw` must be 3 counts >= 2, got {n}")
    kinds = []
    for axis, t in zip("uvw", interpolation):
        if t not in BLENDER_KINDS:
            raise InputError(
                f"interpolation_type_{axis} {t!r} is not one of {sorted(BLENDER_KINDS)}"
            )
        kinds.append(BLENDER_KINDS[t])
    M = np.asarray(matrix_world, dtype=np.float64)
    if M.shape != (4, 4) or abs(np.linalg.det(M[:3, :3])) < 1e-300:
        raise InputError("`matrix_world` must be an invertible (4, 4) affine matrix")
    total = n[0] * n[1] * n[2]

    def grid(points: ArrayLike, what: str) -> NDArray:
        P = np.asarray(points, dtype=np.float64)
        if P.shape != (total, 3):
            raise InputError(f"`{what}` must be ({total}, 3) points, got shape {P.shape}")
        # Blender: index (w * nv + v) * nu + u  ->  array [w, v, u]  ->  [u, v, w]
        return P.reshape(n[2], n[1], n[0], 3).transpose(2, 1, 0, 3)

    rest = grid(co, "co")
    moved = rest if co_deform is None else grid(co_deform, "co_deform")
    world = rest @ M[:3, :3].T + M[:3, 3]
    D = ((moved - rest) @ M[:3, :3].T).reshape(-1, 3)
    return CurvilinearLattice(world, basis=kinds, outside="extrapolate"), D


def read_blend_lattice(
    path: str | os.PathLike[str], name: str | None = None
) -> tuple[Any, NDArray]:
    """The lattice object ``name`` (the only one, if omitted) of a ``.blend`` file.

    Needs Blender's Python module: ``pip install 'shapeparam[blender]'``.

    Returns
    -------
    lattice, D
        As :func:`lattice_from_blender`.

    Raises
    ------
    ImportError
        ``bpy`` is not installed (the message names the extra).
    FileFormatError
        The file cannot be opened, has no lattice object, several and no ``name``, or not
        the one named.
    """
    try:
        import bpy
    except ImportError as exc:
        raise ImportError(
            "reading .blend files needs Blender's Python module: install the extra "
            "'shapeparam[blender]' (the bpy wheel)"
        ) from exc
    p = Path(path)
    if not p.is_file():
        raise FileFormatError(p, "cannot read: no such file")
    try:
        bpy.ops.wm.open_mainfile(filepath=str(p))
    except RuntimeError as exc:
        raise FileFormatError(p, f"Blender cannot open it: {exc}") from None
    lattices = [ob for ob in bpy.data.objects if ob.type == "LATTICE"]
    if name is not None:
        lattices = [ob for ob in lattices if ob.name == name]
    if len(lattices) != 1:
        names = [ob.name for ob in bpy.data.objects if ob.type == "LATTICE"]
        raise FileFormatError(
            p,
            f"expected one lattice object{'' if name is None else f' named {name!r}'}, "
            f"found {names}",
        )
    ob = lattices[0]
    lat = ob.data
    return lattice_from_blender(
        (lat.points_u, lat.points_v, lat.points_w),
        (lat.interpolation_type_u, lat.interpolation_type_v, lat.interpolation_type_w),
        [list(r) for r in ob.matrix_world],
        [tuple(pt.co) for pt in lat.points],
        [tuple(pt.co_deform) for pt in lat.points],
    )

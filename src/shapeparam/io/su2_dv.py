"""SU2's FFD control-point design variables: ``DV_KIND``/``DV_PARAM``/``DV_VALUE`` of a config,
turned into the control displacements of an :class:`~shapeparam.io.su2_ffd.SU2Box`.

SU2 (``CSurfaceMovement::SetFFDCPChange`` and ``SetFFDCPChange_2D``) moves control ``(i, j, k)``
of the box named in ``DV_PARAM`` by ``(dx, dy, dz) * DV_VALUE * OPT_RELAX_FACTOR``; an index
of ``-1`` moves every control along that direction, and a 2D variable moves both layers of the
extruded box.  When the parameter's movement is all zero, SU2 reads the movement itself from
``nDim`` values of ``DV_VALUE`` instead.  Several variables are summed::

    DV_KIND= FFD_CONTROL_POINT_2D, FFD_CONTROL_POINT_2D
    DV_PARAM= (BOX, 2, 0, 0.0, 1.0); (BOX, 3, 0, 0.0, 1.0)
    DV_VALUE= 0.003, 0.004

Only ``FFD_CONTROL_POINT`` and ``FFD_CONTROL_POINT_2D`` are translated; other kinds (camber,
thickness, twist, rotation, ...) are refused by name.  ``FFD_FIX_I/J/K`` planes are not
applied.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import FileFormatError, InputError
from .su2_ffd import SU2Box, _config_groups, _config_keys, _floats

__all__ = ["SU2ControlPointDV", "read_su2_config_dvs", "su2_displacements"]

PathLike = str | os.PathLike[str]
KINDS = {"FFD_CONTROL_POINT": 3, "FFD_CONTROL_POINT_2D": 2}


@dataclass(frozen=True)
class SU2ControlPointDV:
    """One SU2 control-point design variable.

    Attributes
    ----------
    kind : {"FFD_CONTROL_POINT", "FFD_CONTROL_POINT_2D"}
    tag : str
        The box it moves.
    index : tuple of int
        ``(i, j, k)`` (2D: ``(i, j)``); ``-1`` is every control along that direction.
    movement : (d,) ndarray
        The displacement of each control it moves, ``DV_VALUE`` and ``OPT_RELAX_FACTOR``
        applied.
    """

    kind: str
    tag: str
    index: tuple[int, ...]
    movement: NDArray


def read_su2_config_dvs(path: PathLike) -> list[SU2ControlPointDV]:
    """The control-point design variables of an SU2 config, values applied as SU2 does.

    Parameters
    ----------
    path : str or os.PathLike
        An SU2 ``.cfg`` with ``DV_KIND``, ``DV_PARAM`` and ``DV_VALUE``.

    Returns
    -------
    list of SU2ControlPointDV

    Raises
    ------
    FileFormatError
        A missing key, counts of ``DV_KIND``/``DV_PARAM`` that differ, a parameter group too
        short for its kind, indices that are not integers, too few ``DV_VALUE`` entries.
    InputError
        A design-variable kind other than the two control-point kinds.
    """
    p = Path(path)
    keys = _config_keys(p)
    for key in ("DV_KIND", "DV_PARAM", "DV_VALUE"):
        if key not in keys:
            raise FileFormatError(p, f"missing config key {key}")
    kinds = [k.upper() for g in _config_groups(p, keys, "DV_KIND") for k in g]
    params = _config_groups(p, keys, "DV_PARAM")
    values = [v for g in _config_groups(p, keys, "DV_VALUE") for v in g]
    lk, lp, lv = keys["DV_KIND"][0], keys["DV_PARAM"][0], keys["DV_VALUE"][0]
    values_f = _floats(p, lv, values, "DV_VALUE")
    scale = 1.0
    if "OPT_RELAX_FACTOR" in keys:
        lo, text = keys["OPT_RELAX_FACTOR"]
        (scale,) = _floats(p, lo, [text], "OPT_RELAX_FACTOR")
    if len(params) != len(kinds):
        raise FileFormatError(
            p, f"{len(kinds)} entries in DV_KIND but {len(params)} groups in DV_PARAM", line=lp
        )
    out, v = [], 0
    for n, (kind, group) in enumerate(zip(kinds, params)):
        if kind not in KINDS:
            raise InputError(
                f"{p}:{lk}: design variable {n} is {kind}; only {sorted(KINDS)} are translated "
                "into control displacements"
            )
        d = KINDS[kind]
        if len(group) < 1 + 2 * d:
            raise FileFormatError(
                p,
                f"DV_PARAM group {n} ({kind}): expected a box tag, {d} indices and {d} "
                f"movements, got {group}",
                line=lp,
            )
        try:
            index = tuple(int(float(t)) for t in group[1 : 1 + d])
        except ValueError:
            raise FileFormatError(
                p, f"DV_PARAM group {n}: indices {group[1 : 1 + d]} are not integers", line=lp
            ) from None
        move = np.array(_floats(p, lp, group[1 + d : 1 + 2 * d], f"DV_PARAM group {n}"))
        if np.any(move != 0.0):
            need = 1
        else:  # SU2: the movement itself comes from DV_VALUE
            need = d
        if v + need > len(values_f):
            raise FileFormatError(
                p, f"DV_VALUE has {len(values_f)} entries, too few for design variable {n}", line=lv
            )
        if need == 1:
            movement = move * values_f[v] * scale
        else:
            movement = np.array(values_f[v : v + d])
        v += need
        out.append(SU2ControlPointDV(kind, group[0], index, movement))
    return out


def su2_displacements(box: SU2Box, dvs: list[SU2ControlPointDV]) -> NDArray:
    """Control displacements ``D`` of a box under SU2 design variables, rows in the order of
    :meth:`SU2Box.lattice` (``(i * nj + j) * nk + k``; 2D: ``i * nj + j``).

    Parameters
    ----------
    box : SU2Box
    dvs : list of SU2ControlPointDV
        Variables naming other boxes are skipped, as SU2 does.

    Returns
    -------
    (n_control, d) ndarray
        ``d`` is the box dimension; in 2D the rows of the ``k = 0`` layer (SU2 moves both
        layers alike).

    Raises
    ------
    InputError
        A 3D variable on a 2D box or the reverse, an index outside the box.
    """
    shape = tuple(g + 1 for g in box.degrees)[: box.dim]
    D = np.zeros((*shape, box.dim))
    for dv in dvs:
        if dv.tag != box.tag:
            continue
        if len(dv.index) != box.dim:
            raise InputError(f"{dv.kind} on box {box.tag!r}: the box is {box.dim}D")
        sel = []
        for a, (i, n) in enumerate(zip(dv.index, shape)):
            if i == -1:
                sel.append(slice(None))
            elif 0 <= i < n:
                sel.append(i)
            else:
                raise InputError(
                    f"{dv.kind} on box {box.tag!r}: index {dv.index} is outside the "
                    f"{shape} controls (direction {'ijk'[a]})"
                )
        D[tuple(sel)] += dv.movement
    return D.reshape(-1, box.dim)

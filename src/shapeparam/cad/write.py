"""Writing CAD: STEP and IGES files of a (deformed) model, whole or not at all.

OpenCASCADE writes to a file name, so the file is first written in a private temporary
directory, checked, and then copied into place through :func:`shapeparam.io.atomic.atomic_write`:
an interrupted or failed write leaves nothing behind and an existing file unchanged.  The shape is
checked with ``BRepCheck_Analyzer`` before anything is written.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

from ..errors import FileFormatError, InputError
from ..io.atomic import atomic_write
from ._ocp import ocp
from .deformed import DeformedCad
from .model import CAD_SUFFIXES, CadModel

__all__ = ["check_shape", "write_cad"]


def check_shape(shape: Any) -> bool:
    """Whether OpenCASCADE's ``BRepCheck_Analyzer`` finds the shape valid."""
    return bool(ocp().BRepCheck_Analyzer(shape).IsValid())


def write_cad(
    model: DeformedCad | CadModel | Any,
    path: str | os.PathLike[str],
    *,
    overwrite: bool = True,
    protect: tuple[str | os.PathLike[str], ...] = (),
    max_gap: float | None = None,
) -> Path:
    """Write a model as STEP (``.step``/``.stp``) or IGES (``.iges``/``.igs``).

    Parameters
    ----------
    model : DeformedCad, CadModel or TopoDS_Shape
    path : str or PathLike
        Destination; the suffix chooses the format.
    overwrite : bool
        Whether an existing file may be replaced.
    protect : tuple of paths
        Input files that must never be overwritten (the model's own file is always protected).
    max_gap : float, optional
        For a :class:`DeformedCad`: the largest gap allowed between faces along a shared edge
        (default ``1e-6`` of the model's size plus the gaps the model had before deformation,
        or a refit's own tolerance if larger).
        OpenCASCADE would accept larger gaps by enlarging edge tolerances; a model whose faces
        came apart is refused instead.

    Returns
    -------
    Path

    Raises
    ------
    FileFormatError
        Unknown suffix, the writer failed, or the destination is an input file.
    InputError
        The shape is not valid (nothing is written).
    """
    dest = Path(path)
    kind = CAD_SUFFIXES.get(dest.suffix.lower())
    if kind is None:
        raise FileFormatError(
            dest,
            f"cannot write CAD with suffix {dest.suffix!r}; use one of "
            f"{', '.join(sorted(CAD_SUFFIXES))}",
        )
    inputs = [Path(p) for p in protect]
    base = model.model if isinstance(model, DeformedCad) else model
    if isinstance(base, CadModel) and base.path is not None:
        inputs.append(base.path)
    for p in inputs:
        if dest.exists() and p.exists() and dest.resolve() == p.resolve():
            raise FileFormatError(dest, "refusing to overwrite an input file")
    if isinstance(model, DeformedCad):
        gaps = model.edge_gaps()
        worst = max(gaps.values(), default=0.0)
        if max_gap is None:
            lo, hi = model.model.bounding_box()
            own = DeformedCad(
                model.model,
                [f.surface for f in model.model.faces],
                [e.curve for e in model.model.edges],
                lambda P: P,
            ).edge_gaps()
            max_gap = max(
                1e-6 * float(max(hi - lo)) + max(own.values(), default=0.0),
                float(model.info.get("tolerance", 0.0)),
            )
        if worst > max_gap:
            edge = max(gaps, key=gaps.get)
            raise InputError(
                f"not writing {dest}: after {model.method or 'deformation'} the faces leave "
                f"edge {edge} by {worst:.3g} (more than max_gap={max_gap:.3g}); refit instead "
                "or allow a larger max_gap"
            )
        shape = model.to_shape()
    elif isinstance(model, CadModel):
        shape = model.shape
    else:
        shape = model
    if not check_shape(shape):
        raise InputError(f"not writing {dest}: OpenCASCADE finds the deformed shape invalid")
    o = ocp()
    with tempfile.TemporaryDirectory(prefix="shapeparam-cad-") as tmp:
        out = Path(tmp) / f"model{dest.suffix.lower()}"
        if kind == "step":
            writer = o.STEPControl_Writer()
            writer.Transfer(shape, o.STEPControl_AsIs)
            status = writer.Write(str(out))
            ok = status == o.IFSelect_RetDone
        else:
            writer = o.IGESControl_Writer("MM", 1)  # BRep mode: faces and shells kept
            writer.AddShape(shape)
            writer.ComputeModel()
            ok = bool(writer.Write(str(out)))
        if not ok or not out.is_file():
            raise FileFormatError(dest, f"OpenCASCADE failed to write {kind.upper()}")
        data = out.read_bytes()
    with atomic_write(dest, mode="wb", overwrite=overwrite) as fh:
        fh.write(data)
    return dest

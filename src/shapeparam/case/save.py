"""Writing a parameterization file from a model or a case (the ``save_case(model, path)`` round trip).

:func:`save_case` writes the deformer, the energy, the solver settings and every parameter —
with the place selectors it was loaded with (``at``, ``station``, ``plane``, ... — section groups
too), else in its *resolved* form (vertex indices), with explicit targets — so that :func:`load_case` rebuilds the
very same model: same parameters and targets, same deformer and energy, bit-identical solves;
and a file loaded with selectors, saved again, still applies to a remeshed geometry.  A
constraint written with selectors whose target is its value on the undeformed geometry (a held
volume, a straight edge) gets ``target = "keep"``: its numbers (one per vertex of this mesh,
a volume of this tessellation) would not fit another mesh.  A design variable keeps its number:
that is the design.
Roles, bounds and section groups of a :class:`~shapeparam.case.case.Case` are written too.

The geometry must read back exactly.  An existing geometry file is referenced (and checked); a
model without one gets its geometry written next to the case file in an exact format: a binary
double-precision Cart3D ``.tri`` for triangulations, a Selig ``.dat`` (repr-exact) for airfoils.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..core.model import ShapeModel
from ..errors import InputError
from ..geometry import Geometry
from ._emit import dumps, plain
from .case import Case
from .components import encode_deformer, encode_energy, encode_solver
from .load import FORMAT_VERSION
from .parameters import encode_group, encode_parameter

__all__ = ["case_document", "save_case"]

PathLike = str | os.PathLike[str]


def _same_geometry(a: Geometry, b: Geometry) -> bool:
    if a.points.shape != b.points.shape or not np.array_equal(a.points, b.points):
        return False
    if (a.faces is None) != (b.faces is None):
        return False
    return a.faces is None or np.array_equal(a.faces, b.faces)


def _default_geometry_path(path: Path, geometry: Geometry) -> Path:
    if geometry.dim == 3 and geometry.faces is not None:
        return path.with_name(f"{path.stem}.tri")
    if geometry.dim == 2 and geometry.closed:
        return path.with_name(f"{path.stem}.dat")
    raise InputError(
        f"cannot choose a file format for geometry {geometry.name!r} (an open or faceless "
        "geometry); write it yourself and pass `geometry=`"
    )


def _geometry_file(case: Case, path: Path, geometry: PathLike | None, overwrite: bool) -> Path:
    """The geometry file the case file names: referenced when exact, else written."""
    from ..io import read_geometry, write_geometry

    model_geo = case.model.geometry
    if geometry is None and case.geometry_path is not None and case.baseline is model_geo:
        return Path(case.geometry_path)
    target = Path(geometry) if geometry is not None else _default_geometry_path(path, model_geo)
    if target.exists() and (geometry is not None or not overwrite):
        if not _same_geometry(read_geometry(target), model_geo):
            raise InputError(
                f"`{target}` exists and does not hold the model's geometry exactly; "
                "choose another `geometry` path"
            )
        return target
    options = {"binary": True, "precision": "double"} if target.suffix.lower() == ".tri" else {}
    write_geometry(target, model_geo, **options)
    if not _same_geometry(read_geometry(target), model_geo):
        target.unlink()
        raise InputError(
            f"the {target.suffix} format does not keep the geometry exactly (the model would "
            "not load back identical); use .tri, .dat or .vtu"
        )
    return target


def _target_value(values: np.ndarray) -> Any:
    return float(values[0]) if values.size == 1 else values.tolist()


def _bounds_entry(case: Case, name: str, components: list[str], prefix: str) -> Any:
    pairs = [case.bounds.get(f"{prefix}.{c}") for c in components]
    given = [(c, b) for c, b in zip(components, pairs) if b is not None]
    if not given:
        return None
    if len(given) == len(components) and len({b for _, b in given}) == 1 and len(components) > 1:
        return list(given[0][1])
    if len(components) == 1 and name not in case.groups:
        return list(given[0][1])
    return {c: list(b) for c, b in given}


def case_document(case: Case, geometry_ref: str, *, selectors: bool = True) -> dict[str, Any]:
    """The TOML data of a case (the geometry given by its reference).

    With ``selectors`` a parameter loaded from a file is written with the place selectors it
    was loaded with (when the geometry is still the one they were resolved on); otherwise, and
    for parameters made in code, with vertex indices.
    """
    model = case.model
    doc: dict[str, Any] = {"version": FORMAT_VERSION}
    if case.name:
        doc["name"] = case.name
    if case.description:
        doc["description"] = case.description
    doc["geometry"] = geometry_ref
    doc["deformer"] = encode_deformer(model.deformer)
    doc["energy"] = encode_energy(model.energy)
    doc["solver"] = encode_solver(model)
    entries = []
    targets = model.targets
    baseline = model.values(model.geometry.points)  # each parameter on the undeformed geometry
    values = case.design.values if case.design is not None else {}
    for p in model.parameters:
        entry: dict[str, Any] = {"name": p.name}
        if p.name in case.groups:
            group = case.groups[p.name]
            spec = encode_group(group)
            target = {k: values[f"{p.name}.{k}"] for k in group.keys}
            components = list(group.keys)
        else:
            stored = case.specs.get(p.name)
            spec = (
                stored[1]
                if stored is not None and stored[0] == id(p)
                else encode_parameter(p, model.geometry)
            )
            target = _target_value(targets[p.name])
            components = p.labels()
        written = case.selectors.get(p.name)
        if (
            selectors
            and written is not None
            and written[0] == id(p)
            and case.baseline is model.geometry
        ):
            spec = written[1]  # the selectors as loaded: still valid after a remeshing
            if (
                p.name not in case.groups
                and case.role(p.name) == "constraint"
                and np.array_equal(baseline[p.name], targets[p.name])
            ):
                target = "keep"  # a count of values or a measure of this mesh would not fit another
        entry.update(spec)
        entry["target"] = target
        entry["role"] = case.role(p.name)
        bounds = _bounds_entry(case, p.name, components, p.name)
        if bounds is not None:
            entry["bounds"] = bounds
        entries.append(entry)
    if entries:
        doc["parameter"] = entries
    return plain(doc)


def save_case(
    model: ShapeModel | Case,
    path: PathLike,
    *,
    geometry: PathLike | None = None,
    roles: dict[str, str] | None = None,
    bounds: dict[str, tuple[float, float]] | None = None,
    name: str | None = None,
    description: str | None = None,
    overwrite: bool = False,
    selectors: bool = True,
) -> Path:
    """Write a parameterization file that :func:`load_case` reads back into the same model.

    Parameters
    ----------
    model : ShapeModel or Case
        What to write.  A :class:`Case` adds roles, bounds and section groups.
    path : str or os.PathLike
        The ``.toml`` file to write (atomically).
    geometry : str or os.PathLike, optional
        The geometry file to name in it: an existing file must hold the model's geometry
        exactly; a new one is written (in an exact format).  Default: the case's own geometry
        file, else ``<stem>.tri`` / ``<stem>.dat`` next to ``path``.
    roles : dict, optional
        Parameter name → ``"constraint"`` or ``"design-variable"`` (override the case's).
    bounds : dict, optional
        Quantity label (``"top.y"``) → ``(lower, upper)`` (override the case's).
    name, description : str, optional
    overwrite : bool
        Whether an existing ``path`` (and default geometry file) may be replaced.
    selectors : bool
        Write parameters loaded from a file with the place selectors they were loaded with
        (``at``, ``station``, ``plane``, ...: the file then still applies to a remeshed
        geometry); ``False`` writes vertex indices for every parameter.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    InputError
        ``path`` exists and ``overwrite`` is false; a deformer or parameter that cannot be
        written (it does not record how it was built); a geometry file that is not exact.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np, shapeparam as sp
    >>> from shapeparam.case import load_case
    >>> foil = sp.airfoil.naca4("0012", n=41)
    >>> model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="elastic")
    >>> _ = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top",
    ...               target=0.08)
    >>> out = save_case(model, pathlib.Path(tempfile.mkdtemp()) / "foil.toml")
    >>> again = load_case(out).model
    >>> bool(np.array_equal(again.solve().points, model.solve().points))
    True
    """
    from ..io.atomic import atomic_write

    case = model if isinstance(model, Case) else Case(model=model)
    if not isinstance(case.model, ShapeModel):
        raise InputError(f"`model` must be a ShapeModel or a Case, got {type(model)!r}")
    p = Path(path)
    if p.suffix.lower() != ".toml":
        raise InputError(f"`path` {str(p)!r}: a parameterization file ends in .toml")
    if p.exists() and not overwrite:
        raise InputError(f"`{p}` exists; pass overwrite=True to replace it")
    if roles or bounds or name is not None or description is not None:
        case = dataclasses.replace(
            case,
            roles={**case.roles, **(roles or {})},
            bounds={**case.bounds, **(bounds or {})},
            name=case.name if name is None else name,
            description=case.description if description is None else description,
        )
    for pname, role in case.roles.items():
        if role not in ("constraint", "design-variable"):
            raise InputError(
                f"role of {pname!r} must be 'constraint' or 'design-variable', got {role!r}"
            )
    geo = _geometry_file(case, p, geometry, overwrite)
    ref = os.path.relpath(geo.resolve(), p.resolve().parent)
    doc = case_document(case, Path(ref).as_posix(), selectors=selectors)
    text = dumps(doc, header="shapeparam parameterization (see docs/your-own-geometry.md)")
    with atomic_write(p, overwrite=overwrite) as fh:
        fh.write(text)
    return p

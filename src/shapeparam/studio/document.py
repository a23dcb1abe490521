"""The studio's parameterization document: a case file's TOML tables, held in memory.

The studio keeps what the designer builds as the very tables of a parameterization file
(:mod:`shapeparam.case.load`): a geometry, a ``[deformer]``, an ``[energy]`` and a list of
``[[parameter]]`` entries.  Every structural edit (a parameter added or removed, another
deformer, energy or lattice resolution) produces a new document that is read by
:func:`shapeparam.case.load_case` — the same validated reader as the command line — so the page
can build nothing a case file could not hold, and saving writes exactly what was shown.

File names inside a document are absolute; :func:`to_case` writes the document to a private
scratch directory to read it.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from ..case import Case, load_case
from ..errors import FileFormatError, InputError

__all__ = [
    "DEFAULT_DEFORMER",
    "DEFAULT_ENERGY",
    "from_case_file",
    "from_geometry",
    "parameter_entry",
    "strip_targets",
    "to_case",
]

#: Deformer and energy of a document started from a bare geometry file.
DEFAULT_DEFORMER: dict[str, Any] = {"name": "lattice", "padding": 0.1}
DEFAULT_ENERGY: dict[str, Any] = {"name": "elastic"}


def _absolute(value: str, base: Path) -> str:
    p = Path(value)
    return str(p if p.is_absolute() else (base / p).resolve())


def from_case_file(path: Path) -> dict[str, Any]:
    """The document of a parameterization file, with its file names made absolute.

    Parameters
    ----------
    path : pathlib.Path
        A ``.toml`` case file.

    Returns
    -------
    dict
        The file's tables (``energy = "name"`` becomes ``[energy] name = ...``).

    Raises
    ------
    FileFormatError
        The file cannot be read or is not TOML.
    """
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(path, f"cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(path, f"not a TOML file: {exc}") from None
    base = path.resolve().parent
    if isinstance(doc.get("geometry"), str):
        doc["geometry"] = _absolute(doc["geometry"], base)
    deformer = doc.get("deformer")
    if isinstance(deformer, str):
        doc["deformer"] = {"name": deformer}
    elif isinstance(deformer, dict) and isinstance(deformer.get("file"), str):
        deformer["file"] = _absolute(deformer["file"], base)
    if isinstance(doc.get("energy"), str):
        doc["energy"] = {"name": doc["energy"]}
    doc.setdefault("parameter", [])
    return doc


def from_geometry(path: Path, *, shape: int | list[int] = 6) -> dict[str, Any]:
    """A document holding a geometry file, the default lattice and energy, no parameters.

    Parameters
    ----------
    path : pathlib.Path
        A geometry file in a format :func:`shapeparam.io.read_geometry` reads.
    shape : int or list of int
        Lattice resolution (control points per axis).
    """
    return {
        "version": 1,
        "name": Path(path).stem,
        "geometry": str(Path(path).resolve()),
        "deformer": {**DEFAULT_DEFORMER, "shape": shape},
        "energy": dict(DEFAULT_ENERGY),
        "parameter": [],
    }


def to_case(doc: dict[str, Any], scratch: Path) -> Case:
    """Read a document into a :class:`~shapeparam.case.Case` with the CLI's validated reader.

    Parameters
    ----------
    doc : dict
        The document (absolute file names).
    scratch : pathlib.Path
        A private directory where the document is written to be read.

    Returns
    -------
    Case

    Raises
    ------
    FileFormatError
        Anything :func:`~shapeparam.case.load_case` refuses; the message names the key (and the
        parameter) instead of the scratch file.
    """
    path = scratch / "studio-case.toml"
    try:
        text = tomli_w.dumps(_plain(doc))
    except (TypeError, ValueError) as exc:
        raise InputError(f"the parameterization cannot be written as TOML: {exc}") from None
    path.write_text(text, encoding="utf-8")
    try:
        return load_case(path)
    except FileFormatError as exc:
        message = str(exc)
        prefix = str(path)
        if message.startswith(prefix):
            message = message[len(prefix) :].lstrip(":0123456789 ")
        raise FileFormatError("case", message) from None


def _plain(value: Any) -> Any:
    """Numbers that TOML can write (no numpy scalars; inf as float)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        return value.item()
    return value


def parameter_entry(doc: dict[str, Any], name: str) -> dict[str, Any]:
    """The ``[[parameter]]`` table named ``name``.

    Raises
    ------
    InputError
        No parameter has that name.
    """
    for entry in doc.get("parameter", []):
        if entry.get("name") == name:
            return entry
    raise InputError(f"no parameter named {name!r}")


def strip_targets(doc: dict[str, Any]) -> dict[str, Any]:
    """A copy of the document without targets: equal for documents of one parameter *set*."""
    out = copy.deepcopy(doc)
    for entry in out.get("parameter", []):
        entry.pop("target", None)
    return out

"""Which files the studio may write: names from its save dialog, inside the working directory."""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import InputError

__all__ = ["confine", "safe_upload_name"]

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,120}\Z")


def confine(name: object, workdir: Path, suffixes: tuple[str, ...]) -> Path:
    """The absolute path of ``name`` if it lies inside ``workdir`` and has an allowed suffix.

    Parameters
    ----------
    name : str
        A path relative to the working directory (sub-directories allowed, no ``..``, no
        absolute path, no symbolic link leading out).
    workdir : pathlib.Path
        The working directory (absolute, resolved).
    suffixes : tuple of str
        Allowed suffixes (``(".toml",)``).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InputError
        Naming the path and why it is refused.
    """
    if not isinstance(name, str) or not name.strip():
        raise InputError("give a file name inside the working directory")
    rel = Path(name)
    if rel.is_absolute() or any(part in ("..", "") for part in rel.parts) or "\\" in name:
        raise InputError(
            f"`{name}`: only names inside the working directory are allowed "
            "(no absolute paths, no '..')"
        )
    if rel.suffix.lower() not in suffixes:
        raise InputError(f"`{name}`: the file name must end in {' or '.join(suffixes)}")
    path = (workdir / rel).resolve()
    if workdir != path.parent and workdir not in path.parents:
        raise InputError(f"`{name}` leads outside the working directory")
    if not path.parent.is_dir():
        raise InputError(f"`{name}`: the folder {rel.parent} does not exist")
    return path


def safe_upload_name(name: object, suffixes: tuple[str, ...]) -> str:
    """A plain file name for an uploaded file (no folders), with an allowed suffix.

    Raises
    ------
    InputError
        A name with folders, odd characters, or a suffix no geometry reader takes.
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise InputError(
            f"upload name {name!r}: use a plain file name (letters, digits, '.', '_', '-')"
        )
    suffix = Path(name).suffix.lower()
    if suffix not in suffixes:
        raise InputError(f"upload {name!r}: not a geometry file (use {', '.join(suffixes)})")
    return name

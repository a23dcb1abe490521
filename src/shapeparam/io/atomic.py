"""Safe output files: atomic replacement and refusal to overwrite an input.

Every writer in :mod:`shapeparam.io` opens its output through :func:`atomic_write`.  The data go
to a temporary file in the destination directory, which is flushed, synced and moved over the
destination with :func:`os.replace` only when the writer finished without an exception.  An
interrupted or failed write therefore leaves no half-written file behind, and an existing file
at the destination stays exactly as it was.  While it writes, it holds the destination's advisory
lock (:mod:`shapeparam.io.locking`): a second process writing the same file waits for the first
to finish (bounded) or fails with an error naming the holder, instead of racing it.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from ..errors import FileFormatError, InputError
from .locking import output_lock

__all__ = ["atomic_write", "refuse_overwrite"]

PathLike = str | os.PathLike[str]

_MODES = ("w", "wb")


def _open_temporary(directory: Path, name: str) -> tuple[int, Path]:
    """Create a fresh temporary file next to the destination; return its descriptor and path.

    The file is created with mode 0o666 filtered by the umask, like an ordinary ``open(.., "w")``.
    """
    stem = name if len(name) <= 200 else name[:200]  # the temporary name must fit too
    for _ in range(100):
        tmp = directory / f".{stem}.{secrets.token_hex(6)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        return fd, tmp
    raise FileFormatError(directory / name, "cannot create a temporary file next to it")


def _publish(tmp: Path, dest: Path, overwrite: bool) -> None:
    """Move the finished temporary file ``tmp`` to ``dest``."""
    if overwrite:
        os.replace(tmp, dest)
        return
    try:  # a hard link refuses atomically when the destination exists
        os.link(tmp, dest)
    except FileExistsError:
        raise InputError(f"`{dest}` exists and overwrite=False") from None
    except OSError:  # file system without hard links: check, then rename
        if dest.exists():
            raise InputError(f"`{dest}` exists and overwrite=False") from None
        os.replace(tmp, dest)
        return
    tmp.unlink()


@contextlib.contextmanager
def atomic_write(
    path: PathLike,
    *,
    mode: str = "w",
    overwrite: bool = True,
    encoding: str = "utf-8",
    lock_timeout: float | None = None,
) -> Iterator[IO[Any]]:
    """Open ``path`` for writing so that it only appears once the write succeeded.

    Parameters
    ----------
    path : str or os.PathLike
        Destination file.  Its directory must exist.  A symbolic link is written through: its
        target is replaced, the link stays.
    mode : {"w", "wb"}
        Text or binary output.
    overwrite : bool
        Whether an existing file at ``path`` may be replaced.  With ``False`` the check is made
        before anything is written and again, atomically where the file system allows, when the
        file is moved into place.
    encoding : str
        Text encoding for ``mode="w"``.  Newlines are written as ``"\\n"`` on every platform.
    lock_timeout : float, optional
        Seconds to wait while another process holds the destination's lock
        (:func:`shapeparam.io.locking.lock_timeout`: ``SHAPEPARAM_LOCK_TIMEOUT``, else 10).

    Yields
    ------
    file object
        The temporary file; write to it as to ``open(path, mode)``.

    Raises
    ------
    InputError
        ``mode`` is not one of the two modes, or ``path`` exists and ``overwrite`` is false.
    FileFormatError
        The directory does not exist or the operating system refused the write; the message names
        the file.
    FileLockedError
        Another process kept the destination locked for longer than ``lock_timeout``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "note.txt"
    >>> with atomic_write(out) as fh:
    ...     _ = fh.write("complete\\n")
    >>> out.read_text()
    'complete\\n'
    """
    if mode not in _MODES:
        raise InputError(f"`mode` must be one of {_MODES}, got {mode!r}")
    dest = Path(path)
    if dest.is_symlink():  # write through the link, keep the link itself
        dest = dest.resolve()
    directory = dest.parent
    if not directory.is_dir():
        raise FileFormatError(dest, f"cannot write: directory {str(directory)!r} does not exist")
    if dest.is_dir():
        raise FileFormatError(dest, "cannot write: it is a directory")
    if not overwrite and dest.exists():
        raise InputError(f"`{dest}` exists and overwrite=False")
    with output_lock(dest, lock_timeout):
        if not overwrite and dest.exists():  # written by the process we waited for
            raise InputError(f"`{dest}` exists and overwrite=False")
        with _write_unlocked(dest, mode, overwrite, encoding) as handle:
            yield handle


@contextlib.contextmanager
def _write_unlocked(dest: Path, mode: str, overwrite: bool, encoding: str) -> Iterator[IO[Any]]:
    """The temporary-file-and-rename part of :func:`atomic_write` (the caller holds the lock)."""
    directory = dest.parent
    try:
        fd, tmp = _open_temporary(directory, dest.name)
    except OSError as exc:
        raise FileFormatError(dest, f"cannot write: {exc.strerror or exc}") from exc
    try:
        if mode == "wb":
            handle: IO[Any] = os.fdopen(fd, "wb")
        else:
            handle = os.fdopen(fd, "w", encoding=encoding, newline="\n")
    except BaseException:
        os.close(fd)
        tmp.unlink(missing_ok=True)
        raise
    try:
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        _publish(tmp, dest, overwrite)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise FileFormatError(dest, f"cannot write: {exc.strerror or exc}") from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _as_paths(inputs: PathLike | Iterable[PathLike] | None) -> list[Path]:
    if inputs is None:
        return []
    if isinstance(inputs, str | os.PathLike):
        return [Path(inputs)]
    return [Path(p) for p in inputs]


def _same_file(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:  # hard links, case-insensitive file systems
        return os.path.samefile(a, b)
    except OSError:
        return False


def refuse_overwrite(
    out: PathLike,
    inputs: PathLike | Iterable[PathLike] | None,
    force: bool = False,
) -> Path:
    """Refuse an output path that is one of the input files, unless ``force``.

    Parameters
    ----------
    out : str or os.PathLike
        The output file about to be written.
    inputs : path or iterable of paths
        The files the run reads (geometry, parameterization, ...).
    force : bool
        Allow the overwrite anyway.

    Returns
    -------
    pathlib.Path
        ``out`` as a path.

    Raises
    ------
    InputError
        ``out`` resolves to the same file as an input and ``force`` is false.

    Examples
    --------
    >>> str(refuse_overwrite("wing_deformed.stl", ["wing.stl"]))
    'wing_deformed.stl'

    """
    dest = Path(out)
    if force:
        return dest
    for src in _as_paths(inputs):
        if _same_file(dest, src):
            raise InputError(
                f"refusing to overwrite the input file `{src}` with the output `{dest}`; "
                "choose another output path or force the overwrite (--force)"
            )
    return dest

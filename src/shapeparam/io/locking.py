"""Advisory locks on output files, so that two processes never write one file at once.

:func:`shapeparam.io.atomic.atomic_write` already guarantees that a reader sees one whole version
of a file.  The lock adds the other half: while a process writes ``out.stl`` (or a set of outputs
that belong together, see :func:`output_locks`), a second writer of the same file *waits*, at most
:func:`lock_timeout` seconds (default 10, ``SHAPEPARAM_LOCK_TIMEOUT`` sets another, ``0`` fails at
once), and then fails with :class:`~shapeparam.errors.FileLockedError` naming the file and the
process holding it.  Writes take milliseconds to seconds, so the wait serializes ordinary
collisions; a holder that keeps the file longer (a hung process, a huge write) is named instead of
being overtaken silently.

The lock is the operating system's lock (``flock`` on Unix, through :func:`filelock.lock_descriptor`)
on a hidden file ``.NAME.lock`` next to the output, which exists only while a write runs.  Its
holder removes it *before* unlocking, and a process that locks a file checks that it is still the
one at that name (else it starts over), so removing it never lets two writers in.  The lock file
holds one JSON line about its holder (process id, host, command, start time), which is what the
error message quotes.  A holder killed outright (``SIGKILL``) releases its lock with its last file
descriptor and leaves an empty, unlocked lock file that the next writer takes and removes.

Locks are re-entrant within a thread (a set of outputs locked by :func:`output_locks`, then each
written through :func:`atomic_write`) and exclusive between threads and processes.
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import hashlib
import json
import logging
import math
import os
import socket
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from ..errors import FileFormatError, FileLockedError, InputError

__all__ = ["DEFAULT_LOCK_TIMEOUT", "lock_path", "lock_timeout", "output_lock", "output_locks"]

#: Seconds a writer waits for another process's lock on the same output, by default.
DEFAULT_LOCK_TIMEOUT = 10.0

_ENV = "SHAPEPARAM_LOCK_TIMEOUT"

_POLL = 0.05  # seconds between two attempts while another process holds a lock

# errno values of a file system without flock (some network file systems)
_NO_LOCKS = frozenset(
    getattr(errno, name) for name in ("ENOSYS", "EOPNOTSUPP", "ENOLCK") if hasattr(errno, name)
)

_log = logging.getLogger(__name__)


class _LocksUnsupported(Exception):
    """The file system of an output cannot lock files."""


_held = threading.local()  # .locks: dict[lock file, depth] of this thread


def lock_timeout(timeout: float | None = None) -> float:
    """The time to wait for a lock: ``timeout``, else ``SHAPEPARAM_LOCK_TIMEOUT``, else 10 s.

    Parameters
    ----------
    timeout : float, optional
        Seconds; ``0`` fails at once when the file is locked.

    Returns
    -------
    float
        A finite number of seconds, at least 0.

    Raises
    ------
    InputError
        ``timeout`` (or the environment variable) is not a finite number of seconds >= 0.
    """
    where = "`lock_timeout`"
    if timeout is None:
        raw = os.environ.get(_ENV)
        if raw is None or not raw.strip():
            return DEFAULT_LOCK_TIMEOUT
        where = f"the environment variable {_ENV}"
        try:
            timeout = float(raw)
        except ValueError:
            raise InputError(f"{where} must be a number of seconds, got {raw!r}") from None
    try:
        value = float(timeout)
    except (TypeError, ValueError):
        raise InputError(f"{where} must be a number of seconds, got {timeout!r}") from None
    if not math.isfinite(value) or value < 0:
        raise InputError(f"{where} must be a finite number of seconds >= 0, got {timeout!r}")
    return value


def _canonical(path: str | os.PathLike[str]) -> Path:
    return Path(os.path.realpath(os.fspath(path)))


def lock_path(path: str | os.PathLike[str]) -> Path:
    """The lock file of the output ``path``: ``.NAME.lock`` in the same directory.

    A long name is shortened and completed with a digest of the full name, so the lock file's
    name fits where the output's does.

    Parameters
    ----------
    path : str or os.PathLike
        The output file (a symbolic link is followed: the file written is the one locked).

    Returns
    -------
    pathlib.Path
    """
    dest = _canonical(path)
    name = dest.name
    if len(name.encode()) > 200:
        digest = hashlib.sha256(name.encode()).hexdigest()[:16]
        name = f"{name.encode()[:160].decode(errors='ignore')}-{digest}"
    return dest.with_name(f".{name}.lock")


def _holder_record() -> str:
    since = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    command = " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else "python"
    record = {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "command": command[:300],
        "since": since,
    }
    return json.dumps(record) + "\n"


def _describe_holder(lock_file: Path) -> str:
    """Who holds ``lock_file``, from its holder record; ``"another process"`` if unreadable."""
    try:
        with open(lock_file, encoding="utf-8") as fh:
            record: dict[str, Any] = json.loads(fh.readline())
        who = f"process {int(record['pid'])} on {record['host']}"
        command = str(record.get("command", "")).strip()
        if command:
            who += f" (`{command}`)"
        if record.get("since"):
            who += f", since {record['since']}"
        return who
    except (OSError, ValueError, KeyError, TypeError):
        return "another process"


def _registry() -> dict[str, int]:
    locks = getattr(_held, "locks", None)
    if locks is None:
        locks = _held.locks = {}
    return locks


def _still_linked(fd: int, lock_file: Path) -> bool:
    """Whether the locked descriptor ``fd`` is still the file at ``lock_file``.

    The last holder removes the lock file while it holds the lock; a process that opened the old
    file before and locks it afterwards finds it unlinked and starts over on a new one.
    """
    mine = os.fstat(fd)
    try:
        there = os.stat(lock_file, follow_symlinks=False)
    except FileNotFoundError:
        return False
    return mine.st_nlink > 0 and (mine.st_dev, mine.st_ino) == (there.st_dev, there.st_ino)


def _acquire(lock_file: Path, wait: float) -> int | None:
    """Lock ``lock_file``; its descriptor, or None when another holder kept it ``wait`` s."""
    from filelock import lock_descriptor, unlock_descriptor

    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    deadline = time.monotonic() + wait
    while True:
        fd = os.open(lock_file, flags, 0o644)
        try:
            try:
                locked = lock_descriptor(fd, blocking=False)
            except OSError as exc:
                if exc.errno in _NO_LOCKS:
                    raise _LocksUnsupported(exc) from exc
                raise
            if locked:
                if _still_linked(fd, lock_file):
                    return fd
                unlock_descriptor(fd)  # removed by its last holder meanwhile: a fresh one
                os.close(fd)
                continue
        except BaseException:
            os.close(fd)
            raise
        os.close(fd)
        if time.monotonic() >= deadline:
            return None
        time.sleep(min(_POLL, max(deadline - time.monotonic(), 0.0)))


def _release(fd: int, lock_file: Path) -> None:
    """Remove the lock file while still holding it, then unlock (see :func:`_still_linked`)."""
    from filelock import unlock_descriptor

    try:
        if os.name != "nt":  # an open file cannot be removed there; the empty file stays
            with contextlib.suppress(FileNotFoundError):
                os.unlink(lock_file)
        else:
            os.ftruncate(fd, 0)
    finally:
        try:
            unlock_descriptor(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def output_lock(path: str | os.PathLike[str], timeout: float | None = None) -> Iterator[Path]:
    """Hold the advisory lock of the output ``path`` for the duration of the block.

    Parameters
    ----------
    path : str or os.PathLike
        The output file.  Its directory must exist.
    timeout : float, optional
        Seconds to wait for another holder (see :func:`lock_timeout`).

    Yields
    ------
    pathlib.Path
        The lock file.

    Raises
    ------
    FileLockedError
        Another process (or thread) held the lock for longer than ``timeout``; the message names
        the output file and the holder.
    FileFormatError
        The lock file cannot be created (a read-only directory, ...).
    InputError
        A bad ``timeout``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "shape.dat"
    >>> with output_lock(out) as lock:
    ...     lock.name
    '.shape.dat.lock'
    >>> lock.exists()
    False
    """
    wait = lock_timeout(timeout)
    lock_file = lock_path(path)
    key = os.fspath(lock_file)
    held = _registry()
    if key in held:  # re-entrant within this thread
        held[key] += 1
        try:
            yield lock_file
        finally:
            held[key] -= 1
        return
    if not lock_file.parent.is_dir():
        raise FileFormatError(
            Path(path), f"cannot write: directory {str(Path(path).parent)!r} does not exist"
        )
    try:
        fd = _acquire(lock_file, wait)
    except _LocksUnsupported as exc:
        with contextlib.suppress(OSError):
            os.unlink(lock_file)
        _log.warning(
            "%s: its file system cannot lock files (%s); written without a lock",
            Path(path),
            exc.__cause__,
        )
        yield lock_file
        return
    except OSError as exc:
        raise FileFormatError(Path(path), f"cannot write: {exc.strerror or exc}") from exc
    if fd is None:
        holder = _describe_holder(lock_file)
        hint = (
            f"waited {wait:g} s; set {_ENV} to wait longer"
            if wait > 0
            else f"did not wait ({_ENV}=0)"
        )
        raise FileLockedError(Path(path), f"is being written by {holder}; {hint}", holder=holder)
    held[key] = 1
    try:
        with contextlib.suppress(OSError):  # the record is for messages; the lock is the flock
            os.ftruncate(fd, 0)
            os.pwrite(fd, _holder_record().encode(), 0)
        yield lock_file
    finally:
        del held[key]
        _release(fd, lock_file)


@contextlib.contextmanager
def output_locks(
    paths: Iterable[str | os.PathLike[str]], timeout: float | None = None
) -> Iterator[list[Path]]:
    """Hold the locks of several outputs at once (for a set written all or nothing).

    The locks are taken in one canonical order, so two processes locking overlapping sets never
    wait on each other in a cycle.

    Parameters
    ----------
    paths : iterable of str or os.PathLike
        The output files.
    timeout : float, optional
        Seconds to wait for each lock (see :func:`lock_timeout`).

    Yields
    ------
    list of pathlib.Path
        The lock files, in the order taken.

    Raises
    ------
    FileLockedError
        One of the outputs stayed locked by another process; the locks taken are released.
    """
    ordered = sorted({os.fspath(_canonical(p)): p for p in paths}.items())
    with contextlib.ExitStack() as stack:
        yield [stack.enter_context(output_lock(p, timeout)) for _, p in ordered]

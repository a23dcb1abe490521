"""What the ``shapeparam`` command guarantees about its output, whatever goes wrong.

* With ``--json``, stdout holds exactly one JSON document: the command's result, or
  ``{"ok": false, "error": ..., "type": ..., "exit_code": ...}`` for a usage error, a
  shapeparam error or an internal error.  From the moment the ``--json`` flag of a workflow
  command is parsed until the command ends, file descriptor 1 points at stderr, so messages
  printed by compiled libraries (OpenBLAS, SuperLU) cannot reach stdout; the JSON document
  goes to the saved original stdout.
* Numerical warnings (overflow, invalid value) never reach the user: every result is checked
  for finiteness where it is made, and a problem is an error naming the culprit.
* An unexpected exception is reported in one line as an internal error (exit code 70) without
  a traceback or the package's file paths; ``SHAPEPARAM_DEBUG=1`` shows the traceback.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import traceback
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import click

__all__ = [
    "EXIT_INTERNAL",
    "EXIT_TARGETS_NOT_MET",
    "Terminated",
    "activate_json_stdout",
    "json_stdout",
    "json_stream",
    "quiet_numerics",
    "report",
    "session",
    "terminate_cleanly",
    "wants_json",
]

#: Exit code when targets are not met and ``--best-fit`` was not given.
EXIT_TARGETS_NOT_MET = 3
#: Exit code of an internal error (a bug: please report it).
EXIT_INTERNAL = 70

_stream: IO[str] | None = None


def wants_json(args: list[str]) -> bool:
    """Whether ``--json`` is among the options (before a ``--`` separator)."""
    head = args[: args.index("--")] if "--" in args else args
    return "--json" in head


def json_stream() -> IO[str]:
    """Where the JSON document goes: the original stdout while :func:`json_stdout` is active."""
    return _stream if _stream is not None else sys.stdout


@contextlib.contextmanager
def quiet_numerics() -> Iterator[None]:
    """No numpy floating-point warnings for the duration of a command."""
    import numpy as np

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


@contextlib.contextmanager
def json_stdout(active: bool) -> Iterator[None]:
    """Point file descriptor 1 at stderr and keep the real stdout for the JSON document.

    Only when stdout is the process's file descriptor 1 (not under a test runner's capture).
    """
    global _stream
    try:
        real = active and sys.stdout.fileno() == 1
    except (AttributeError, OSError, ValueError):
        real = False
    if not real:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    _stream = os.fdopen(os.dup(saved), "w", encoding="utf-8")
    try:
        yield
    finally:
        try:
            _stream.flush()
            _stream.close()
        finally:
            _stream = None
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


_session: contextlib.ExitStack | None = None


@contextlib.contextmanager
def session() -> Iterator[None]:
    """The span of one command: what :func:`activate_json_stdout` starts ends with it."""
    global _session
    outer, _session = _session, contextlib.ExitStack()
    try:
        with _session:
            yield
    finally:
        _session = outer


def activate_json_stdout() -> None:
    """Called by ``--json`` flags when parsed: fd 1 to stderr until the command ends."""
    if _session is not None and _stream is None:
        _session.enter_context(json_stdout(True))


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: unwinds like ``KeyboardInterrupt`` so that every
    ``finally`` runs (temporary output files are removed, no partial output is left)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def terminate_cleanly() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP (what ``timeout`` and batch schedulers send) into
    :class:`Terminated` for the duration of a command (main thread only)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Terminated(signum)

    names = [n for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n)]
    old = {n: signal.signal(getattr(signal, n), handler) for n in names}
    try:
        yield
    finally:
        for n, h in old.items():
            signal.signal(getattr(signal, n), h)


def _scrub(message: str) -> str:
    """Remove the package's own file paths from a message."""
    root = str(Path(__file__).resolve().parents[1])
    return message.replace(root + os.sep, "shapeparam/").replace(root, "shapeparam")


def _classify(exc: BaseException) -> tuple[int, str, str, dict[str, Any]]:
    """``(exit code, type name, message, extra JSON fields)`` of a failure."""
    from ..errors import ShapeParamError

    if isinstance(exc, Terminated):
        import signal

        name = signal.Signals(exc.signum).name
        return 128 + exc.signum, "Terminated", f"terminated by {name}; no partial output left", {}
    if isinstance(exc, (click.exceptions.Abort, KeyboardInterrupt)):
        return 130, "Interrupted", "interrupted", {}
    if isinstance(exc, click.UsageError):
        return exc.exit_code, "UsageError", exc.format_message(), {}
    if isinstance(exc, click.ClickException):
        return exc.exit_code, type(exc).__name__, exc.format_message(), {}
    if isinstance(exc, ShapeParamError):
        extra: dict[str, Any] = {}
        code = int(getattr(exc, "exit_code", 1))
        missed = getattr(exc, "missed", None)
        if missed:
            extra["missed"] = missed
        return code, type(exc).__name__, _scrub(str(exc)), extra
    if isinstance(exc, MemoryError):
        return 1, "MemoryError", "out of memory: the problem is too large for this machine", {}
    return (
        EXIT_INTERNAL,
        "InternalError",
        _scrub(f"internal error ({type(exc).__name__}: {exc}); please report it"),
        {},
    )


def report(exc: BaseException, as_json: bool) -> int:
    """Tell the user what went wrong (stderr; and stdout as JSON with ``--json``)."""
    if isinstance(exc, click.exceptions.Exit):  # --help, --version
        return exc.exit_code
    if isinstance(exc, SystemExit):
        return exc.code if isinstance(exc.code, int) else 1
    code, kind, message, extra = _classify(exc)
    if os.environ.get("SHAPEPARAM_DEBUG") and code == EXIT_INTERNAL:
        traceback.print_exception(exc, file=sys.stderr)
    if isinstance(exc, click.UsageError) and not as_json:
        exc.show()
    else:
        click.echo(f"error: {message}", err=True)
    if as_json:
        doc = {"ok": False, "error": message, "type": kind, "exit_code": code, **extra}
        stream = json_stream()
        stream.write(json.dumps(doc, indent=2, allow_nan=False, default=str) + "\n")
        stream.flush()
    return code

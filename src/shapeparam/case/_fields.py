"""Typed access to a parsed TOML document, with errors that name the file, line and key.

A :class:`Source` is one parameterization file: its path, its parsed data and the line of every
key (:class:`~shapeparam.case._locate.KeyLines`).  A :class:`Node` is one table of it at a path
(``("parameter", 2)``); its getters check types and ranges and raise
:class:`~shapeparam.errors.FileFormatError` with ``file:line``, the key, and — for a misspelled
key or an unknown choice — the closest valid names (:func:`difflib.get_close_matches`) and the
full list.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path as FilePath
from typing import Any

from ..errors import FileFormatError
from ._locate import KeyLines, Path

__all__ = ["MISSING", "Node", "Source", "suggest"]

MISSING: Any = object()

_TOML_LINE = re.compile(r"\(at line (\d+), column (\d+)\)")


def suggest(word: str, choices: Iterable[str]) -> str:
    """``"; did you mean 'x'?"``, else the valid names (a few of them when there are many;
    empty when there are no choices)."""
    options = sorted({str(c) for c in choices})
    if not options:
        return ""
    w = str(word).lower()
    close = difflib.get_close_matches(str(word), options, n=3, cutoff=0.6)
    close += [c for c in options if w and c.lower().startswith(w) and c not in close]
    close = close[:3] or (options if len(options) == 1 else [])
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    if len(options) <= 12:
        return f"{hint} (valid: {', '.join(options)})"
    if close:  # the closest names only, not a long list of every name
        return hint
    return f" ({len(options)} valid names, e.g. {', '.join(options[:6])}, ...)"


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


class Source:
    """A parsed parameterization file.

    Parameters
    ----------
    path : pathlib.Path
        The file (for messages and for resolving relative paths).
    text : str
        Its contents.

    Raises
    ------
    FileFormatError
        The text is not valid TOML (with the line tomllib reports).
    """

    def __init__(self, path: FilePath, text: str) -> None:
        self.path = path
        try:
            self.data: dict[str, Any] = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            msg = str(exc)
            m = _TOML_LINE.search(msg)
            line = int(m.group(1)) if m else None
            msg = _TOML_LINE.sub("", msg).strip()
            raise FileFormatError(path, f"not valid TOML: {msg}", line=line) from None
        self.lines = KeyLines(text)

    @classmethod
    def read(cls, path: str | FilePath) -> Source:
        """Read and parse a file; unreadable files raise :class:`FileFormatError`."""
        p = FilePath(path)
        try:
            raw = p.read_bytes()
        except OSError as exc:
            raise FileFormatError(p, f"cannot read: {exc.strerror or exc}") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            line = raw[: exc.start].count(b"\n") + 1
            raise FileFormatError(p, "not UTF-8 text", line=line) from None
        return cls(p, text)

    def root(self) -> Node:
        """The whole document as a :class:`Node`."""
        return Node(self, (), self.data)

    def error(self, path: Path, message: str) -> FileFormatError:
        """A :class:`FileFormatError` at the line of ``path``."""
        return FileFormatError(self.path, message, line=self.lines.line(path))


class Node:
    """One table of a :class:`Source`, at ``path``.

    Parameters
    ----------
    source : Source
    path : tuple
        Keys (and array indices) from the document root.
    data : dict
        The table.
    label : str, optional
        How messages call the table (default: the dotted path).
    """

    def __init__(
        self, source: Source, path: Path, data: dict[str, Any], label: str | None = None
    ) -> None:
        self.source = source
        self.path = tuple(path)
        self.data = data
        self.label = label or self._default_label()

    def _default_label(self) -> str:
        if not self.path:
            return "the top level"
        out = ""
        for part in self.path:
            out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
        return f"[{out}]"

    # ------------------------------------------------------------------ errors
    def where(self, key: str | None = None) -> str:
        """``"[deformer] key `shape`"``: the table and key, for messages."""
        return self.label if key is None else f"{self.label} key `{key}`"

    def error(self, key: str | None, message: str) -> FileFormatError:
        """An error at ``key`` (or at the table when ``key`` is None)."""
        path = self.path if key is None else self.path + (key,)
        return self.source.error(path, f"{self.where(key)}: {message}")

    def blame(self, exc: BaseException) -> FileFormatError:
        """The library error ``exc`` at the key it is about (named in backticks, or the
        ``components`` of a component error), else at the table."""
        message = str(exc)
        key = next((k for k in self.data if f"`{k}`" in message), None)
        if key is None and "component" in message and "components" in self.data:
            key = "components"
        if key is None and "target" in message and "target" in self.data:
            key = "target"
        return self.error(key, message)

    def check_keys(self, allowed: Iterable[str]) -> None:
        """Reject keys not in ``allowed``, suggesting the closest valid ones."""
        allowed = set(allowed)
        for key in self.data:
            if key not in allowed:
                raise self.error(key, "unknown key" + suggest(key, allowed))

    # ------------------------------------------------------------------ access
    def __contains__(self, key: str) -> bool:
        return key in self.data

    def __iter__(self) -> Iterator[str]:
        return iter(self.data)

    def keys(self) -> list[str]:
        return list(self.data)

    def raw(self, key: str, default: Any = MISSING) -> Any:
        """The value as parsed; a missing key without ``default`` is an error."""
        if key in self.data:
            return self.data[key]
        if default is MISSING:
            raise self.error(None, f"missing key `{key}`")
        return default

    def _expect(self, key: str, value: Any, what: str) -> FileFormatError:
        return self.error(key, f"must be {what}, got {_type_name(value)} {value!r}")

    def string(
        self, key: str, default: Any = MISSING, *, choices: Sequence[str] | None = None
    ) -> Any:
        """A string, optionally one of ``choices``."""
        value = self.raw(key, default)
        if value is default and key not in self.data:
            return value
        if not isinstance(value, str):
            raise self._expect(key, value, "a string")
        if choices is not None and value not in choices:
            raise self.error(key, f"unknown choice {value!r}" + suggest(value, choices))
        return value

    def number(
        self,
        key: str,
        default: Any = MISSING,
        *,
        low: float | None = None,
        high: float | None = None,
        finite: bool = True,
    ) -> Any:
        """A float (integers accepted), optionally within ``[low, high]``."""
        value = self.raw(key, default)
        if value is default and key not in self.data:
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self._expect(key, value, "a number")
        x = float(value)
        if finite and not math.isfinite(x):
            raise self.error(key, f"must be finite, got {value!r}")
        if low is not None and x < low:
            raise self.error(key, f"must be at least {low}, got {value!r}")
        if high is not None and x > high:
            raise self.error(key, f"must be at most {high}, got {value!r}")
        return x

    def integer(self, key: str, default: Any = MISSING, *, low: int | None = None) -> Any:
        """An integer, optionally at least ``low``."""
        value = self.raw(key, default)
        if value is default and key not in self.data:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise self._expect(key, value, "an integer")
        if low is not None and value < low:
            raise self.error(key, f"must be at least {low}, got {value}")
        return int(value)

    def boolean(self, key: str, default: Any = MISSING) -> Any:
        """``true`` or ``false``."""
        value = self.raw(key, default)
        if value is default and key not in self.data:
            return value
        if not isinstance(value, bool):
            raise self._expect(key, value, "true or false")
        return value

    def numbers(
        self, key: str, default: Any = MISSING, *, size: int | None = None, finite: bool = True
    ) -> Any:
        """A flat array of numbers, optionally of length ``size``."""
        value = self.raw(key, default)
        if value is default and key not in self.data:
            return value
        what = f"an array of {size} numbers" if size is not None else "an array of numbers"
        if not isinstance(value, list) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in value
        ):
            raise self._expect(key, value, what)
        if size is not None and len(value) != size:
            raise self.error(key, f"must be {what}, got {len(value)}")
        out = [float(v) for v in value]
        if finite and not all(math.isfinite(v) for v in out):
            raise self.error(key, f"must hold finite numbers, got {value!r}")
        return out

    def integers(
        self, key: str, default: Any = MISSING, *, size: int | None = None, min_size: int = 0
    ) -> Any:
        """A flat array of integers."""
        value = self.raw(key, default)
        if value is default and key not in self.data:
            return value
        if not isinstance(value, list) or not all(
            isinstance(v, int) and not isinstance(v, bool) for v in value
        ):
            raise self._expect(key, value, "an array of integers (vertex indices)")
        if size is not None and len(value) != size:
            raise self.error(key, f"must hold {size} integers, got {len(value)}")
        if len(value) < min_size:
            raise self.error(key, f"must hold at least {min_size} integers, got {len(value)}")
        return [int(v) for v in value]

    def matrix(self, key: str, default: Any = MISSING, *, columns: int | None = None) -> Any:
        """An array of equally long arrays of numbers (rows)."""
        value = self.raw(key, default)
        if value is default and key not in self.data:
            return value
        ok = (
            isinstance(value, list)
            and value
            and all(
                isinstance(r, list)
                and all(isinstance(v, int | float) and not isinstance(v, bool) for v in r)
                for r in value
            )
        )
        if not ok:
            raise self._expect(key, value, "an array of arrays of numbers")
        widths = {len(r) for r in value}
        if len(widths) != 1 or (columns is not None and widths != {columns}):
            want = f"{columns} numbers" if columns is not None else "the same length"
            raise self.error(key, f"every row must hold {want}, got rows of {sorted(widths)}")
        return [[float(v) for v in r] for r in value]

    def table(self, key: str, default: Any = MISSING, *, label: str | None = None) -> Any:
        """A sub-table as a :class:`Node`."""
        value = self.raw(key, default)
        if value is default and key not in self.data:
            return value
        if not isinstance(value, Mapping):
            raise self._expect(key, value, "a table")
        return Node(
            self.source,
            self.path + (key,),
            dict(value),
            label=label or f"{self.label}, table `{key}`",
        )

    def entry(self, key: str, index: int, label: str) -> Node:
        """Entry ``index`` of the array of tables ``key`` (``[[parameter]]``) as a node."""
        data = self.data[key][index]
        return Node(self.source, self.path + (key, index), dict(data), label=label)

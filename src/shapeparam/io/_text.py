"""Shared helpers of the ASCII readers: reading, decoding and checked number parsing.

Every failure is a :class:`~shapeparam.errors.FileFormatError` naming the file and the line;
the parsers below never let a raw ``ValueError``/``IndexError`` escape.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import FileFormatError

__all__ = ["Row", "data_rows", "decode", "fmt_float", "fmt_row", "parse_rows", "read_bytes"]

Row = tuple[int, str]
"""A line of text with its 1-based line number."""


class Rows(Sequence[Row]):
    """The non-blank lines of a text, as ``(line number, text)`` pairs.

    Slicing gives a cheap contiguous view; line numbers are only worked out when asked for (they
    are needed for error messages), so parsing a large valid file costs no per-line bookkeeping.
    """

    def __init__(self, lines: list[str], texts: list[str]) -> None:
        self._lines, self._texts = lines, texts  # all lines, non-blank lines
        self._lo, self._hi = 0, len(texts)
        self._dense = len(lines) == len(texts)  # no blank line: row k is line k + 1
        self._numbers: list[list[int]] = []  # filled on demand, shared with views

    def __len__(self) -> int:
        return self._hi - self._lo

    def __getitem__(self, key):  # type: ignore[override]
        if isinstance(key, slice):
            lo, hi, step = key.indices(len(self))
            if step != 1:
                raise ValueError("Rows slices must be contiguous")
            view = object.__new__(Rows)
            view.__dict__.update(self.__dict__)
            view._lo, view._hi = self._lo + lo, self._lo + max(hi, lo)
            return view
        k = key + len(self) if key < 0 else key
        if not 0 <= k < len(self):
            raise IndexError(key)
        return self._number(self._lo + k), self._texts[self._lo + k]

    @property
    def texts(self) -> list[str]:
        """The lines' text."""
        return self._texts[self._lo : self._hi]

    def _number(self, k: int) -> int:
        if self._dense:
            return k + 1
        if not self._numbers:
            self._numbers.append([i + 1 for i, line in enumerate(self._lines) if not _blank(line)])
        return self._numbers[0][k]


def _blank(line: str) -> bool:
    return not line or line.isspace()


def read_bytes(path: str | os.PathLike[str]) -> bytes:
    """Read a whole file, turning I/O failures and an empty file into :class:`FileFormatError`."""
    p = Path(path)
    try:
        if p.exists() and not p.is_dir() and not p.is_file():  # would block (FIFO) or never end
            raise FileFormatError(p, "cannot read: not a regular file (a FIFO, device or socket)")
        data = p.read_bytes()
    except FileNotFoundError:
        raise FileFormatError(p, "cannot read: no such file") from None
    except IsADirectoryError:
        raise FileFormatError(p, "cannot read: it is a directory") from None
    except OSError as exc:
        raise FileFormatError(p, f"cannot read: {exc.strerror or exc}") from exc
    if not data.strip():
        raise FileFormatError(p, "the file is empty")
    return data


def decode(path: str | os.PathLike[str], data: bytes) -> str:
    """Decode text as UTF-8, falling back to Latin-1 (which accepts any byte)."""
    if b"\x00" in data:
        raise FileFormatError(
            path,
            "binary data (a NUL byte) in a text file",
            line=_line_of_byte(data, data.index(b"\x00")),
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _line_of_byte(data: bytes, offset: int) -> int:
    return data.count(b"\n", 0, offset) + 1


def data_rows(text: str) -> Rows:
    """The non-blank lines of ``text`` with their 1-based line numbers."""
    lines = text.splitlines()
    return Rows(lines, [line for line in lines if not _blank(line)])


def parse_rows(
    path: str | os.PathLike[str],
    rows: Rows,
    ncols: int,
    *,
    what: str,
    columns: str,
    dtype: type = np.float64,
    first: int = 0,
) -> NDArray:
    """Parse ``rows`` of exactly ``ncols`` numbers each into a ``(len(rows), ncols)`` array.

    Parameters
    ----------
    path : path
        The file, for error messages.
    rows : Rows
        The lines to parse, with their line numbers.
    ncols : int
        Numbers expected on each line.
    what : str
        Name of one row in messages ("vertex", "triangle", ...).
    columns : str
        What the numbers are, for messages ("x y z").
    dtype : {numpy.float64, numpy.int64}
        Floats must be finite; integers must be written as integers.
    first : int
        Number of the first row in messages (rows are counted from it).

    Returns
    -------
    (len(rows), ncols) ndarray of ``dtype``
    """
    tokens = " ".join(rows.texts).split()
    if len(tokens) != len(rows) * ncols:
        for k, (lineno, line) in enumerate(rows):
            got = len(line.split())
            if got != ncols:
                raise FileFormatError(
                    path,
                    f"{what} {first + k} has {got} values, expected {ncols} ({columns})",
                    line=lineno,
                )
    kind = "number" if dtype is np.float64 else "integer"
    try:
        values = np.array(tokens, dtype=dtype)
    except (ValueError, OverflowError):
        for k, (lineno, line) in enumerate(rows):
            try:
                np.array(line.split(), dtype=dtype)
            except (ValueError, OverflowError):
                bad = next(t for t in line.split() if not _parses(t, dtype))
                raise FileFormatError(
                    path, f"{what} {first + k}: {bad!r} is not a valid {kind}", line=lineno
                ) from None
        raise  # pragma: no cover - the loop above always finds the culprit
    values = values.reshape(len(rows), ncols)
    if dtype is np.float64:
        bad_rows = ~np.isfinite(values).all(axis=1)
        if bad_rows.any():
            k = int(np.flatnonzero(bad_rows)[0])
            raise FileFormatError(
                path,
                f"{what} {first + k} has a non-finite coordinate: {rows[k][1].strip()!r}",
                line=rows[k][0],
            )
    return values


def _parses(token: str, dtype: type) -> bool:
    try:
        np.array([token], dtype=dtype)
    except (ValueError, OverflowError):
        return False
    return True


def fmt_float(x: float) -> str:
    """Shortest text that reads back as exactly ``x`` (Python's ``repr`` of a float)."""
    return repr(float(x))


def fmt_row(values: NDArray) -> str:
    """A row of floats, space-separated, each repr-exact."""
    return " ".join(repr(v) for v in np.asarray(values, dtype=np.float64).tolist())

"""Line numbers of keys in a TOML text (:mod:`tomllib` gives none).

:class:`KeyLines` scans the text once and records, for every table header and every
``key = value`` line, the 1-based line where it starts.  Keys are addressed by *paths* of the
parsed document: ``("deformer", "shape")`` or ``("parameter", 2, "station")`` — the integer is
the index in an array of tables (``[[parameter]]``).  Keys inside an inline table or an
array value are not scanned; :meth:`KeyLines.line` then answers with the longest recorded prefix
(the line of the enclosing key or table header), which is where a reader looks anyway.

Examples
--------
>>> text = 'geometry = "a.stl"\\n[[parameter]]\\nname = "le"\\n[[parameter]]\\nname = "te"\\n'
>>> lines = KeyLines(text)
>>> lines.line(("parameter", 1, "name")), lines.line(("parameter", 1)), lines.line(("geometry",))
(5, 4, 1)
"""

from __future__ import annotations

import re

__all__ = ["KeyLines", "Path"]

Path = tuple[str | int, ...]

_BARE = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPE = re.compile(r"\\(u[0-9A-Fa-f]{4}|U[0-9A-Fa-f]{8}|.)")
_SIMPLE = {"b": "\b", "t": "\t", "n": "\n", "f": "\f", "r": "\r", '"': '"', "\\": "\\"}


def _unescape(raw: str) -> str:
    """The value of a TOML basic string's body (escapes resolved)."""

    def one(m: re.Match[str]) -> str:
        code = m.group(1)
        if code[0] in "uU" and len(code) > 1:
            return chr(int(code[1:], 16))
        return _SIMPLE.get(code, code)

    return _ESCAPE.sub(one, raw)


def _parse_key(text: str, pos: int) -> tuple[list[str], int] | None:
    """A dotted key starting at ``pos``: its parts and the position after it (or None)."""
    parts: list[str] = []
    n = len(text)
    while True:
        while pos < n and text[pos] in " \t":
            pos += 1
        if pos >= n:
            return None
        ch = text[pos]
        if ch in "\"'":
            end = pos + 1
            while end < n and text[end] != ch:
                end += 2 if (ch == '"' and text[end] == "\\") else 1
            if end >= n:
                return None
            raw = text[pos + 1 : end]
            parts.append(_unescape(raw) if ch == '"' else raw)
            pos = end + 1
        else:
            m = _BARE.match(text, pos)
            if m is None:
                return None
            parts.append(m.group(0))
            pos = m.end()
        while pos < n and text[pos] in " \t":
            pos += 1
        if pos < n and text[pos] == ".":
            pos += 1
            continue
        return parts, pos


class KeyLines:
    """Where each table and key of a TOML document is written.

    Parameters
    ----------
    text : str
        The document (already known to parse).
    """

    def __init__(self, text: str) -> None:
        self._lines: dict[Path, int] = {}
        self._aot: dict[tuple[str, ...], int] = {}  # array-of-tables path -> entries seen
        self._scan(text)

    # ------------------------------------------------------------------ scanning
    def _table_path(self, parts: list[str], array: bool) -> Path:
        """Resolve a header's dotted name to a path with array indices (the latest entry)."""
        path: list[str | int] = []
        for i, part in enumerate(parts):
            path.append(part)
            key = tuple(p for p in path if isinstance(p, str))
            last = i == len(parts) - 1
            if array and last:
                index = self._aot.get(key, -1) + 1
                self._aot[key] = index
                path.append(index)
            elif key in self._aot:  # a sub-table of the latest array entry
                path.append(self._aot[key])
        return tuple(path)

    def _scan(self, text: str) -> None:
        table: Path = ()
        depth = 0  # bracket/brace depth of a value continuing over lines
        multiline: str | None = None  # open multi-line string delimiter
        for number, line in enumerate(text.splitlines(), start=1):
            pos = 0
            if multiline is None and depth == 0:
                stripped = line.lstrip()
                lead = len(line) - len(stripped)
                if stripped.startswith("[["):
                    parsed = _parse_key(line, lead + 2)
                    if parsed:
                        table = self._table_path(parsed[0], array=True)
                        self._lines.setdefault(table, number)
                        self._lines.setdefault(table[:-1], number)  # the array: its first entry
                    continue
                if stripped.startswith("["):
                    parsed = _parse_key(line, lead + 1)
                    if parsed:
                        table = self._table_path(parsed[0], array=False)
                        self._lines.setdefault(table, number)
                    continue
                parsed = _parse_key(line, lead)
                if parsed and parsed[1] < len(line) and line[parsed[1]] == "=":
                    self._lines.setdefault(table + tuple(parsed[0]), number)
                    pos = parsed[1] + 1
                elif not stripped or stripped.startswith("#"):
                    continue
            depth, multiline = self._value_state(line, pos, depth, multiline)

    @staticmethod
    def _value_state(
        line: str, pos: int, depth: int, multiline: str | None
    ) -> tuple[int, str | None]:
        """Bracket depth and open multi-line string after scanning ``line[pos:]``."""
        n = len(line)
        while pos < n:
            if multiline is not None:
                end = line.find(multiline, pos)
                if end < 0:
                    return depth, multiline
                pos, multiline = end + 3, None
                continue
            ch = line[pos]
            if ch == "#":
                break
            if line.startswith('"""', pos) or line.startswith("'''", pos):
                multiline = line[pos : pos + 3]
                pos += 3
                continue
            if ch in "\"'":
                end = pos + 1
                while end < n and line[end] != ch:
                    end += 2 if (ch == '"' and line[end] == "\\") else 1
                pos = end + 1
                continue
            if ch in "[{":
                depth += 1
            elif ch in "]}":
                depth = max(depth - 1, 0)
            pos += 1
        return depth, multiline

    # ------------------------------------------------------------------ queries
    def line(self, path: Path) -> int | None:
        """Line of ``path``, else of its longest recorded prefix; None if nothing matches."""
        p = tuple(path)
        while p:
            if p in self._lines:
                return self._lines[p]
            p = p[:-1]
        return None

    def exact(self, path: Path) -> int | None:
        """Line of exactly ``path`` (None when it is not written as a key or header)."""
        return self._lines.get(tuple(path))

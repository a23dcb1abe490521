"""Writing parameterization files: plain TOML data and a compact, readable layout.

:func:`plain` turns numpy arrays, tuples and numpy scalars into TOML-able Python values.
:func:`dumps` lays a document out the way people write these files by hand — top-level keys,
then ``[table]`` sections, then ``[[array]]`` entries, short arrays on one line, long ones
wrapped — formatting every scalar with :mod:`tomli_w` (floats repr-exact, so they read back
bit-identical), and checks that :mod:`tomllib` reads the text back to the same data.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from typing import Any

import numpy as np
import tomli_w

__all__ = ["dumps", "plain"]

WIDTH = 100


def plain(value: Any) -> Any:
    """A TOML-able copy of ``value`` (None entries of mappings are dropped).

    Raises
    ------
    TypeError
        A value TOML cannot hold (None inside an array, an arbitrary object).
    """
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return plain(value.item())
    if isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    raise TypeError(f"{type(value).__name__} value {value!r} cannot be written to TOML")


def _scalar(value: Any) -> str:
    return tomli_w.dumps({"v": value})[len("v = ") :].rstrip("\n")


def _key(key: str) -> str:
    return tomli_w.dumps({key: 0}).rsplit(" = ", 1)[0]


def _inline(value: Any, indent: int) -> str:
    """An inline value; arrays wrap at :data:`WIDTH` with hanging indentation."""
    if isinstance(value, Mapping):
        body = ", ".join(f"{_key(k)} = {_inline(v, indent)}" for k, v in value.items())
        return "{ " + body + " }" if body else "{}"
    if isinstance(value, list):
        items = [_inline(v, indent + 4) for v in value]
        one = "[" + ", ".join(items) + "]"
        if len(one) + indent <= WIDTH and "\n" not in one:
            return one
        pad = " " * (indent + 4)
        lines, current = [], ""
        for item in items:
            if "\n" in item or (current and len(pad) + len(current) + len(item) + 2 > WIDTH):
                if current:
                    lines.append(pad + current.rstrip())
                current = ""
            current += item + ", "
        if current:
            lines.append(pad + current.rstrip())
        return "[\n" + "\n".join(lines) + "\n" + " " * indent + "]"
    return _scalar(value)


def _is_aot(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, Mapping) for v in value)


def _short(value: Any) -> bool:
    """A table small enough to write inline (``{ a = 1, b = 2 }``) on one line."""
    text = _inline(value, 0)
    return len(text) <= WIDTH - 20 and "\n" not in text


def _is_section(value: Any) -> bool:
    return isinstance(value, Mapping) and not _short(value)


def _body(table: Mapping[str, Any]) -> list[str]:
    return [
        f"{_key(k)} = {_inline(v, 0)}"
        for k, v in table.items()
        if not _is_section(v) and not _is_aot(v)
    ]


def _sections(name: str, table: Mapping[str, Any], *, array: bool) -> list[str]:
    header = f"[[{name}]]" if array else f"[{name}]"
    out = [header, *_body(table)]
    for k, v in table.items():
        if _is_section(v):
            out += ["", *_sections(f"{name}.{_key(k)}", v, array=False)]
        elif _is_aot(v):
            for entry in v:
                out += ["", *_sections(f"{name}.{_key(k)}", entry, array=True)]
    return out


def dumps(document: Mapping[str, Any], *, header: str = "") -> str:
    """TOML text of ``document`` (already :func:`plain`), optionally after comment lines.

    Raises
    ------
    AssertionError
        The text would not read back as ``document`` (a bug, never a user error).
    """
    lines = [f"# {h}".rstrip() for h in header.splitlines()]
    body = [
        f"{_key(k)} = {_inline(v, 0)}"
        for k, v in document.items()
        if not isinstance(v, Mapping) and not _is_aot(v)
    ]
    if lines and body:
        lines.append("")
    lines += body
    for k, v in document.items():
        if isinstance(v, Mapping):  # top-level tables always get a header
            lines += ["", *_sections(_key(k), v, array=False)]
        elif _is_aot(v):
            for entry in v:
                lines += ["", *_sections(_key(k), entry, array=True)]
    text = "\n".join(lines).lstrip("\n") + "\n"
    if tomllib.loads(text) != document:  # pragma: no cover - a layout bug
        raise AssertionError("the TOML layout does not read back to the same data")
    return text

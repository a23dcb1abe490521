"""docs/your-own-geometry.md: every command and code block of the guide runs as written.

The blocks are run in order in an empty folder: ``toml`` blocks are saved under the file name
of their first comment line, each ``$ ...`` line of a ``console`` block is run (``shapeparam``
through :func:`shapeparam.cli.main`, ``python -c`` in-process) and must exit 0, ``python``
blocks are executed.  The error message the guide shows is checked against the real one.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from shapeparam.case import load_case
from shapeparam.cli import main
from shapeparam.errors import FileFormatError

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "your-own-geometry.md"


def _blocks() -> list[tuple[str, str]]:
    return re.findall(r"```(\w+)\n(.*?)```", GUIDE.read_text(), re.DOTALL)


def _run_command(line: str) -> None:
    argv = shlex.split(line)
    if argv[0] == "shapeparam":
        assert main(argv[1:]) == 0, line
    elif argv[:2] == ["python", "-c"]:
        exec(compile(argv[2], "<guide: python -c>", "exec"), {})  # noqa: S102 - our own guide
    else:  # pragma: no cover - a guide command the test does not know how to run
        pytest.fail(f"the guide runs {argv[0]!r}, which this test cannot run")


def test_every_block_of_the_guide_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    blocks = _blocks()
    assert {lang for lang, _ in blocks} >= {"console", "toml", "python"}
    commands = 0
    for lang, body in blocks:
        if lang == "toml":
            first = body.splitlines()[0]
            assert first.startswith("# "), "a toml block starts with '# <file name>'"
            (tmp_path / first[2:].strip()).write_text(body)
        elif lang == "console":
            for line in body.splitlines():
                if line.startswith("$ "):
                    _run_command(line[2:])
                    commands += 1
        elif lang == "python":
            exec(compile(body, str(GUIDE), "exec"), {})  # noqa: S102 - our own guide
    assert commands >= 5
    for name in (
        "wing.stl",
        "wing-deformed.stl",
        "wing-sensitivities.vtu",
        "wing-sensitivity.png",
        "wing-up.tri",
        "wing-saved.toml",
    ):
        assert (tmp_path / name).stat().st_size > 0, name


def test_the_error_the_guide_shows_is_the_real_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    toml = next(body for lang, body in _blocks() if lang == "toml")
    shown = next(body for lang, body in _blocks() if lang == "text" and "error:" in body).strip()
    m = re.match(r"error: (\S+?):(\d+): (.*?)$", shown)
    assert m, shown
    name, line, message = m.group(1), int(m.group(2)), m.group(3)
    wrong = re.search(r"key `(\w+)`", message).group(1)
    right = re.search(r"did you mean '(\w+)'", message).group(1)
    (tmp_path / name).write_text(toml.replace(f"{right} =", f"{wrong} =", 1))
    from shapeparam.wing.baseline import straight_wing, write_surface

    write_surface(straight_wing(n_span=9, n_chord=24, semispan=3.0), tmp_path / "wing.stl")
    with pytest.raises(FileFormatError) as info:
        load_case(name)
    assert info.value.line == line
    assert str(info.value) == f"{name}:{line}: {message}"

"""The Python blocks of the docs pages run as written, in order, in one namespace per page.

Each page states the context its blocks need (imports, an example geometry) in the blocks
themselves.  ``README.md`` and ``docs/your-own-geometry.md`` have their own tests that also
check the results; ``docs/plugins.md`` is a guide of fragments to copy into a plugin package.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = {
    "wingtip.md": None,
    "wing-parameters.md": None,
    "aero.md": "aero",  # needs the aero extra (pytsfoil)
}


def python_blocks(page: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", page.read_text(), re.DOTALL)


@pytest.mark.parametrize("name", sorted(PAGES))
def test_python_blocks_run(name, tmp_path, monkeypatch):
    if PAGES[name] is not None:
        pytest.importorskip("pytsfoil", reason="the aero extra is not installed")
        pytest.importorskip("shapeparam_aero", reason="the shapeparam-aero plugin is not installed")
        from shapeparam_aero import tsfoil_available

        ok, why = tsfoil_available()
        if not ok:
            pytest.skip(f"{name}: {why}")
    monkeypatch.chdir(tmp_path)
    page = DOCS / name
    blocks = python_blocks(page)
    assert blocks, f"{name} has no python block"
    ns: dict = {}
    for k, body in enumerate(blocks):
        exec(compile(body, f"{page}[block {k}]", "exec"), ns)  # noqa: S102 - our own docs

"""docs/plugins.md is runnable: every ``python`` block executes, in order, in one namespace."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

GUIDE = Path(__file__).resolve().parents[3] / "docs" / "plugins.md"


def test_the_guide_runs():
    if not GUIDE.exists():
        pytest.skip(f"{GUIDE} not found (plugin tested outside the repository)")
    blocks = re.findall(r"```python\n(.*?)```", GUIDE.read_text(), flags=re.DOTALL)
    assert len(blocks) >= 6
    namespace: dict = {"__name__": "plugins_guide"}
    for i, code in enumerate(blocks):
        try:
            exec(compile(code, f"{GUIDE.name}[block {i}]", "exec"), namespace)  # noqa: S102
        except Exception as exc:  # pragma: no cover - the message is the point
            raise AssertionError(f"block {i} of {GUIDE.name} fails:\n{code}") from exc
    assert namespace["registry"].parameter("camber") is namespace["Camber"]

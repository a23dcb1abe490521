"""The README quick-start runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_quickstart_runs_and_meets_its_targets():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "README has no python quick-start"
    ns: dict = {}
    exec(compile(blocks[0], str(README), "exec"), ns)  # noqa: S102 - our own README
    result = ns["result"]
    assert result.max_residual < 1e-12
    assert abs(result.values["aft"][0] - 0.03) < 1e-12
    assert ns["dT_dX"].shape == (201 * 2, 7)

"""The design-loop guide's first example runs as written and means what it says."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

DOC = Path(__file__).resolve().parents[1] / "docs" / "design-loop.md"


def test_design_loop_guide_example_runs():
    block = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.DOTALL)[0]
    ns: dict = {}
    exec(compile(block, str(DOC), "exec"), ns)  # noqa: S102 - our own docs
    problem = ns["problem"]
    assert ns["J"].shape == (problem.model.geometry.n_points * 2, problem.dv.size)
    np.testing.assert_allclose(ns["dJdx"], ns["J"].T @ ns["dJ_dT"].ravel(), atol=1e-12)
    np.testing.assert_allclose(ns["motion"].ravel(), ns["J"] @ ns["dx"], atol=1e-12)
    assert ns["dg"].shape == (8, problem.dv.size)
    np.testing.assert_allclose(ns["g"]["t"], 1.0, atol=1e-12)  # scaled by the baseline

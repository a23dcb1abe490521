"""Skip a TSFOIL test where pytsfoil does not work — except in CI, where that is a failure."""

from __future__ import annotations

import os

import pytest


def require_tsfoil(reason: str) -> None:
    """Skip (or, with ``CI=true``, fail) unless TSFOIL really runs here.

    ``scripts/test.sh`` installs pytsfoil wherever gfortran can be had, so in CI a TSFOIL that
    does not work is a broken installation, not an optional component to skip.
    """
    from shapeparam_aero import tsfoil_available

    ok, why = tsfoil_available()
    if ok:
        return
    message = f"{reason}: {why}"
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI=true and TSFOIL does not work — {message}", pytrace=False)
    pytest.skip(message)

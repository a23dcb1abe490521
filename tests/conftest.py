"""Shared fixtures and the hypothesis profile."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

from shapeparam.registry import build_registry

settings.register_profile(
    "shapeparam", deadline=None, suppress_health_check=[HealthCheck.too_slow], max_examples=30
)
settings.load_profile("shapeparam")


@pytest.fixture
def fresh_registry():
    """A registry built from the built-ins only (no entry points)."""
    return build_registry(entry_points=False)

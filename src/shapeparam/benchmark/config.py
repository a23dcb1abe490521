"""The benchmark configuration record a backend registers (a leaf module: the registry reads it).

:class:`BenchmarkConfig` is kept apart from the harness so that the registry can check what
plugins register without importing the harness, which builds models (and so the core).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["BenchmarkConfig"]


@dataclass(frozen=True)
class BenchmarkConfig:
    """One backend configuration: a deformer name, an energy and options per problem.

    Backends register theirs with ``registry.add_benchmark(label, deformer=..., energy=...,
    options=...)`` in the ``shapeparam_register_benchmarks`` hook.

    Attributes
    ----------
    label : str
        Row label, e.g. ``"lattice-elastic"``.
    deformer : str
        Registry name.
    energy : str
        Registry name.
    options : mapping of problem name to dict
        ``for_geometry`` options per problem (missing: the backend's defaults).
    problems : tuple of str, optional
        Restrict to these problems (e.g. an energy too slow for the largest surface).
    model_options : dict
        Extra :class:`~shapeparam.core.model.ShapeModel` keywords (``tol``, ``max_iter``).
    """

    label: str
    deformer: str
    energy: str
    options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    problems: tuple[str, ...] | None = None
    model_options: Mapping[str, Any] = field(default_factory=dict)

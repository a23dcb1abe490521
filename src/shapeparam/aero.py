"""Moved: the aerodynamics are the plugin distribution ``shapeparam-aero`` (``shapeparam_aero``).

Any name taken from ``shapeparam.aero`` raises an :class:`ImportError` that says where it went;
the core never imports the plugin itself.
"""

from __future__ import annotations

from typing import NoReturn

MESSAGE = (
    "shapeparam.aero moved to the plugin distribution shapeparam-aero: install it with "
    "`pip install -e plugins/shapeparam-aero` (from a checkout) and `import shapeparam_aero` "
    "(TsfoilSolver, AirfoilSolver, ParallelAnalyzer ...; the study is shapeparam_aero.study)"
)


def __getattr__(name: str) -> NoReturn:
    if name.startswith("__"):
        raise AttributeError(name)
    raise ImportError(f"{MESSAGE}; asked for {name!r}")

"""Adapters to other tools (optional extras, imported lazily).

``shapeparam.adapters.scipy`` needs only SciPy; ``shapeparam.adapters.openmdao`` needs the
``openmdao`` extra (``pip install shapeparam[openmdao]``).  Importing :mod:`shapeparam` never
imports any of them.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from ..errors import ShapeParamError

__all__ = ["MissingExtraError", "require"]


class MissingExtraError(ShapeParamError, ImportError):
    """A feature needs an optional dependency that is not installed; the message names the
    extra to install."""


def require(module: str, extra: str, feature: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming ``shapeparam[extra]``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtraError(
            f"{feature} needs {module!r}: install the extra with "
            f"`pip install shapeparam[{extra}]` ({exc})"
        ) from exc

"""shapeparam studio: build a parameterization interactively in the browser.

The designer loads a surface, picks vertices to add pilot points, thicknesses, fixed regions,
sections and nonlinear parameters from the palette of installed kinds, drags targets and sees
the constrained deformation, its residuals, energy and sensitivities at once; then saves the
case file the optimizer reads.  ``shapeparam studio [CASE.toml | GEOMETRY]`` starts it.

* :mod:`.document` — the case file's tables in memory, read by :func:`~shapeparam.case.load_case`
* :mod:`.session` — one designer's state: actions, undo/redo, save and export
* :mod:`.paths` — which files may be written (names inside the working directory)
* :mod:`.security` — token, Host and Origin checks
* :mod:`.server` — the Starlette/uvicorn application and its websocket
* ``static/`` — the page (WebGL through the vendored three.js; works offline)

The web server needs the optional extra ``shapeparam[studio]`` (Starlette, uvicorn,
websockets); the session works without it.
"""

from __future__ import annotations

from ..errors import ShapeParamError

__all__ = ["MissingExtraError", "require_studio"]


class MissingExtraError(ShapeParamError, ImportError):
    """An optional extra is not installed; the message names the extra to install."""


def require_studio() -> None:
    """Check the studio's web stack is importable.

    Raises
    ------
    MissingExtraError
        Naming ``shapeparam[studio]`` and the missing module.
    """
    import importlib.util

    for module in ("starlette", "uvicorn", "websockets"):
        if importlib.util.find_spec(module) is None:
            raise MissingExtraError(
                f"the studio needs {module!r}: install the extra with "
                "`pip install 'shapeparam[studio]'`"
            )

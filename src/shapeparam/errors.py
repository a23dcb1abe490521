"""The exception hierarchy of shapeparam.

Every error the library raises on purpose derives from :class:`ShapeParamError`, so a caller can
catch one class.  Messages name the culprit: the parameter, the vertex, the file and line, the
plugin.  Where the error is also a plain ``ValueError``/``KeyError`` in spirit, the subclass
inherits from that builtin too, so generic handlers keep working.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "EmbeddingError",
    "EnergyNotApplicableError",
    "FileFormatError",
    "FileLockedError",
    "FoldWarning",
    "FoldedSurfaceError",
    "InputError",
    "MeshQualityError",
    "PluginError",
    "PointsNotEmbeddedError",
    "RegistryError",
    "ShapeParamError",
    "ShapeParamWarning",
    "SizeLimitError",
    "SolveError",
    "TargetsNotMetError",
    "UnknownNameError",
]


class ShapeParamError(Exception):
    """Root of every error shapeparam raises on purpose."""


class ShapeParamWarning(UserWarning):
    """Root of the warnings shapeparam issues (a result to look at, not an error)."""


class FoldWarning(ShapeParamWarning):
    """A solve returned a surface with elements turned over (``ShapeModel(flips="report")``)."""


class InputError(ShapeParamError, ValueError):
    """An argument is malformed: wrong shape, NaN, index out of range, unknown component."""


class EmbeddingError(InputError):
    """Points cannot be embedded in a deformer (e.g. outside a clamped lattice box)."""


class PointsNotEmbeddedError(EmbeddingError):
    """Points that a curvilinear lattice cannot embed, every one of them.

    Attributes
    ----------
    indices : (k,) int ndarray
        The points that failed.
    distances : (k,) float ndarray
        Their distance to the block (the residual of the best embedding found).
    folded : (k,) bool ndarray
        Whether each one lies where the block folds (``det J <= 0``) rather than outside it.
    """

    def __init__(self, message: str, *, indices: Any, distances: Any, folded: Any) -> None:
        super().__init__(message)
        self.indices = indices
        self.distances = distances
        self.folded = folded


class RegistryError(ShapeParamError):
    """A problem with the plugin registry."""


class UnknownNameError(RegistryError, KeyError):
    """A backend, energy or constraint name that no installed plugin registered."""

    def __str__(self) -> str:  # KeyError would repr() the message otherwise
        return str(self.args[0]) if self.args else ""


class PluginError(RegistryError):
    """A plugin registered something invalid (duplicate name, abstract class, bad hook)."""


class EnergyNotApplicableError(InputError):
    """An energy cannot be defined on the chosen deformer (e.g. a lattice stencil on an RBF)."""


class SolveError(ShapeParamError):
    """A solve failed; the model is left exactly as it was before the call.

    Attributes
    ----------
    residuals : dict
        Per-parameter residuals (target minus achieved) at the last iterate, when known.
    history : list of float
        Residual norm at each iteration, when the solve was iterative.
    """

    def __init__(
        self,
        message: str,
        *,
        residuals: dict[str, Any] | None = None,
        history: list[float] | None = None,
    ) -> None:
        super().__init__(message)
        self.residuals = residuals or {}
        self.history = history or []


class FileFormatError(InputError):
    """A file cannot be read or written; the message names the file and the position."""

    def __init__(self, path: Any, message: str, *, line: int | None = None) -> None:
        where = f"{path}" if line is None else f"{path}:{line}"
        super().__init__(f"{where}: {message}")
        self.path = path
        self.line = line


class FileLockedError(FileFormatError):
    """Another process kept an output file locked for longer than the lock timeout.

    Attributes
    ----------
    holder : str or None
        Who holds the lock ("process 1234 on host (`shapeparam deform ...`), since ..."), as its
        lock file records it.
    """

    def __init__(self, path: Any, message: str, *, holder: str | None = None) -> None:
        super().__init__(path, message)
        self.holder = holder


class TargetsNotMetError(SolveError):
    """The solve returned a least-squares best fit, and the caller asked for the targets met.

    Attributes
    ----------
    missed : list of dict
        One row per missed parameter: ``name``, ``target``, ``value``, ``residual``.
    exit_code : int
        The command-line exit code for this outcome (3).
    """

    exit_code = 3

    def __init__(self, message: str, *, missed: list[dict[str, Any]] | None = None) -> None:
        super().__init__(message)
        self.missed = missed or []


class FoldedSurfaceError(TargetsNotMetError):
    """The solved surface folds onto itself (elements turned over), and folds were not accepted.

    Raised by the commands (``--allow-folds`` accepts such a shape); the library reports folds
    in ``SolveResult.flipped`` and with a :class:`FoldWarning`, or raises :class:`SolveError`
    with ``ShapeModel(..., flips="raise")``.

    Attributes
    ----------
    flipped : list of int
        The elements (3D faces, 2D segments) turned over.
    """

    def __init__(self, message: str, *, flipped: list[int] | None = None) -> None:
        super().__init__(message)
        self.flipped = flipped or []


class SizeLimitError(InputError):
    """A problem would need more memory (or time) than allowed; the message names the limit
    and how to lift it."""


class MeshQualityError(InputError):
    """A deformed volume mesh would have inverted cells (or a folded map); nothing was written.

    Attributes
    ----------
    report : Any
        The quality report (before/after numbers, where the inverted cells are).
    """

    def __init__(self, message: str, *, report: Any = None) -> None:
        super().__init__(message)
        self.report = report

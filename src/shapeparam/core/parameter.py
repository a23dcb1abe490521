r"""The shape-parameter (constraint) interface.

A shape parameter is a small function ``f(T)`` of a few surface vertices (paper Eq. 1–2).  Design
variables and constraints are the same objects: only the optimizer tells them apart, by bounds.

A parameter reads the vertices :attr:`ShapeParameter.vertices` ``(k,)`` and sees their coordinates
as a ``(k, d)`` array ``P``.  It returns

* :meth:`value` — ``(size,)`` values ``f(P)``;
* :meth:`jacobian` — ``(size, k d)`` derivatives, columns ordered vertex major (``v * d + j``);
* :meth:`hessian` — for nonlinear parameters, ``Σ_i w_i ∇² f_i`` ``(k d, k d)``, used for exact
  implicit-function sensitivities and Newton steps.  The default differentiates the jacobian by
  central differences; exact parameters override it.

Everything a parameter computes is local to the vertices it reads; the model maps its columns to
the global vertex set and chains them with the deformer's basis (paper Eq. 4).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar, NamedTuple

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..geometry import Geometry

__all__ = ["AXES", "ShapeParameter", "TargetDomain", "parse_components"]

AXES = "xyz"


def parse_components(components: str | ArrayLike | None, dim: int, *, what: str) -> NDArray:
    """Parse a component selection ("xz", [0, 2], None = all) into sorted unique indices.

    Raises
    ------
    InputError
        Unknown letter or index, or an empty selection; the message names ``what``.
    """
    if components is None:
        return np.arange(dim)
    if isinstance(components, str):
        letters = components.lower().replace(",", "").replace(" ", "")
        out = []
        for ch in letters:
            if ch not in AXES[:dim]:
                raise InputError(f"{what}: unknown component {ch!r}; choose from {AXES[:dim]!r}")
            out.append(AXES.index(ch))
    else:
        out = [int(c) for c in np.atleast_1d(np.asarray(components)).ravel()]
        for c in out:
            if not 0 <= c < dim:
                raise InputError(f"{what}: unknown component {c}; choose from 0..{dim - 1}")
    if not out:
        raise InputError(f"{what}: empty component selection")
    if len(set(out)) != len(out):
        raise InputError(f"{what}: repeated component in {components!r}")
    return np.array(sorted(out), dtype=np.int64)


class TargetDomain(NamedTuple):
    """The target values a parameter can reach: an interval, open or closed at each end.

    Attributes
    ----------
    lower, upper : float
        The bounds (``±inf`` for none).
    open_lower, open_upper : bool
        True when the bound itself is excluded (``lower < x`` rather than ``lower ≤ x``).
    reason : str
        Why, for the error message (e.g. "a volume of zero or less turns the surface inside
        out").

    Examples
    --------
    >>> TargetDomain(0.0, open_lower=True).describe()
    '> 0'
    """

    lower: float = -np.inf
    upper: float = np.inf
    open_lower: bool = False
    open_upper: bool = False
    reason: str = ""

    def contains(self, values: NDArray) -> NDArray:
        """Boolean mask ``(size,)``: which values lie in the domain."""
        v = np.asarray(values, dtype=np.float64)
        lo = v > self.lower if self.open_lower else v >= self.lower
        hi = v < self.upper if self.open_upper else v <= self.upper
        return lo & hi

    def describe(self) -> str:
        """The domain in words: ``"> 0"``, ``"in [0, 3.14159]"``."""
        lo, hi = np.isfinite(self.lower), np.isfinite(self.upper)
        if lo and hi:
            return (
                f"in {'(' if self.open_lower else '['}{self.lower:g}, {self.upper:g}"
                f"{')' if self.open_upper else ']'}"
            )
        if lo:
            return f"{'>' if self.open_lower else '>='} {self.lower:g}"
        if hi:
            return f"{'<' if self.open_upper else '<='} {self.upper:g}"
        return "any finite value"


class ShapeParameter(ABC):
    """A shape parameter ``f(T)`` of a few vertices; a design variable or a constraint.

    Subclasses set :attr:`linear`, store the vertices they read, and implement :meth:`value`
    and :meth:`jacobian`.  Parameters are bound to a dimension when added to a model
    (:meth:`bind`), which validates them against the geometry.

    Attributes
    ----------
    kind : str
        Registry name, e.g. ``"pilot-point"``.
    linear : bool
        True when ``f`` is linear in the vertex coordinates (constant jacobian).
    name : str or None
        User label; the model assigns ``"<kind>-<n>"`` when None.
    target_domain : TargetDomain or None
        The values a target may take (checked by :meth:`check_target`, so an impossible
        target — a negative volume, a negative distance — is refused when it is set, not
        discovered by a failing solve); None: any finite value.  A class attribute an
        instance may override.
    """

    kind: ClassVar[str] = "parameter"
    linear: ClassVar[bool] = False
    target_domain: TargetDomain | None = None

    def __init__(self, vertices: ArrayLike, *, name: str | None = None) -> None:
        idx = np.asarray(vertices)
        if idx.dtype.kind not in "iu":
            raise InputError(f"{self.kind}: vertex indices must be integers, got {idx.dtype}")
        self._vertices = idx.astype(np.int64).ravel()
        if self._vertices.size == 0:
            raise InputError(f"{self.kind}: needs at least one vertex")
        self.name = name
        self.dim: int | None = None

    # ------------------------------------------------------------------ binding
    @property
    def vertices(self) -> NDArray:
        """Indices ``(k,)`` of the vertices this parameter reads."""
        return self._vertices

    def bind(self, geometry: Geometry) -> None:
        """Validate against ``geometry`` and fix the dimension; raises :class:`InputError`."""
        label = self.label
        geometry.check_vertices(self._vertices, what=label)
        self.dim = geometry.dim
        self._bind(geometry)

    def _bind(self, geometry: Geometry) -> None:  # noqa: B027 - an optional hook, not abstract
        """Hook for subclasses: parse components, check topology (default: nothing)."""

    @property
    def label(self) -> str:
        """Name for messages: the user's name, else the kind."""
        return f"parameter {self.name!r}" if self.name else f"{self.kind} parameter"

    # ------------------------------------------------------------------ the function
    @property
    @abstractmethod
    def size(self) -> int:
        """Number of scalar components of ``f``."""

    @abstractmethod
    def value(self, P: NDArray) -> NDArray:
        """Values ``(size,)`` at vertex coordinates ``P`` ``(k, d)``."""

    @abstractmethod
    def jacobian(self, P: NDArray) -> NDArray | sps.sparray:
        """Jacobian ``(size, k d)`` at ``P`` ``(k, d)``; columns vertex major."""

    def hessian(self, P: NDArray, weights: NDArray) -> NDArray | sps.sparray:
        """Weighted Hessian ``Σ_i weights[i] ∇² f_i`` ``(k d, k d)`` at ``P``.

        Linear parameters return zeros.  The default for nonlinear ones is a central difference
        of :meth:`jacobian` (step ``1e-6`` times the vertex scale); exact parameters override it.
        """
        kd = P.size
        if self.linear:
            return sps.csr_array((kd, kd))
        w = np.asarray(weights, dtype=np.float64)
        scale = max(1.0, float(np.abs(P).max()))
        h = 1e-6 * scale
        H = np.zeros((kd, kd))
        flat = P.reshape(-1).astype(np.float64)
        for c in range(kd):
            e = np.zeros(kd)
            e[c] = h
            jp = _dense(self.jacobian((flat + e).reshape(P.shape)))
            jm = _dense(self.jacobian((flat - e).reshape(P.shape)))
            H[:, c] = w @ (jp - jm) / (2 * h)
        return 0.5 * (H + H.T)

    def hessian_kron(self, P: NDArray, weights: NDArray) -> tuple[list, NDArray] | None:
        """The weighted Hessian as Kronecker terms, where a parameter has that structure.

        Returns ``(mats, coefs)`` with ``mats`` a list of ``t`` sparse ``(k, k)`` vertex matrices
        and ``coefs`` ``(t, d, d)``, such that :meth:`hessian` ``= X + Xᵀ`` with
        ``X = Σ_t mats[t] ⊗ coefs[t]`` (vertex-major, as the Hessian's rows).  The Newton
        iteration then projects each ``mats[t]`` on the basis once — ``t`` products instead of
        one per coordinate pair — and never assembles the ``(k d, k d)`` Hessian.  Default
        ``None``: no such structure (the Hessian is projected block by block).
        """
        return None

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[ShapeParameter]:
        """Instances for the contract kit (:mod:`shapeparam.testing`) on the kit's geometry.

        Every built-in parameter provides some; the default, ``[]``, tells the kit this class
        has none (its tests are skipped with a message saying so).  Return ``[]`` from an
        override where the class does not apply to ``geometry`` (a volume on a 2D polyline).
        """
        return []

    def labels(self) -> list[str]:
        """One label per component, e.g. ``["y"]`` or ``["x", "y"]``."""
        return [str(i) for i in range(self.size)]

    def check_target(self, target: ArrayLike) -> NDArray:
        """Validate a target value; returns ``(size,)`` float64."""
        arr = np.asarray(target, dtype=np.float64).reshape(-1)
        if arr.size == 1 and self.size > 1:
            raise InputError(
                f"{self.label}: target needs {self.size} values ({', '.join(self.labels())}), got 1"
            )
        if arr.size != self.size:
            raise InputError(f"{self.label}: target needs {self.size} values, got {arr.size}")
        if not np.isfinite(arr).all():
            raise InputError(f"{self.label}: target {arr.tolist()} is not finite")
        domain = self.target_domain
        if domain is not None and not domain.contains(arr).all():
            bad = arr[~domain.contains(arr)]
            why = f": {domain.reason}" if domain.reason else ""
            raise InputError(
                f"{self.label}: target {bad.tolist() if bad.size > 1 else float(bad[0])!r} "
                f"is impossible, the value must be {domain.describe()}{why}"
            )
        return arr

    def describe(self) -> dict[str, Any]:
        """A JSON-able description (kind, name, vertices) for reports and parameter files."""
        return {"kind": self.kind, "name": self.name, "vertices": self._vertices.tolist()}

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name or ''} vertices={self._vertices.tolist()[:6]}>"


def _dense(a: Any) -> NDArray:
    return a.toarray() if sps.issparse(a) else np.asarray(a, dtype=np.float64)


# "Constraint" was a second name of ShapeParameter: the paper's concept is the shape parameter
# (a design variable or a constraint is only how an optimizer uses one).

#: old public names kept for one release: name -> (new name, where it is now)
_DEPRECATED = {
    "Constraint": ("ShapeParameter", "shapeparam.ShapeParameter (the same class)"),
}


def __getattr__(name: str):  # PEP 562: deprecated aliases warn on use
    if name in _DEPRECATED:
        import warnings

        new, where = _DEPRECATED[name]
        warnings.warn(
            f"{__name__}.{name} is deprecated and will be removed in the next release; use {where}",
            DeprecationWarning,
            stacklevel=2,
        )
        return globals()[new]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

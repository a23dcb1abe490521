r"""Design variables as flat vectors: names, ``x0``, bounds and scaling.

An optimizer sees one flat vector ``x``.  Each :class:`DesignVariable` is a named block of it —
a shape parameter's target components, a derived design variable of a
:class:`~shapeparam.core.design.Design`, or a group of local control-point displacements — with
its start value, bounds and scale.  :class:`DesignVector` keeps the blocks in order, converts
between the flat vector and a dictionary of arrays keyed by design-variable name (pyGeo's
convention), and checks an ``x`` before anything uses it.

Bounds policy (``bounds=``): ``"raise"`` (default) refuses an ``x`` outside ``[lower, upper]``
with an :class:`~shapeparam.errors.InputError` naming the variable; ``"clip"`` projects it onto
the box.  Optimizers that honour bounds (SLSQP, L-BFGS-B, OpenMDAO's drivers) never trigger either.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["BOUNDS_POLICIES", "DesignVariable", "DesignVector"]

#: What :meth:`DesignVector.check` does with an ``x`` outside the bounds.
BOUNDS_POLICIES = ("raise", "clip")

#: Kinds of design variables and what they drive.
KINDS = {
    "parameter": "components of a shape parameter's target",
    "design": "a free variable of the derived-variable layer (Design)",
    "local": "lattice control-point displacements (added to the solved deformation)",
}


def _block(
    value: ArrayLike | float | None, size: int, default: float, what: str, name: str
) -> NDArray:
    if value is None:
        return np.full(size, default)
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size == 1:
        arr = np.full(size, float(arr[0]))
    if arr.size != size:
        raise InputError(f"design variable {name!r}: `{what}` needs {size} values, got {arr.size}")
    if np.isnan(arr).any():
        raise InputError(f"design variable {name!r}: `{what}` has a NaN")
    return arr


@dataclass(frozen=True, eq=False)
class DesignVariable:
    """A named block of the design vector.

    Parameters
    ----------
    name : str
        Design-variable name (a parameter name, a Design variable, or a local group).
    kind : {"parameter", "design", "local"}
    x0 : (size,) array_like
        Start values.
    lower, upper : (size,) array_like or float, optional
        Bounds (default unbounded); a scalar applies to every component.
    scale : (size,) array_like or float, optional
        Optimizer scaling (pyGeo's ``scale``, OpenMDAO's ``scaler``; ``ref = 1 / scale``).
    labels : sequence of str, optional
        One per component, e.g. ``("le.x", "le.y")``; default ``name.0``, ``name.1``, …
    source : str, optional
        What it drives: the shape parameter, Design variable or local group (default ``name``).
    """

    name: str
    kind: str
    x0: NDArray
    lower: NDArray = field(default=None)  # type: ignore[assignment]
    upper: NDArray = field(default=None)  # type: ignore[assignment]
    scale: NDArray = field(default=None)  # type: ignore[assignment]
    labels: tuple[str, ...] = ()
    source: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InputError(
                f"a design variable name must be a non-empty string, got {self.name!r}"
            )
        if self.kind not in KINDS:
            raise InputError(f"design variable {self.name!r}: kind must be one of {list(KINDS)}")
        x0 = np.asarray(self.x0, dtype=np.float64).reshape(-1)
        if x0.size == 0:
            raise InputError(f"design variable {self.name!r} has no components")
        if not np.isfinite(x0).all():
            raise InputError(f"design variable {self.name!r}: `x0` is not finite")
        n = x0.size
        lower = _block(self.lower, n, -np.inf, "lower", self.name)
        upper = _block(self.upper, n, np.inf, "upper", self.name)
        scale = _block(self.scale, n, 1.0, "scale", self.name)
        if (lower > upper).any():
            i = int(np.flatnonzero(lower > upper)[0])
            raise InputError(
                f"design variable {self.name!r}: lower {lower[i]} > upper {upper[i]} "
                f"at component {i}"
            )
        if not (np.isfinite(scale).all() and (scale > 0).all()):
            raise InputError(f"design variable {self.name!r}: `scale` must be positive and finite")
        labels = tuple(self.labels) or tuple(f"{self.name}.{i}" for i in range(n))
        if len(labels) != n:
            raise InputError(f"design variable {self.name!r}: {len(labels)} labels for {n} values")
        for key, val in (("x0", x0), ("lower", lower), ("upper", upper), ("scale", scale)):
            val.setflags(write=False)
            object.__setattr__(self, key, val)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "source", str(self.source or self.name))

    @property
    def size(self) -> int:
        """Number of scalar components."""
        return int(self.x0.size)


class DesignVector:
    """An ordered set of :class:`DesignVariable` blocks: the optimizer's flat ``x``.

    Parameters
    ----------
    bounds : {"raise", "clip"}
        What :meth:`check` does with values outside the bounds.
    """

    def __init__(self, *, bounds: str = "raise") -> None:
        if bounds not in BOUNDS_POLICIES:
            raise InputError(f"`bounds` must be one of {list(BOUNDS_POLICIES)}, got {bounds!r}")
        self.bounds_policy = bounds
        self._vars: dict[str, DesignVariable] = {}

    # ------------------------------------------------------------------ building
    def add(self, var: DesignVariable) -> DesignVariable:
        """Append a block; a name used twice is an :class:`InputError`."""
        if var.name in self._vars:
            raise InputError(f"a design variable named {var.name!r} already exists")
        self._vars[var.name] = var
        return var

    def __getitem__(self, name: str) -> DesignVariable:
        try:
            return self._vars[name]
        except KeyError:
            raise InputError(
                f"unknown design variable {name!r}; design variables: "
                f"{', '.join(self._vars) or 'none'}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self._vars

    def __iter__(self):
        return iter(self._vars.values())

    def __len__(self) -> int:
        return len(self._vars)

    # ------------------------------------------------------------------ flat arrays
    @property
    def names(self) -> list[str]:
        """Design-variable names, in order."""
        return list(self._vars)

    @property
    def size(self) -> int:
        """Length of ``x``."""
        return int(sum(v.size for v in self._vars.values()))

    def labels(self) -> list[str]:
        """One label per entry of ``x``."""
        return [lab for v in self._vars.values() for lab in v.labels]

    def slices(self) -> dict[str, slice]:
        """Where each design variable sits in ``x``."""
        out, start = {}, 0
        for v in self._vars.values():
            out[v.name] = slice(start, start + v.size)
            start += v.size
        return out

    def _cat(self, attr: str) -> NDArray:
        if not self._vars:
            return np.zeros(0)
        return np.concatenate([getattr(v, attr) for v in self._vars.values()])

    @property
    def x0(self) -> NDArray:
        """Start vector ``(n_x,)``."""
        return self._cat("x0")

    @property
    def lower(self) -> NDArray:
        """Lower bounds ``(n_x,)`` (``-inf`` where unbounded)."""
        return self._cat("lower")

    @property
    def upper(self) -> NDArray:
        """Upper bounds ``(n_x,)`` (``inf`` where unbounded)."""
        return self._cat("upper")

    @property
    def scale(self) -> NDArray:
        """Optimizer scaling ``(n_x,)``; ``x_scaled = scale * x``."""
        return self._cat("scale")

    # ------------------------------------------------------------------ conversions
    def check(self, x: ArrayLike) -> NDArray:
        """Validate a design vector; returns a float64 copy (clipped under ``"clip"``).

        Raises
        ------
        InputError
            Wrong length, a non-finite entry, or (policy ``"raise"``) a value outside the
            bounds; the message names the design variable and component.
        """
        arr = np.array(x, dtype=np.float64, copy=True)
        if arr.ndim != 1 or arr.size != self.size:
            raise InputError(
                f"the design vector must have {self.size} entries ({', '.join(self.names)}), "
                f"got shape {arr.shape}"
            )
        labels = self.labels()
        bad = ~np.isfinite(arr)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputError(f"design variable {labels[i]!r} is {float(arr[i])} (not finite)")
        lo, hi = self.lower, self.upper
        if self.bounds_policy == "clip":
            return np.clip(arr, lo, hi)
        out = (arr < lo) | (arr > hi)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise InputError(
                f"design variable {labels[i]!r} = {float(arr[i])} is outside its bounds "
                f"[{lo[i]}, {hi[i]}] (use bounds='clip' to project instead)"
            )
        return arr

    def to_dict(self, x: ArrayLike) -> dict[str, NDArray]:
        """Split a flat ``x`` into ``{name: (size,) array}`` (copies)."""
        arr = np.asarray(x, dtype=np.float64).reshape(-1)
        if arr.size != self.size:
            raise InputError(f"the design vector must have {self.size} entries, got {arr.size}")
        return {n: arr[s].copy() for n, s in self.slices().items()}

    def from_dict(self, values: Mapping[str, ArrayLike], base: ArrayLike | None = None) -> NDArray:
        """Assemble a flat ``x`` from ``{name: values}``; missing names keep ``base``
        (default ``x0``).

        Raises
        ------
        InputError
            An unknown name or a block of the wrong size.
        """
        x = np.array(self.x0 if base is None else base, dtype=np.float64, copy=True)
        sl = self.slices()
        for name, val in values.items():
            var = self[name]
            arr = np.asarray(val, dtype=np.float64).reshape(-1)
            if arr.size == 1 and var.size > 1:
                arr = np.full(var.size, float(arr[0]))
            if arr.size != var.size:
                raise InputError(f"design variable {name!r} has {var.size} values, got {arr.size}")
            x[sl[name]] = arr
        return x

    def columns(self, names: Sequence[str] | None) -> NDArray:
        """Indices into ``x`` of the named design variables (default all)."""
        if names is None:
            return np.arange(self.size)
        sl = self.slices()
        cols = [np.arange(sl[self[n].name].start, sl[n].stop) for n in names]
        return np.concatenate(cols) if cols else np.zeros(0, dtype=np.int64)

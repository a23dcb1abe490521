r"""A pyGeo-style facade: :class:`DVGeometry` with the method names and conventions of MDO Lab's
``pygeo.DVGeometry``, over a :class:`~shapeparam.dv.DesignProblem`.

For MACH/MPhys scripts: point sets are registered by name, design variables are dictionaries of
arrays keyed by design-variable name, and the derivative methods take and return pyGeo's shapes
(``dIdpt`` ``(N, 3)`` or ``(Nf, N, 3)``; sensitivities ``{name: (Nf, nVal)}``).  It is written
from pyGeo's documented behaviour; the side-by-side table is in ``docs/from-pygeo.md``.

Differences that matter:

* the "FFD file" is a shapeparam model, case or case file: global design variables are shape
  parameters (pilot points, thicknesses, section twist …) with analytic derivatives, not
  callbacks differentiated by complex step — :meth:`DVGeometry.addGlobalDV` takes no ``func``;
* design variables are added before the first :meth:`~DVGeometry.update` (point sets too: they
  are embedded in the baseline configuration, ``origConfig=True``);
* unknown names in :meth:`~DVGeometry.setDesignVars` are an error, not ignored;
* there is no MPI reduction (``comm`` is accepted and must be ``None`` or have size 1).

Examples
--------
>>> import numpy as np, shapeparam as sp
>>> foil = sp.airfoil.naca4("0012", n=61)
>>> model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
>>> _ = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
>>> DVGeo = DVGeometry(model)
>>> DVGeo.addGlobalDV("top", lower=0.0, upper=0.2)
1
>>> DVGeo.addPointSet(np.array([[0.5, 0.0], [0.3, 0.02]]), "probe")
>>> DVGeo.setDesignVars({"top": 0.08})
>>> DVGeo.pointSetUpToDate("probe")
False
>>> DVGeo.update("probe").shape, DVGeo.pointSetUpToDate("probe")
((2, 2), True)
>>> sorted(DVGeo.totalSensitivity(np.ones((2, 2)), "probe"))
['top']
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .core.model import ShapeModel
from .dv.problem import SURFACE, DesignProblem
from .errors import InputError

__all__ = ["DVGeometry", "PointSelect"]


@dataclass(frozen=True)
class PointSelect:
    """Which control points :meth:`DVGeometry.addLocalDV` uses (pyGeo's ``PointSelect``).

    Parameters
    ----------
    psType : {"x", "list", "ijkBounds"}
        ``"x"``: a box ``pt1``–``pt2`` (rest control positions inside); ``"list"``: control
        indices ``inds``; ``"ijkBounds"``: per-axis index ranges ``ijkBounds``
        (``[[i0, i1], [j0, j1], [k0, k1]]``, half-open).
    """

    psType: str
    pt1: Sequence[float] | None = None
    pt2: Sequence[float] | None = None
    inds: Sequence[int] | None = None
    ijkBounds: Sequence[Sequence[int]] | None = None

    def selection(self) -> dict[str, Any]:
        """Keyword arguments of :meth:`DesignProblem.add_local_dv`."""
        if self.psType == "x":
            if self.pt1 is None or self.pt2 is None:
                raise InputError("PointSelect('x') needs pt1 and pt2")
            lo = np.minimum(self.pt1, self.pt2)
            hi = np.maximum(self.pt1, self.pt2)
            return {"region": (lo, hi)}
        if self.psType == "list":
            if self.inds is None:
                raise InputError("PointSelect('list') needs inds")
            return {"indices": self.inds}
        if self.psType == "ijkBounds":
            if self.ijkBounds is None:
                raise InputError("PointSelect('ijkBounds') needs ijkBounds")
            return {"ranges": [tuple(r) for r in self.ijkBounds]}
        raise InputError(
            f"PointSelect type must be 'x', 'list' or 'ijkBounds', got {self.psType!r}"
        )


def _comm_ok(comm: Any) -> None:
    if comm is not None and getattr(comm, "size", 1) != 1:
        raise InputError("shapeparam's DVGeometry does not reduce over MPI: pass comm=None")


class DVGeometry:
    """pyGeo's ``DVGeometry`` interface over a shapeparam parameterization.

    Parameters
    ----------
    fileName : ShapeModel, Case, str or os.PathLike
        A model, a case, or a case file (TOML) — where pyGeo takes an FFD file.
    bounds : {"raise", "clip"}
        What :meth:`setDesignVars` does with values outside the bounds.
    """

    def __init__(self, fileName: Any, *, bounds: str = "raise") -> None:
        design = None
        case = None
        if isinstance(fileName, (str, os.PathLike)):
            from .case import load_case

            case = load_case(fileName)
        elif hasattr(fileName, "model") and hasattr(fileName, "design_variables"):
            case = fileName
        if case is not None:
            model, design = case.model, case.design
        elif isinstance(fileName, ShapeModel):
            model = fileName
        else:
            raise InputError(
                f"DVGeometry needs a ShapeModel, a Case or a case file, got {type(fileName)!r}"
            )
        self.problem = DesignProblem(model, design, bounds=bounds)
        self._case = case
        self._up_to_date: dict[str, bool] = {}
        self._values: dict[str, NDArray] = {}  # values set so far; the others are at x0

    # ------------------------------------------------------------------ registration
    def addPointSet(
        self, points: ArrayLike, ptName: str, origConfig: bool = True, **kwargs: Any
    ) -> None:
        """Embed a point set ``(N, d)`` given in the baseline configuration."""
        if not origConfig:
            raise InputError(
                f"point set {ptName!r}: origConfig=False is not supported; give "
                "the points in the baseline configuration"
            )
        if ptName == SURFACE:
            raise InputError(f"point set name {SURFACE!r} is reserved for the model surface")
        self.problem.add_point_set(ptName, points)
        self._up_to_date[ptName] = False

    def addGlobalDV(
        self,
        dvName: str,
        value: ArrayLike | None = None,
        func: Any = None,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        scale: ArrayLike = 1.0,
        config: Any = None,
    ) -> int:
        """A shape parameter (or a Design variable) as a design variable; returns its size.

        ``func`` must be ``None``: the variable's effect is the parameterization's, with exact
        derivatives.  ``value`` sets a start value other than the baseline.
        """
        if func is not None:
            raise InputError(
                f"addGlobalDV({dvName!r}): callbacks are not supported; a global "
                "variable is a shape parameter or a Design variable of the model"
            )
        pb = self.problem
        if pb.design is not None and dvName in pb.design.variables:
            var = pb.add_design_dv(dvName, lower=lower, upper=upper, scale=scale)
        else:
            var = pb.add_parameter_dv(dvName, lower=lower, upper=upper, scale=scale)
        if value is not None:
            self._values[dvName] = pb.dv.check(pb.dv.from_dict({dvName: value}))[
                pb.dv.slices()[dvName]
            ]
        return var.size

    def addLocalDV(
        self,
        dvName: str,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        scale: ArrayLike = 1.0,
        axis: Any = "y",
        volList: Any = None,
        pointSelect: PointSelect | None = None,
        config: Any = None,
    ) -> int:
        """Control-point displacements along ``axis`` as design variables; returns how many."""
        if volList is not None:
            raise InputError("volList: a shapeparam lattice is one volume; use pointSelect")
        sel = {} if pointSelect is None else pointSelect.selection()
        var = self.problem.add_local_dv(
            dvName, axis=axis, lower=lower, upper=upper, scale=scale, **sel
        )
        return var.size

    # ------------------------------------------------------------------ values
    def _current(self) -> NDArray:
        return self.problem.dv.from_dict(self._values)

    def getNDV(self) -> int:
        """Total number of design variables."""
        return self.problem.dv.size

    def getVarNames(self, pyOptSparse: bool = False) -> list[str]:
        """Design-variable names, in order."""
        return self.problem.dv.names

    def getValues(self) -> dict[str, NDArray]:
        """``{name: (nVal,) array}`` of the current design variables."""
        return self.problem.dv.to_dict(self._current())

    def setDesignVars(self, dvDict: Mapping[str, ArrayLike]) -> None:
        """Set design variables from ``{name: values}``; marks every point set out of date.

        Raises
        ------
        InputError
            An unknown name, a wrong size, a non-finite or (policy ``"raise"``) out-of-bounds
            value; nothing changes then.
        """
        dv = self.problem.dv
        x = dv.check(dv.from_dict(dvDict, base=self._current()))
        self._values.update({n: x[dv.slices()[n]] for n in dvDict})
        for name in self._up_to_date:
            self._up_to_date[name] = False

    def update(self, ptSetName: str, childDelta: bool = True, config: Any = None) -> NDArray:
        """Deformed coordinates ``(N, d)`` of a point set at the current design variables."""
        out = self.problem.points(self._current(), ptSetName)
        self._up_to_date[ptSetName] = True
        return out

    def pointSetUpToDate(self, ptSetName: str) -> bool:
        """Whether ``ptSetName`` was updated since the design variables last changed."""
        self.problem.point_set(ptSetName)
        return bool(self._up_to_date.get(ptSetName, False))

    # ------------------------------------------------------------------ derivatives
    def _split(self, rows: NDArray) -> dict[str, NDArray]:
        return {n: rows[:, s].copy() for n, s in self.problem.dv.slices().items()}

    def totalSensitivity(
        self, dIdpt: ArrayLike, ptSetName: str, comm: Any = None, config: Any = None
    ) -> dict[str, NDArray]:
        """``dI/dx`` from ``dI/dpt``.

        Parameters
        ----------
        dIdpt : (N, d) or (Nf, N, d) array_like
            Derivatives of one or ``Nf`` functions with respect to the point set's coordinates.

        Returns
        -------
        dict of str to (Nf, nVal) ndarray
            ``Nf = 1`` for a 2-D ``dIdpt``.
        """
        _comm_ok(comm)
        arr = np.asarray(dIdpt, dtype=np.float64)
        arr = arr[None] if arr.ndim == 2 else arr
        if arr.ndim != 3:
            raise InputError(f"dIdpt must have shape (N, d) or (Nf, N, d), got {np.shape(dIdpt)}")
        x = self._current()
        rows = np.stack([self.problem.vjp(f, x, ptSetName) for f in arr])
        return self._split(rows)

    def totalSensitivityProd(
        self, vec: Mapping[str, ArrayLike], ptSetName: str, comm: Any = None, config: Any = None
    ) -> NDArray:
        """Forward product ``(dpt/dx) vec`` ``(N, d)`` for a seed ``{name: (nVal,)}`` (missing
        names are zero)."""
        _comm_ok(comm)
        dv = self.problem.dv
        seed = dv.from_dict(vec, base=np.zeros(dv.size))
        return self.problem.jvp(seed, self._current(), ptSetName)

    def totalSensitivityTransProd(
        self, vec: ArrayLike, ptSetName: str, comm: Any = None, config: Any = None
    ) -> dict[str, NDArray]:
        """Reverse product ``(dpt/dx)ᵀ vec`` for ``vec`` ``(N, d)`` → ``{name: (nVal,)}``
        (``(Nf, N, d)`` → ``{name: (Nf, nVal)}``)."""
        arr = np.asarray(vec, dtype=np.float64)
        out = self.totalSensitivity(arr, ptSetName, comm)
        return {k: v[0] for k, v in out.items()} if arr.ndim == 2 else out

    # ------------------------------------------------------------------ optimizer set-up
    def addVariablesPyOpt(
        self,
        optProb: Any,
        globalVars: bool = True,
        localVars: bool = True,
        ignoreVars: Sequence[str] | None = None,
        freezeVars: Sequence[str] | None = None,
    ) -> None:
        """Add the design variables to a pyOptSparse ``Optimization`` (duck-typed:
        ``optProb.addVarGroup(name, nVars, varType, value=, lower=, upper=, scale=)``)."""
        ignore = set(ignoreVars or ())
        freeze = set(freezeVars or ())
        values = self.getValues()
        for var in self.problem.dv:
            local = var.kind == "local"
            if var.name in ignore or (local and not localVars) or (not local and not globalVars):
                continue
            lower = None if not np.isfinite(var.lower).any() else var.lower
            upper = None if not np.isfinite(var.upper).any() else var.upper
            if var.name in freeze:
                lower = upper = values[var.name]
            optProb.addVarGroup(
                var.name,
                var.size,
                "c",
                value=values[var.name],
                lower=lower,
                upper=upper,
                scale=var.scale,
            )

r"""Rigid section groups: an airfoil section moved as a body by 7 parameters (paper §4).

A group pins ``k`` vertices of a section (usually the 8–10 of
:meth:`~shapeparam.wing.sections.Section.representative`) with one
:class:`~shapeparam.constraints.linear.FixedRegion` whose targets are the rigidly transformed rest
positions

.. math::  X_i(q) = c + t + s\,R(r)\,S(τ)\,(P_i - c),
           \qquad R = R_x(r_x)\,R_y(r_y)\,R_z(r_z),

with pivot ``c`` (default the quarter chord), translation ``t``, rotation angles ``r`` (radians;
applied ``z`` first, then ``y`` — twist, for a wing in the ``x``-chord, ``y``-span frame — then ``x``
— roll, dihedral, cant), uniform scale ``s``, and optionally an 8th parameter, a thickness scale
``τ`` along the section's thickness axis ``a``: ``S = I + (τ − 1) a aᵀ``.

A :class:`SectionGroup` is a :class:`~shapeparam.core.design.DesignMap` from the inputs
``<name>.tx, .ty, .tz, .rx, .ry, .rz, .scale[, .thickness]`` to the targets of the model
parameter ``<name>``, with the exact jacobian of the target positions (chain rule through the
transform), so the surface sensitivities to the 7 parameters are exact.

Examples
--------
>>> import numpy as np
>>> g = SectionGroup("tip", [0, 1], [[0.0, 1, 0], [1.0, 1, 0]], pivot=[0.25, 1, 0])
>>> x = g.initial()
>>> x[g.index("ry")] = np.pi / 2          # a quarter turn about the quarter chord
>>> g.positions(x).round(12).tolist()
[[0.25, 1.0, 0.25], [0.25, 1.0, -0.75]]
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constraints.linear import FixedRegion
from ..core.design import Design, DesignMap
from ..core.model import ShapeModel
from ..errors import InputError
from ..geometry import Geometry, as_points
from .sections import Section

__all__ = ["RIGID", "SectionGroup", "add_section_group", "rotation", "rotation_derivatives"]

#: the seven rigid-group parameters, in input order
RIGID = ("tx", "ty", "tz", "rx", "ry", "rz", "scale")


def _rx(a: float) -> NDArray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> NDArray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def _rz(a: float) -> NDArray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _drx(a: float) -> NDArray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[0.0, 0, 0], [0, -s, -c], [0, c, -s]])


def _dry(a: float) -> NDArray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[-s, 0, c], [0, 0.0, 0], [-c, 0, -s]])


def _drz(a: float) -> NDArray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[-s, -c, 0], [c, -s, 0], [0, 0, 0.0]])


def rotation(rx: float, ry: float, rz: float) -> NDArray:
    """``R = R_x(rx) R_y(ry) R_z(rz)`` ``(3, 3)`` (angles in radians, right-handed)."""
    return _rx(rx) @ _ry(ry) @ _rz(rz)


def rotation_derivatives(rx: float, ry: float, rz: float) -> tuple[NDArray, NDArray, NDArray]:
    """``dR/drx, dR/dry, dR/drz``, each ``(3, 3)``."""
    X, Y, Z = _rx(rx), _ry(ry), _rz(rz)
    return _drx(rx) @ Y @ Z, X @ _dry(ry) @ Z, X @ Y @ _drz(rz)


class SectionGroup(DesignMap):
    """A section moved rigidly (plus uniform scale) by 7 design inputs.

    Parameters
    ----------
    name : str
        Name of the group: the model parameter (a :class:`FixedRegion`) and the prefix of the
        inputs ``"<name>.tx"`` ...
    vertices : (k,) array_like of int
        The pinned vertices.
    rest : (k, 3) array_like
        Their rest coordinates (the positions at ``t = 0, r = 0, s = 1``).
    pivot : (3,) array_like
        Centre of rotation and scaling (the quarter chord of a wing section).
    thickness_axis : (3,) array_like, optional
        Unit thickness direction; adds the 8th input ``"<name>.thickness"`` (a scale along it).

    Attributes
    ----------
    section : Section or None
        The section the group was made from, when built by :meth:`from_section`.
    """

    def __init__(
        self,
        name: str,
        vertices: ArrayLike,
        rest: ArrayLike,
        pivot: ArrayLike,
        *,
        thickness_axis: ArrayLike | None = None,
    ) -> None:
        self.name = str(name)
        self.vertices = np.asarray(vertices, dtype=np.int64).ravel()
        self.rest = as_points(rest, name="rest", dim=3)
        if self.rest.shape[0] != self.vertices.size:
            raise InputError(
                f"section group {self.name!r}: {self.vertices.size} vertices but "
                f"{self.rest.shape[0]} rest positions"
            )
        if np.unique(self.vertices).size != self.vertices.size:
            raise InputError(f"section group {self.name!r}: repeated vertex")
        self.pivot = np.asarray(pivot, dtype=np.float64).ravel()
        if self.pivot.shape != (3,) or not np.isfinite(self.pivot).all():
            raise InputError(f"section group {self.name!r}: `pivot` must be a finite 3-vector")
        self.thickness_axis: NDArray | None = None
        if thickness_axis is not None:
            a = np.asarray(thickness_axis, dtype=np.float64).ravel()
            norm = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
            if not norm > 0:
                raise InputError(f"section group {self.name!r}: bad `thickness_axis` {a.tolist()}")
            self.thickness_axis = a / norm
        self.section: Section | None = None
        keys = RIGID + (("thickness",) if self.thickness_axis is not None else ())
        self._keys = keys
        self._inputs = tuple(f"{self.name}.{k}" for k in keys)

    @classmethod
    def from_section(
        cls,
        section: Section,
        points: NDArray,
        *,
        n: int | str = 10,
        pivot_fraction: float = 0.25,
        name: str | None = None,
        thickness: bool = False,
    ) -> SectionGroup:
        """A group pinning a representative subset of a section.

        Parameters
        ----------
        section : Section
        points : (n, 3) ndarray
            Rest surface (the model's baseline).
        n : int or "all"
            Vertices pinned (see :meth:`Section.representative`).
        pivot_fraction : float
            Pivot on the chord line (0.25: the quarter chord).
        name : str, optional
            Default the section's name.
        thickness : bool
            Add the thickness-scale input (axis: in the section plane, normal to the chord).
        """
        verts = section.representative(points, n)
        axis = _thickness_axis(section, points) if thickness else None
        group = cls(
            name or section.name,
            verts,
            points[verts],
            section.chord_point(points, pivot_fraction),
            thickness_axis=axis,
        )
        group.section = section
        return group

    # ------------------------------------------------------------------ the map
    @property
    def keys(self) -> tuple[str, ...]:
        """Short input names ``("tx", ..., "scale"[, "thickness"])``."""
        return self._keys

    @property
    def inputs(self) -> tuple[str, ...]:
        return self._inputs

    @property
    def outputs(self) -> tuple[tuple[str, int], ...]:
        return ((self.name, 3 * self.vertices.size),)

    def index(self, key: str) -> int:
        """Position of a short input name (``"ry"``) in the inputs."""
        try:
            return self._keys.index(key)
        except ValueError:
            raise InputError(
                f"section group {self.name!r} has no input {key!r}; inputs: {', '.join(self._keys)}"
            ) from None

    def defaults(self) -> dict[str, float]:
        return {f"{self.name}.{k}": float(v) for k, v in zip(self._keys, self.initial())}

    def initial(self) -> NDArray:
        """The identity parameters ``(7,)`` (or ``(8,)``): zero motion, unit scale."""
        x = np.zeros(len(self._keys))
        x[6:] = 1.0
        return x

    def parameter(self) -> FixedRegion:
        """The model parameter the group drives: a :class:`FixedRegion` named like the group."""
        return FixedRegion(self.vertices, name=self.name)

    def _parts(self, x: NDArray) -> tuple[NDArray, NDArray, NDArray, float, float]:
        x = np.asarray(x, dtype=np.float64).ravel()
        if x.size != len(self._keys):
            raise InputError(
                f"section group {self.name!r} takes {len(self._keys)} inputs, got {x.size}"
            )
        tau = float(x[7]) if self.thickness_axis is not None else 1.0
        Y = self.rest - self.pivot
        if self.thickness_axis is not None:
            a = self.thickness_axis
            V = Y + (tau - 1.0) * np.outer(Y @ a, a)
        else:
            V = Y
        return x, Y, V, float(x[6]), tau

    def positions(self, x: ArrayLike) -> NDArray:
        """Target positions ``(k, 3)`` of the pinned vertices at parameters ``x``."""
        return self.apply(x, self.rest)

    def apply(self, x: ArrayLike, points: ArrayLike) -> NDArray:
        """The group's transform at parameters ``x`` applied to any points ``(j, 3)``."""
        x = np.asarray(x, dtype=np.float64).ravel()
        if x.size != len(self._keys):
            raise InputError(
                f"section group {self.name!r} takes {len(self._keys)} inputs, got {x.size}"
            )
        Y = as_points(points, name="points", dim=3) - self.pivot
        if self.thickness_axis is not None:
            a = self.thickness_axis
            Y = Y + (float(x[7]) - 1.0) * np.outer(Y @ a, a)
        R = rotation(*x[3:6])
        return self.pivot + x[:3] + float(x[6]) * (Y @ R.T)

    def inverse(self, x: ArrayLike, points: ArrayLike) -> NDArray:
        """Undo the transform at ``x``: the rest-frame positions ``(j, 3)`` of ``points``."""
        x = np.asarray(x, dtype=np.float64).ravel()
        Y = (as_points(points, name="points", dim=3) - self.pivot - x[:3]) @ rotation(*x[3:6])
        Y = Y / float(x[6])
        if self.thickness_axis is not None:
            a = self.thickness_axis
            Y = Y + (1.0 / float(x[7]) - 1.0) * np.outer(Y @ a, a)
        return self.pivot + Y

    def evaluate(self, x: NDArray) -> NDArray:
        return self.positions(x).reshape(-1)

    def jacobian(self, x: NDArray) -> NDArray:
        x, Y, V, s, _ = self._parts(x)
        k = self.vertices.size
        R = rotation(*x[3:6])
        J = np.zeros((k, 3, len(self._keys)))
        J[:, 0, 0] = J[:, 1, 1] = J[:, 2, 2] = 1.0
        for c, dR in enumerate(rotation_derivatives(*x[3:6])):
            J[:, :, 3 + c] = s * (V @ dR.T)
        J[:, :, 6] = V @ R.T
        if self.thickness_axis is not None:
            a = self.thickness_axis
            J[:, :, 7] = s * (np.outer(Y @ a, a) @ R.T)
        return J.reshape(3 * k, len(self._keys))

    def values_from(self, mapping: Mapping[str, float]) -> NDArray:
        """This group's inputs ``(7,)`` read from a mapping of full input names (missing: identity)."""
        x = self.initial()
        for i, name in enumerate(self._inputs):
            if name in mapping:
                x[i] = float(mapping[name])
        return x


def _thickness_axis(section: Section, points: NDArray) -> NDArray:
    P = points[section.loop]
    chord = points[section.te_vertex] - points[section.le_vertex]
    chord = chord / np.linalg.norm(chord)
    _, _, Vt = np.linalg.svd(P - P.mean(axis=0))
    normal = Vt[-1]
    a = np.cross(normal, chord)
    a /= np.linalg.norm(a)
    return a if a[np.argmax(np.abs(a))] > 0 else -a


def add_section_group(
    design: Design,
    section: Section,
    *,
    n: int | str = 10,
    pivot_fraction: float = 0.25,
    name: str | None = None,
    thickness: bool = False,
    geometry: Geometry | None = None,
) -> SectionGroup:
    """Build a :class:`SectionGroup`, add its parameter to the model and the group to the design.

    Parameters
    ----------
    design : Design
        The design (its model receives the :class:`FixedRegion`).
    section : Section
        Section of the model's baseline.
    n, pivot_fraction, name, thickness
        See :meth:`SectionGroup.from_section`.
    geometry : Geometry, optional
        Where the rest positions are read; default the model's baseline.

    Returns
    -------
    SectionGroup
    """
    model: ShapeModel = design.model
    pts = (geometry or model.geometry).points
    group = SectionGroup.from_section(
        section, pts, n=n, pivot_fraction=pivot_fraction, name=name, thickness=thickness
    )
    model.add(group.parameter(), target=group.evaluate(group.initial()))
    design.add(group)
    return group

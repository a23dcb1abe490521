r"""PyGeM FFD parameter files (``.prm``): read, apply as PyGeM does, write.

A ``.prm`` file is an INI file with two sections (PyGeM ``FFD.read_parameters``)::

    [Box info]
    n control points x: 3          (and y, z)
    box length x: 45.0             (and y, z)
    box origin x: -20.0            (and y, z)
    rotation angle x: 0            (and y, z; degrees)

    [Parameters weights]
    parameter x: 0 0 0 0.0         (i j k mu, one line per control; missing ones are 0)
                 2 0 0 0.8
    parameter y: ...
    parameter z: ...

PyGeM's map: the box axes are the columns of :math:`R = R_x(\alpha_x) R_y(\alpha_y) R_z(\alpha_z)`
(counter-clockwise, right-hand rule; PyGeM's ``angles2matrix(z, y, x)``) scaled by the lengths
:math:`L`, so a point :math:`x` has box parameters :math:`u = (R\,\mathrm{diag}\,L)^{-1}(x - o)`;
points with :math:`u \in [0, 1]^3` move by

.. math:: \Delta x = R\, \mathrm{diag}(L) \sum_{ijk} B_i(u_0) B_j(u_1) B_k(u_2)\, \mu_{ijk}

with Bernstein polynomials of degree ``n - 1`` per axis; the others stay.  :func:`read_prm`
returns that as a :class:`~shapeparam.lattice.curvilinear.CurvilinearLattice` (Bernstein bases on
the uniform box grid, ``outside="ignore"``) and world control displacements
:math:`D_{ijk} = R\,\mathrm{diag}(L)\,\mu_{ijk}` (control ``(i, j, k)`` is row
``(i * ny + j) * nz + k``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FileFormatError, InputError
from ._text import decode, read_bytes
from .atomic import atomic_write

if TYPE_CHECKING:
    from ..lattice.curvilinear import CurvilinearLattice

__all__ = ["PygemFFD", "prm_from_lattice", "pygem_rotation", "read_prm", "write_prm"]

PathLike = str | os.PathLike[str]
_AXES = "xyz"
BOX = "Box info"
WEIGHTS = "Parameters weights"


def pygem_rotation(angles_deg: ArrayLike) -> NDArray:
    """PyGeM's rotation ``R = Rx @ Ry @ Rz`` ``(3, 3)`` from angles about x, y, z in degrees."""
    ax, ay, az = np.radians(np.asarray(angles_deg, dtype=np.float64))
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


@dataclass
class PygemFFD:
    """A PyGeM FFD: the box and its weights.

    Attributes
    ----------
    shape : tuple of 3 int
        Control points per axis.
    origin, lengths, angles : (3,) ndarray
        Box origin, edge lengths, rotation angles about x, y, z (degrees).
    mu : (nx, ny, nz, 3) ndarray
        Displacements in box units (PyGeM's ``array_mu_x/y/z`` stacked).
    """

    shape: tuple[int, int, int]
    origin: NDArray
    lengths: NDArray
    angles: NDArray
    mu: NDArray

    @property
    def rotation(self) -> NDArray:
        """``(3, 3)``: the box axes (columns) in the world frame."""
        return pygem_rotation(self.angles)

    def lattice(self) -> CurvilinearLattice:
        """The box as a Bernstein lattice on PyGeM's uniform control grid; outside points stay."""
        from ..lattice.curvilinear import CurvilinearLattice, box_grid

        grid = box_grid(self.origin, self.lengths, self.shape, rotation=self.rotation)
        return CurvilinearLattice(grid, basis="bernstein", outside="ignore")

    @property
    def displacements(self) -> NDArray:
        """World control displacements ``D`` ``(n_control, 3)``: ``R diag(L) mu``."""
        return (self.mu * self.lengths).reshape(-1, 3) @ self.rotation.T

    def deform(self, points: ArrayLike) -> NDArray:
        """Points ``(n, 3)`` deformed as PyGeM's ``FFD.__call__`` does."""
        lattice = self.lattice()
        return lattice.embed(points).apply(self.displacements)


class _Ini:
    """PyGeM's INI subset, with the line of every value (continuation lines kept)."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.sections: dict[str, dict[str, list[tuple[int, str]]]] = {}
        section = key = None
        for lineno, raw in enumerate(text.splitlines(), start=1):
            stripped = raw.strip()
            if not stripped or stripped[0] in "#;":
                continue
            if raw[0] in " \t" and key is not None:
                self.sections[section][key].append((lineno, stripped))  # type: ignore[index]
                continue
            if stripped.startswith("[") and stripped.endswith("]"):
                section, key = stripped[1:-1].strip(), None
                self.sections.setdefault(section, {})
                continue
            if section is None:
                raise FileFormatError(path, "a key before the first [section]", line=lineno)
            sep = [i for i in (stripped.find(":"), stripped.find("=")) if i >= 0]
            if not sep:
                raise FileFormatError(path, f"expected 'key: value', got {stripped!r}", line=lineno)
            k = stripped[: min(sep)].strip().lower()
            value = stripped[min(sep) + 1 :].strip()
            key = k
            self.sections[section][k] = [(lineno, value)] if value else []

    def get(self, section: str, key: str) -> list[tuple[int, str]]:
        if section not in self.sections:
            raise FileFormatError(self.path, f"missing section [{section}]")
        values = self.sections[section].get(key)
        if values is None:
            raise FileFormatError(self.path, f"missing key {key!r} in section [{section}]")
        return values

    def number(self, section: str, key: str, kind: type = float) -> float:
        values = self.get(section, key)
        if len(values) != 1:
            raise FileFormatError(self.path, f"{key!r} in [{section}] must be one number")
        lineno, text = values[0]
        try:
            v = kind(text) if kind is float else int(text)
        except ValueError:
            raise FileFormatError(
                self.path,
                f"{key!r} must be {'an integer' if kind is int else 'a number'}, got {text!r}",
                line=lineno,
            ) from None
        if not math.isfinite(v):
            raise FileFormatError(self.path, f"{key!r} is not finite", line=lineno)
        return v


def read_prm(path: PathLike) -> PygemFFD:
    """Read a PyGeM ``.prm`` FFD parameter file.

    Raises
    ------
    FileFormatError
        A missing section or key, a malformed number, a weight line that is not
        ``i j k mu`` or whose index is outside the lattice, a nonpositive length or a count
        below 2.  The message names the file, the key and the line.
    """
    p = Path(path)
    ini = _Ini(p, decode(p, read_bytes(p)))
    shape = tuple(int(ini.number(BOX, f"n control points {a}", int)) for a in _AXES)
    for a, n in zip(_AXES, shape):
        if n < 2:
            raise FileFormatError(p, f"'n control points {a}' is {n}; PyGeM boxes need >= 2")
    lengths = np.array([ini.number(BOX, f"box length {a}") for a in _AXES])
    for a, L in zip(_AXES, lengths):
        if L <= 0:
            raise FileFormatError(p, f"'box length {a}' must be positive, got {L}")
    origin = np.array([ini.number(BOX, f"box origin {a}") for a in _AXES])
    angles = np.array([ini.number(BOX, f"rotation angle {a}") for a in _AXES])
    mu = np.zeros((*shape, 3))
    for c, a in enumerate(_AXES):
        for lineno, text in ini.get(WEIGHTS, f"parameter {a}"):
            parts = text.split()
            try:
                if len(parts) != 4:
                    raise ValueError
                ijk = tuple(int(v) for v in parts[:3])
                value = float(parts[3])
            except ValueError:
                raise FileFormatError(
                    p, f"'parameter {a}': expected 'i j k mu', got {text!r}", line=lineno
                ) from None
            if any(not 0 <= i < n for i, n in zip(ijk, shape)) or not math.isfinite(value):
                raise FileFormatError(
                    p,
                    f"'parameter {a}': control {ijk} is outside the {shape} lattice"
                    if math.isfinite(value)
                    else f"'parameter {a}': weight {parts[3]!r} is not finite",
                    line=lineno,
                )
            mu[ijk + (c,)] = value
    return PygemFFD(shape, origin, lengths, angles, mu)  # type: ignore[arg-type]


def _fmt(v: float) -> str:
    return repr(float(v))


def write_prm(path: PathLike, ffd: PygemFFD, *, overwrite: bool = True) -> Path:
    """Write a PyGeM ``.prm`` file (every weight listed; values repr-exact), atomically.

    Raises
    ------
    InputError
        A malformed ``ffd`` (shape, lengths, non-finite values).
    """
    shape = tuple(int(n) for n in ffd.shape)
    mu = np.asarray(ffd.mu, dtype=np.float64)
    if len(shape) != 3 or min(shape) < 2 or mu.shape != (*shape, 3):
        raise InputError(
            f"`ffd` must have a 3D shape >= 2 and mu of shape (*shape, 3), got "
            f"{shape} and {mu.shape}"
        )
    vecs = {"box length": ffd.lengths, "box origin": ffd.origin, "rotation angle": ffd.angles}
    for name, v in vecs.items():
        arr = np.asarray(v, dtype=np.float64)
        if arr.shape != (3,) or not np.isfinite(arr).all():
            raise InputError(f"`ffd` {name} must be 3 finite numbers, got {v!r}")
    if (np.asarray(ffd.lengths) <= 0).any() or not np.isfinite(mu).all():
        raise InputError("`ffd` lengths must be positive and mu finite")
    lines = ["", f"[{BOX}]"]
    lines += [f"n control points {a}: {n}" for a, n in zip(_AXES, shape)]
    for name, v in vecs.items():
        lines += [f"{name} {a}: {_fmt(x)}" for a, x in zip(_AXES, v)]
    lines += ["", "", f"[{WEIGHTS}]"]
    for c, a in enumerate(_AXES):
        rows = [f"{i} {j} {k} {_fmt(mu[i, j, k, c])}" for i, j, k in np.ndindex(*shape)]
        lines.append(f"parameter {a}: {rows[0]}")
        lines += [" " * 13 + r for r in rows[1:]]
        lines.append("")
    p = Path(path)
    with atomic_write(p, overwrite=overwrite) as fh:
        fh.write("\n".join(lines) + "\n")
    return p


def prm_from_lattice(lattice: Any, D: ArrayLike, *, atol: float = 1e-9) -> PygemFFD:
    """The PyGeM description of a Bernstein box lattice and control displacements.

    Raises
    ------
    InputError
        The lattice is not a Bernstein box on a uniform grid (PyGeM cannot express it), or its
        box axes are not orthonormal (the rotation matrix is not a rotation).
    """
    G = np.asarray(lattice.control_grid, dtype=np.float64)
    if G.ndim != 4 or any(b.kind != "bernstein" for b in getattr(lattice, "bases", [None])):
        raise InputError("PyGeM boxes are 3D Bernstein lattices; this lattice is not")
    o = G[0, 0, 0]
    E = np.stack([G[-1, 0, 0] - o, G[0, -1, 0] - o, G[0, 0, -1] - o], axis=1)
    L = np.linalg.norm(E, axis=0)
    R = E / L
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > atol or np.linalg.det(R) < 0:
        raise InputError(
            f"the lattice box axes are not an orthonormal right-handed frame (|RᵀR - I| = "
            f"{err:.3g}); PyGeM's rotation angles cannot express it"
        )
    from ..lattice.curvilinear import box_grid

    if np.abs(box_grid(o, L, G.shape[:3], rotation=R) - G).max() > atol * np.abs(L).max():
        raise InputError("the lattice is not a uniform box grid; PyGeM cannot express it")
    # R = Rx Ry Rz: R[0, 2] = sin(ay); R[0, 0] = cos(ay) cos(az); R[1, 2] = -sin(ax) cos(ay)
    ay = np.arcsin(np.clip(R[0, 2], -1, 1))
    ax = np.arctan2(-R[1, 2], R[2, 2])
    az = np.arctan2(-R[0, 1], R[0, 0])
    mu = (np.asarray(D, dtype=np.float64).reshape(-1, 3) @ R) / L
    return PygemFFD(tuple(G.shape[:3]), o, L, np.degrees([ax, ay, az]), mu.reshape(*G.shape))

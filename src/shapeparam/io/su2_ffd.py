r"""SU2 FFD boxes: the FFD section of an SU2 mesh file and SU2's FFD config keywords.

The FFD section (SU2 ``CSurfaceMovement::ReadFFDInfo``) follows the mesh data::

    FFD_NBOX= 1
    FFD_NLEVEL= 1
    FFD_TAG= MAIN_BOX
    FFD_LEVEL= 0
    FFD_DEGREE_I= 10             (FFD_DEGREE_J, and FFD_DEGREE_K in 3D)
    FFD_BLENDING= BEZIER         (or BSPLINE_UNIFORM, then BSPLINE_ORDER_I= 4, _J, [_K])
    FFD_PARENTS= 0               (then one tag per line)
    FFD_CHILDREN= 0              (then one tag per line)
    FFD_CORNER_POINTS= 8         (4 in 2D, with x y only)
    x y z                        (one corner per line)
    FFD_CONTROL_POINTS= 264
    i j k x y z                  (one control per line)
    FFD_SURFACE_POINTS= 120
    marker point u v w           (SU2's parametric coordinates of the surface points)

A box of degrees ``(p, q, r)`` has ``(p + 1) (q + 1) (r + 1)`` controls.  ``BEZIER`` blends with
Bernstein polynomials of the degree; ``BSPLINE_UNIFORM`` with open uniform (clamped) B-splines
of the given *order* (degree + 1), SU2's ``CBSplineBlending`` knots — the ``"bernstein"`` and
``"bspline"`` bases of :mod:`shapeparam.lattice.bases`.  In 2D SU2 extrudes the box to
``z = ±0.5`` with one more degree-1 direction; :meth:`SU2Box.lattice` returns the 2D lattice of
its ``k = 0`` layer.

The config keywords (``FFD_DEFINITION= (TAG, x1, y1, z1, ..., x8, y8, z8)``, ``FFD_DEGREE=
(p, q, r)``, ``FFD_BLENDING=``, ``FFD_BSPLINE_ORDER=``) define boxes from their corners (2D: four
corners, ``x, y, z`` each); SU2 places the controls uniformly in the (trilinear) corner box
(``SetControlPoints_Parallelepiped``).  Corners are numbered ``(0,0,0), (1,0,0), (1,1,0),
(0,1,0)`` and the same with ``k = 1``.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import FileFormatError, InputError
from ._text import decode, read_bytes
from .atomic import atomic_write

if TYPE_CHECKING:
    from ..lattice.curvilinear import CurvilinearLattice

__all__ = [
    "SU2Box",
    "read_su2_config_ffd",
    "read_su2_ffd",
    "su2_deformers",
    "su2_ffd_text",
    "write_su2_ffd",
]

PathLike = str | os.PathLike[str]
BLENDINGS = ("BEZIER", "BSPLINE_UNIFORM")
#: corner order of SU2 boxes, as (i, j, k) in {0, 1}
CORNERS = ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1))


@dataclass
class SU2Box:
    """One SU2 FFD box.

    Attributes
    ----------
    tag : str
    level : int
    degrees : tuple of 3 int
        ``FFD_DEGREE_I/J/K`` (in 2D ``K`` is 1, SU2's extrusion).
    blending : {"BEZIER", "BSPLINE_UNIFORM"}
    orders : tuple of 3 int
        B-spline orders per direction (``BSPLINE_UNIFORM`` only; 2 otherwise).
    dim : int
        2 or 3.
    corners : (8, 3) ndarray
    control_grid : (p + 1, q + 1, r + 1, 3) ndarray
    parents, children : list of str
    surface : list of (marker, point, (u, v, w))
        SU2's parametric coordinates of the surface points, as stored.
    """

    tag: str
    level: int
    degrees: tuple[int, int, int]
    blending: str
    orders: tuple[int, int, int]
    dim: int
    corners: NDArray
    control_grid: NDArray
    parents: list[str] = field(default_factory=list)
    children: list[str] = field(default_factory=list)
    surface: list[tuple[str, int, tuple[float, float, float]]] = field(default_factory=list)

    def lattice(self, **options) -> CurvilinearLattice:
        """The box as a curvilinear lattice on its control points (2D: the ``k = 0`` layer).

        Parameters
        ----------
        **options
            ``outside`` of :class:`~shapeparam.lattice.curvilinear.CurvilinearLattice`.
        """
        from ..lattice.curvilinear import CurvilinearLattice

        G = self.control_grid
        axes = 3 if self.dim == 3 else 2
        if self.dim == 2:
            if not np.array_equal(G[:, :, 0, :2], G[:, :, -1, :2]):
                raise InputError(
                    f"SU2 box {self.tag!r}: the two z layers of a 2D box differ in x, y"
                )
            G = G[:, :, 0, :2]
        if self.blending == "BEZIER":
            return CurvilinearLattice(G, basis="bernstein", **options)
        return CurvilinearLattice(
            G, basis="bspline", degree=[o - 1 for o in self.orders[:axes]], **options
        )

    @property
    def surface_parameters(self) -> NDArray:
        """SU2's stored parametric coordinates ``(m, 3)`` of the surface points."""
        return np.array([uvw for _, _, uvw in self.surface], dtype=np.float64).reshape(-1, 3)


class _Lines:
    def __init__(self, path: Path, lines: list[str], start: int) -> None:
        self.path, self.lines, self.pos = path, lines, start

    def next(self, what: str) -> tuple[int, str]:
        while self.pos < len(self.lines) and not self.lines[self.pos].strip():
            self.pos += 1
        if self.pos >= len(self.lines):
            raise FileFormatError(
                self.path, f"the FFD section is truncated: expected {what}", line=len(self.lines)
            )
        self.pos += 1
        return self.pos, self.lines[self.pos - 1].strip()

    def key(self, name: str) -> tuple[int, str]:
        lineno, text = self.next(f"'{name}='")
        key, _, value = text.partition("=")
        if key.strip().upper() != name:
            raise FileFormatError(self.path, f"expected '{name}=', got {text[:60]!r}", line=lineno)
        return lineno, value.strip()

    def integer(self, name: str, low: int = 0) -> int:
        lineno, value = self.key(name)
        try:
            v = int(value)
        except ValueError:
            raise FileFormatError(
                self.path, f"{name} must be an integer, got {value!r}", line=lineno
            ) from None
        if v < low:
            raise FileFormatError(self.path, f"{name} must be >= {low}, got {v}", line=lineno)
        return v

    def numbers(self, count: int, what: str) -> tuple[int, list[str]]:
        lineno, text = self.next(what)
        parts = text.split()
        if len(parts) < count:
            raise FileFormatError(
                self.path,
                f"{what}: expected {count} values, got {len(parts)}: {text!r}",
                line=lineno,
            )
        return lineno, parts


def _floats(path: Path, lineno: int, parts: list[str], what: str) -> list[float]:
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise FileFormatError(
            path, f"{what}: not numbers: {' '.join(parts)!r}", line=lineno
        ) from None
    if not all(math.isfinite(v) for v in values):
        raise FileFormatError(path, f"{what}: a value is not finite", line=lineno)
    return values


def _read_box(L: _Lines, dim: int) -> SU2Box:
    p = L.path
    _, tag = L.key("FFD_TAG")
    level = L.integer("FFD_LEVEL")
    degrees = [L.integer("FFD_DEGREE_I", 1), L.integer("FFD_DEGREE_J", 1)]
    degrees.append(L.integer("FFD_DEGREE_K", 1) if dim == 3 else 1)
    lineno, text = L.next("'FFD_BLENDING='")
    if text.partition("=")[0].strip().upper() != "FFD_BLENDING":
        raise FileFormatError(
            p,
            f"box {tag!r}: expected 'FFD_BLENDING=', got {text[:60]!r}: FFD information "
            "written by SU2 <= 4.3 has no blending line and SU2 itself refuses it; run SU2_DEF "
            "with DV_KIND= FFD_SETTING again",
            line=lineno,
        )
    blending = text.partition("=")[2].strip()
    blending = blending.upper()
    if blending not in BLENDINGS:
        raise FileFormatError(
            p,
            f"box {tag!r}: FFD_BLENDING must be one of {BLENDINGS}, got {blending!r}",
            line=lineno,
        )
    orders = [2, 2, 2]
    if blending == "BSPLINE_UNIFORM":
        for a, axis in enumerate("IJK"[:dim]):
            orders[a] = L.integer(f"BSPLINE_ORDER_{axis}", 2)
            if orders[a] > degrees[a] + 1:
                raise FileFormatError(
                    p,
                    f"box {tag!r}: BSPLINE_ORDER_{axis}= {orders[a]} exceeds the "
                    f"{degrees[a] + 1} control points of that direction",
                    line=L.pos,
                )
    parents = [L.next("a parent tag")[1] for _ in range(L.integer("FFD_PARENTS"))]
    children = [L.next("a child tag")[1] for _ in range(L.integer("FFD_CHILDREN"))]
    lineno = L.pos + 1
    n_corners = L.integer("FFD_CORNER_POINTS", 1)
    expected = 8 if dim == 3 else 4
    if n_corners != expected:
        raise FileFormatError(
            p,
            f"box {tag!r}: FFD_CORNER_POINTS= {n_corners}; a {dim}D box has {expected}",
            line=lineno,
        )
    corners = np.zeros((8, 3))
    for c in range(n_corners):
        lineno, parts = L.numbers(dim, f"box {tag!r} corner {c}")
        corners[c, :dim] = _floats(p, lineno, parts[:dim], f"box {tag!r} corner {c}")
    if dim == 2:
        corners[4:, :2] = corners[:4, :2]
        corners[:4, 2], corners[4:, 2] = -0.5, 0.5
    shape = tuple(d + 1 for d in degrees)
    n_ctrl = L.integer("FFD_CONTROL_POINTS")
    grid = np.full((*shape, 3), np.nan)
    if n_ctrl:
        if n_ctrl != math.prod(shape):
            raise FileFormatError(
                p,
                f"box {tag!r}: FFD_CONTROL_POINTS= {n_ctrl}, but degrees {tuple(degrees)} "
                f"need {math.prod(shape)}",
                line=L.pos,
            )
        for _ in range(n_ctrl):
            lineno, parts = L.numbers(6, f"box {tag!r} control point 'i j k x y z'")
            try:
                ijk = tuple(int(v) for v in parts[:3])
            except ValueError:
                raise FileFormatError(
                    p, f"box {tag!r}: control indices {parts[:3]} are not integers", line=lineno
                ) from None
            if any(not 0 <= i < n for i, n in zip(ijk, shape)):
                raise FileFormatError(
                    p, f"box {tag!r}: control {ijk} is outside the {shape} lattice", line=lineno
                )
            grid[ijk] = _floats(p, lineno, parts[3:6], f"box {tag!r} control {ijk}")
        missing = np.argwhere(np.isnan(grid[..., 0]))
        if missing.size:
            raise FileFormatError(
                p,
                f"box {tag!r}: control {tuple(int(v) for v in missing[0])} is not given "
                f"({len(missing)} missing; repeated indices?)",
            )
    else:
        grid = _parallelepiped(corners, shape)
    surface = []
    n_surf = L.integer("FFD_SURFACE_POINTS")
    for _ in range(n_surf):
        lineno, parts = L.numbers(5, f"box {tag!r} surface point 'marker point u v w'")
        try:
            point = int(parts[1])
        except ValueError:
            raise FileFormatError(
                p, f"box {tag!r}: surface point index {parts[1]!r} is not an integer", line=lineno
            ) from None
        uvw = _floats(p, lineno, parts[2:5], f"box {tag!r} surface point {point}")
        surface.append((parts[0], point, tuple(uvw)))
    return SU2Box(
        tag,
        level,
        tuple(degrees),
        blending,
        tuple(orders),
        dim,
        corners,
        grid,
        parents,
        children,
        surface,
    )  # type: ignore[arg-type]


def _parallelepiped(corners: NDArray, shape: tuple[int, ...]) -> NDArray:
    """Controls placed uniformly in the trilinear box of the corners (SU2's
    ``SetControlPoints_Parallelepiped``)."""
    t = [np.linspace(0.0, 1.0, n) for n in shape]
    U, V, W = np.meshgrid(*t, indexing="ij")
    grid = np.zeros((*shape, 3))
    for c, (i, j, k) in enumerate(CORNERS):
        w = (U if i else 1 - U) * (V if j else 1 - V) * (W if k else 1 - W)
        grid += w[..., None] * corners[c]
    return grid


def read_su2_ffd(path: PathLike) -> list[SU2Box]:
    """The FFD boxes of an SU2 mesh file (or of a file holding only its FFD section).

    The dimension comes from ``NDIME=`` when the file has one, else from the number of corner
    points of the first box.

    Raises
    ------
    FileFormatError
        No FFD section, a truncated section, a key out of place, counts that do not match
        the degrees, a control index outside the lattice or one missing.  The message names the
        file, the line and the box.
    """
    p = Path(path)
    lines = decode(p, read_bytes(p)).splitlines()
    start = next((i for i, s in enumerate(lines) if s.strip().upper().startswith("FFD_NBOX")), None)
    if start is None:
        raise FileFormatError(p, "no FFD section (no 'FFD_NBOX=' line)")
    dim = None
    for s in lines[:start]:
        if s.strip().upper().startswith("NDIME"):
            dim = int(s.partition("=")[2])
            break
    if dim is None:
        corner_line = next(
            (s for s in lines[start:] if s.strip().upper().startswith("FFD_CORNER_POINTS")), None
        )
        dim = 3 if corner_line is None or int(corner_line.partition("=")[2]) == 8 else 2
    if dim not in (2, 3):
        raise FileFormatError(p, f"NDIME= {dim}: SU2 meshes are 2D or 3D")
    L = _Lines(p, lines, start)
    nbox = L.integer("FFD_NBOX")
    L.integer("FFD_NLEVEL")
    return [_read_box(L, dim) for _ in range(nbox)]


def su2_ffd_text(boxes: list[SU2Box]) -> str:
    """The FFD section text of boxes, values repr-exact (reads back bit-identical)."""
    out = [f"FFD_NBOX= {len(boxes)}", f"FFD_NLEVEL= {1 + max((b.level for b in boxes), default=0)}"]
    for b in boxes:
        out += [f"FFD_TAG= {b.tag}", f"FFD_LEVEL= {b.level}"]
        out += [f"FFD_DEGREE_{a}= {d}" for a, d in zip("IJK"[: b.dim], b.degrees)]
        out.append(f"FFD_BLENDING= {b.blending}")
        if b.blending == "BSPLINE_UNIFORM":
            out += [f"BSPLINE_ORDER_{a}= {o}" for a, o in zip("IJK"[: b.dim], b.orders)]
        out += [f"FFD_PARENTS= {len(b.parents)}", *b.parents]
        out += [f"FFD_CHILDREN= {len(b.children)}", *b.children]
        n_corners = 8 if b.dim == 3 else 4
        out.append(f"FFD_CORNER_POINTS= {n_corners}")
        out += ["\t".join(repr(float(v)) for v in c[: b.dim]) for c in b.corners[:n_corners]]
        G = b.control_grid
        out.append(f"FFD_CONTROL_POINTS= {G[..., 0].size}")
        for i, j, k in np.ndindex(*G.shape[:3]):
            out.append(f"{i}\t{j}\t{k}\t" + "\t".join(repr(float(v)) for v in G[i, j, k]))
        out.append(f"FFD_SURFACE_POINTS= {len(b.surface)}")
        out += [f"{m}\t{pt}\t" + "\t".join(repr(float(v)) for v in uvw) for m, pt, uvw in b.surface]
    return "\n".join(out) + "\n"


def write_su2_ffd(path: PathLike, boxes: list[SU2Box], *, overwrite: bool = True) -> Path:
    """Write an FFD section (to append to an SU2 mesh), atomically."""
    p = Path(path)
    with atomic_write(p, overwrite=overwrite) as fh:
        fh.write(su2_ffd_text(boxes))
    return p


_CFG = re.compile(r"^\s*([A-Z_0-9]+)\s*=\s*(.*?)\s*$")
#: SU2's option tokenizer splits on white space, commas and parentheses; ``;`` separates boxes
_TOKEN_SPLIT = re.compile(r"[\s,()]+")


def _config_keys(path: Path) -> dict[str, tuple[int, str]]:
    """``KEY= value`` entries of an SU2 config, ``%`` comments dropped and lines ending in
    ``\\`` joined with the next (SU2's continuation), each with the line it starts on."""
    keys: dict[str, tuple[int, str]] = {}
    pending, start = "", 0
    for lineno, raw in enumerate(decode(path, read_bytes(path)).splitlines(), start=1):
        text = raw.split("%", 1)[0].rstrip()
        if not pending:
            start = lineno
        if text.endswith("\\"):
            pending += text[:-1] + " "
            continue
        m = _CFG.match(pending + text)
        pending = ""
        if m:
            keys[m.group(1)] = (start, m.group(2))
    return keys


def _config_groups(path: Path, keys: dict[str, tuple[int, str]], key: str) -> list[list[str]]:
    """The ``;``-separated groups of tokens of an option, as SU2 tokenizes them."""
    lineno, value = keys[key]
    groups = [[t for t in _TOKEN_SPLIT.split(g) if t] for g in value.split(";")]
    if not groups or any(not g for g in groups):
        raise FileFormatError(
            path, f"{key}: an empty group in {value!r} (groups are separated by ';')", line=lineno
        )
    return groups


def read_su2_config_ffd(path: PathLike, *, dim: int = 3) -> list[SU2Box]:
    """FFD boxes defined by SU2 config keywords (``FFD_DEFINITION``, ``FFD_DEGREE``,
    ``FFD_BLENDING``, ``FFD_BSPLINE_ORDER``), controls placed as SU2 does.

    Values are tokenized as SU2 does (white space, commas and parentheses separate, ``;``
    separates boxes, a line ending in ``\\`` continues on the next).  A box definition is its
    tag and the 8 corners' ``x y z`` (24 numbers; in 2D the first four corners are used, and
    12 numbers suffice); like SU2, numbers after the 24th are ignored.

    Parameters
    ----------
    path : str or os.PathLike
        An SU2 ``.cfg`` file.
    dim : {2, 3}
        Mesh dimension (2D boxes use four corners).

    Raises
    ------
    FileFormatError
        A missing ``FFD_DEFINITION`` or ``FFD_DEGREE``, a definition with fewer than 24
        coordinates (12 in 2D), degrees not positive integers, an unknown blending.
    InputError
        ``FFD_COORD_SYSTEM`` other than ``CARTESIAN`` (named, with the line).
    """
    p = Path(path)
    keys = _config_keys(p)
    for key in ("FFD_DEFINITION", "FFD_DEGREE"):
        if key not in keys:
            raise FileFormatError(p, f"missing config key {key}")
    if "FFD_COORD_SYSTEM" in keys:
        lcs, system = keys["FFD_COORD_SYSTEM"]
        if system.strip().upper() != "CARTESIAN":
            raise InputError(
                f"{p}:{lcs}: FFD_COORD_SYSTEM= {system.strip()} is not supported: SU2 moves the "
                "controls of a cylindrical, spherical or polar box in (r, theta, z)-like "
                "coordinates and maps the result back to x, y, z, a deformation that is not "
                "linear in the control displacements (only CARTESIAN boxes are read)"
            )
    ldef, ldeg = keys["FFD_DEFINITION"][0], keys["FFD_DEGREE"][0]
    defs = _config_groups(p, keys, "FFD_DEFINITION")
    degs = _config_groups(p, keys, "FFD_DEGREE")
    if len(degs) != len(defs):
        raise FileFormatError(
            p, f"{len(defs)} boxes in FFD_DEFINITION but {len(degs)} in FFD_DEGREE", line=ldeg
        )
    blending = keys.get("FFD_BLENDING", (0, "BEZIER"))[1].upper()
    if blending not in BLENDINGS:
        raise FileFormatError(
            p,
            f"FFD_BLENDING must be one of {BLENDINGS}, got {blending!r}",
            line=keys["FFD_BLENDING"][0],
        )
    orders = (2, 2, 2)
    if "FFD_BSPLINE_ORDER" in keys:
        lo, value = keys["FFD_BSPLINE_ORDER"]
        try:
            orders = tuple(int(v) for v in _TOKEN_SPLIT.split(value) if v)  # type: ignore[assignment]
        except ValueError:
            raise FileFormatError(p, f"FFD_BSPLINE_ORDER: {value!r}", line=lo) from None
    boxes = []
    n_corners = 8 if dim == 3 else 4
    for b, (definition, degree) in enumerate(zip(defs, degs)):
        if len(definition) < 1 + 3 * n_corners:
            raise FileFormatError(
                p,
                f"FFD_DEFINITION box {b}: expected a tag and {3 * n_corners} coordinates "
                f"({n_corners} corners), got {len(definition) - 1}",
                line=ldef,
            )
        tag = definition[0]
        xyz = _floats(p, ldef, definition[1 : 1 + 3 * n_corners], f"FFD_DEFINITION box {tag!r}")
        corners = np.zeros((8, 3))
        corners[:n_corners] = np.reshape(xyz, (n_corners, 3))
        try:
            deg = [int(float(v)) for v in degree]
        except ValueError:
            raise FileFormatError(p, f"FFD_DEGREE box {b}: {degree!r}", line=ldeg) from None
        if len(deg) != 3 or min(deg[:dim]) < 1:
            raise FileFormatError(
                p,
                f"FFD_DEGREE box {tag!r}: need 3 degrees, >= 1 in the {dim} used directions, "
                f"got {deg}",
                line=ldeg,
            )
        if dim == 2:
            corners[4:, :2] = corners[:4, :2]
            corners[:4, 2], corners[4:, 2] = -0.5, 0.5
            deg[2] = 1
        if blending == "BSPLINE_UNIFORM" and (
            len(orders) != 3 or any(not 2 <= o <= d + 1 for o, d in zip(orders[:dim], deg))
        ):
            raise FileFormatError(
                p,
                f"FFD_BSPLINE_ORDER= {orders} for box {tag!r} of degrees {tuple(deg)}: need "
                "three orders, each from 2 to the number of control points of its direction",
                line=keys.get("FFD_BSPLINE_ORDER", (ldeg,))[0],
            )
        shape = tuple(d + 1 for d in deg)
        boxes.append(
            SU2Box(
                tag,
                0,
                tuple(deg),
                blending,
                orders,
                dim,
                corners,  # type: ignore[arg-type]
                _parallelepiped(corners, shape),
            )
        )
    return boxes


def su2_deformers(boxes: list[SU2Box], *, outside: str = "ignore") -> list[Any]:
    """Deformers of SU2 boxes: one per top-level box, a
    :class:`~shapeparam.lattice.nested.NestedLattice` where the box has children (SU2's nested
    FFD: the parent moves the child's control points, the child adds its own; SU2 does not hold
    a child's boundary layer, so neither does this: ``fix_boundary=False``).  Children with
    children of their own nest in turn, to any depth.

    Parameters
    ----------
    boxes : list of SU2Box
        As :func:`read_su2_ffd` returns them.
    outside : {"ignore", "error"}
        Policy of the top-level lattices for points outside them (SU2 leaves them alone).

    Raises
    ------
    InputError
        A child or parent tag that names no box, a box that is its own ancestor or that no
        top-level box reaches.
    """
    from ..lattice.nested import NestedLattice

    by_tag = {b.tag: b for b in boxes}
    for b in boxes:
        for t in (*b.parents, *b.children):
            if t not in by_tag:
                raise InputError(f"SU2 box {b.tag!r} names box {t!r}, which is not in the file")

    reached: set[str] = set()

    def build(b: SU2Box, policy: str, seen: tuple[str, ...]) -> Any:
        reached.add(b.tag)
        if b.tag in seen:
            raise InputError(
                f"SU2 box {b.tag!r} is its own ancestor: {' -> '.join((*seen, b.tag))}"
            )
        if not b.children:
            return b.lattice(outside=policy)
        kids = [build(by_tag[t], "ignore", (*seen, b.tag)) for t in b.children]
        return NestedLattice(b.lattice(outside=policy), kids, fix_boundary=False)

    out = [build(b, outside, ()) for b in boxes if not b.parents]
    lost = [b.tag for b in boxes if b.tag not in reached]
    if lost:
        raise InputError(
            f"SU2 boxes {lost} are not reached from a box without parents (a parent cycle?)"
        )
    return out

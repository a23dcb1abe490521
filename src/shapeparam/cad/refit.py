r"""Refit (the paper's future work): fit each face's B-spline to the lattice-deformed sampling.

Pole transfer (:mod:`shapeparam.cad.transfer`) is exact only when the CAD resolution is fine
enough for the lattice.  The refit instead samples every face densely, deforms the samples (the
points of the discrete surface the parameterization was solved on follow the same map) and
fits a cubic B-spline surface to them by least squares, inserting knots where the deviation
exceeds the tolerance, until every face is within it.

Watertight by construction.  Faces meeting along an edge that is an iso-parametric boundary
of both (as between the patches of a lofted or structured multi-patch model) share one knot
vector along it: the parameter directions linked through shared edges form classes (a union–find
with orientation parity), each with one knot vector, refined together.  Edges are fitted first,
and each face's boundary row of poles is *fixed* to its edge's poles, so two faces that meet
have the same boundary curve, exactly.  Edges that are not iso-parametric on both faces (general
trims) are fitted on their own and their gap is measured and reported, not guaranteed.

The fitted surfaces are non-rational; knot ranges are the original ones, so the faces' pcurves
(their trims) stay valid.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from ..errors import InputError
from .deformed import DeformedCad, apply_to, as_point_map
from .model import CadEdge, CadModel, EdgeUse
from .surface import BSplineCurve, BSplineSurface, basis_matrix, fit_curve

__all__ = ["refit"]

_PER_SPAN = 6  # samples per knot span and direction


@dataclass
class _DirClass:
    """One shared parameter direction: its degree and normalized knots ``{break: mult}``."""

    degree: int
    breaks: dict[float, int]

    def full(self) -> NDArray:
        p = self.degree
        inner = [b for k in sorted(self.breaks) for b in [k] * self.breaks[k]]
        return np.array([0.0] * (p + 1) + inner + [1.0] * (p + 1))


class _Classes:
    """Union–find over (face, direction) with orientation parity."""

    def __init__(self, n_faces: int) -> None:
        self.parent = {(f, d): (f, d) for f in range(n_faces) for d in (0, 1)}
        self.parity = {k: False for k in self.parent}

    def find(self, k: tuple[int, int]) -> tuple[tuple[int, int], bool]:
        par = False
        while self.parent[k] != k:
            par ^= self.parity[k]
            k = self.parent[k]
        return k, par

    def union(self, a: tuple[int, int], b: tuple[int, int], flip: bool) -> bool:
        ra, pa = self.find(a)
        rb, pb = self.find(b)
        if ra == rb:
            return (pa ^ pb) == flip
        self.parent[rb] = ra
        self.parity[rb] = pa ^ pb ^ flip
        return True


def _run_dir(use: EdgeUse) -> int:
    return 1 if use.axis == "u" else 0


def _range(surface: BSplineSurface, d: int) -> tuple[float, float]:
    u0, u1, v0, v1 = surface.bounds
    return (u0, u1) if d == 0 else (v0, v1)


def _normalized(use: EdgeUse, surface: BSplineSurface, t: NDArray) -> NDArray:
    s0, s1 = _range(surface, _run_dir(use))
    return (use.scale * t + use.offset - s0) / (s1 - s0)


def _structured(edge: CadEdge, model: CadModel) -> bool:
    """Whether every use is an iso-parametric boundary spanning the face's whole range."""
    if not edge.uses or any(u.axis is None for u in edge.uses):
        return False
    t = np.array(edge.bounds)
    for u in edge.uses:
        r = _normalized(u, model.faces[u.face].surface, t)
        if not (np.allclose(np.sort(r), [0.0, 1.0], atol=1e-9)):
            return False
    return True


def _interior(
    knots: NDArray, degree: int, new_degree: int, flip: bool, s0: float, s1: float
) -> dict[float, int]:
    vals, mult = np.unique(np.round(knots, 13), return_counts=True)
    out = {}
    for k, m in zip(vals[1:-1], mult[1:-1]):
        r = (k - s0) / (s1 - s0)
        r = round(1.0 - r if flip else r, 12)
        out[r] = int(min(new_degree, m + new_degree - degree))
    return out


def _face_knots(cls: _DirClass, flip: bool, s0: float, s1: float) -> NDArray:
    r = cls.full()
    if flip:
        r = (1.0 - r)[::-1]
    return s0 + r * (s1 - s0)


def _samples(knots: NDArray) -> NDArray:
    vals = np.unique(knots)
    pts = [np.linspace(a, b, _PER_SPAN, endpoint=False) for a, b in itertools.pairwise(vals)]
    return np.concatenate(pts + [vals[-1:]])


def _midpoints(x: NDArray) -> NDArray:
    return 0.5 * (x[:-1] + x[1:])


def _fit_face(
    u: NDArray,
    v: NDArray,
    X: NDArray,
    ku: NDArray,
    kv: NDArray,
    pu: int,
    pv: int,
    fixed: dict[tuple[str, int], NDArray],
) -> BSplineSurface:
    Bu = basis_matrix(ku, pu, u)
    Bv = basis_matrix(kv, pv, v)
    nu, nv = Bu.shape[1], Bv.shape[1]
    P = np.zeros((nu, nv, 3))
    known = np.zeros((nu, nv), dtype=bool)
    for (axis, idx), row in fixed.items():
        if axis == "u":
            P[idx] = row
            known[idx] = True
        else:
            P[:, idx] = row
            known[:, idx] = True
    A = sps.kron(Bu, Bv, format="csr")
    k = known.ravel()
    rhs = X.reshape(-1, 3) - A[:, k] @ P.reshape(-1, 3)[k]
    Af = A[:, ~k]
    N = (Af.T @ Af).tocsc()
    sol = spla.splu(N).solve(np.asarray(Af.T @ rhs))
    flat = P.reshape(-1, 3)
    flat[~k] = sol
    return BSplineSurface(flat.reshape(nu, nv, 3), ku, kv, pu, pv)


def refit(
    model: CadModel,
    deformation: Any,
    tolerance: float,
    *,
    degree: int = 3,
    max_rounds: int = 10,
    max_spans: int = 256,
) -> DeformedCad:
    """Least-squares refit of every face to its deformed sampling, watertight along shared edges.

    Parameters
    ----------
    model : CadModel
    deformation : callable or ShapeModel
        See :func:`~shapeparam.cad.deformed.as_point_map`.
    tolerance : float
        Largest allowed distance between a new face and the deformed sampling (model units);
        knots are inserted until every face and edge is within it or ``max_rounds`` is reached.
    degree : int
        Lowest degree of the fitted splines in each direction (the original degree if higher).
    max_rounds : int
        Refinement rounds at most.
    max_spans : int
        Knot spans per parameter direction at most; refinement stops there (the report then
        says ``converged=False``).

    Returns
    -------
    DeformedCad
        ``info`` holds ``rounds``, ``converged`` and ``knots_inserted``.

    Raises
    ------
    InputError
        A non-positive tolerance or degree.
    """
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise InputError(f"`tolerance` must be positive, got {tolerance}")
    if degree < 1:
        raise InputError(f"`degree` must be at least 1, got {degree}")
    f = as_point_map(deformation)
    faces = model.faces
    uf = _Classes(len(faces))
    structured = {e.index: _structured(e, model) for e in model.edges}
    for e in model.edges:
        if not structured[e.index]:
            continue
        a = e.uses[0]
        for b in e.uses[1:]:
            flip = (a.scale > 0) != (b.scale > 0)
            if not uf.union((a.face, _run_dir(a)), (b.face, _run_dir(b)), flip):
                structured[e.index] = False  # inconsistent orientation: fit it on its own
    classes: dict[tuple[int, int], _DirClass] = {}
    for fi, face in enumerate(faces):
        s = face.surface
        for d, p in enumerate((s.degree_u, s.degree_v)):
            root, _ = uf.find((fi, d))
            c = classes.setdefault(root, _DirClass(max(degree, p), {}))
            c.degree = max(c.degree, p)
    for fi, face in enumerate(faces):
        s = face.surface
        for d, (kn, p) in enumerate(((s.knots_u, s.degree_u), (s.knots_v, s.degree_v))):
            root, par = uf.find((fi, d))
            c = classes[root]
            for r, m in _interior(kn, p, c.degree, par, *_range(s, d)).items():
                c.breaks[r] = max(c.breaks.get(r, 0), m)
    free_edges: dict[int, NDArray] = {}  # knot vectors (edge parameter) of unstructured edges
    for e in model.edges:
        if e.curve is not None and not structured[e.index]:
            c = e.curve
            from .surface import elevated_knots

            free_edges[e.index] = elevated_knots(c.knots, c.degree, max(degree, c.degree))
    old_edge_pts: dict[int, Any] = {}
    inserted = 0
    rounds = 0
    converged = False
    surfaces: list[BSplineSurface] = []
    curves: list[BSplineCurve | None] = []
    capped = False
    for rounds in range(1, max_rounds + 1):  # noqa: B007 - the count is reported
        if capped:
            break
        marks: dict[tuple[int, int], set[float]] = {}
        curves = [None] * len(model.edges)
        fixed: dict[int, dict[tuple[str, int], NDArray]] = {i: {} for i in range(len(faces))}
        # 1. edges first
        for e in model.edges:
            if e.curve is None:
                continue
            if structured[e.index]:
                a = e.uses[0]
                fa = faces[a.face]
                root, par = uf.find((a.face, _run_dir(a)))
                s0, s1 = _range(fa.surface, _run_dir(a))
                ks = _face_knots(classes[root], par, s0, s1)  # in face a's running parameter
                p = classes[root].degree
                sa = _samples(ks)
                t = (sa - a.offset) / a.scale
                X = apply_to(
                    f,
                    fa.surface.evaluate(*e.pcurve_uv(fa, t).T),
                    f"edge {e.index} (trim of face {a.face})",
                )
                fit = fit_curve(sa, X, ks, p)
                # the edge's own 3D curve, in its parameter t = (s - offset) / scale
                kt = (ks - a.offset) / a.scale
                if a.scale > 0:
                    curves[e.index] = BSplineCurve(fit.poles, kt, p)
                    t_order = fit.poles
                else:
                    curves[e.index] = BSplineCurve(fit.poles[::-1].copy(), kt[::-1].copy(), p)
                    t_order = fit.poles[::-1]
                for use in e.uses:
                    row = t_order if use.scale > 0 else t_order[::-1]
                    fixed[use.face][(use.axis, use.side)] = np.array(row)
                # check the edge between samples
                sm = _midpoints(sa)
                tm = (sm - a.offset) / a.scale
                dev = np.linalg.norm(
                    fit.evaluate(sm) - f(fa.surface.evaluate(*e.pcurve_uv(fa, tm).T)), axis=1
                )
                _mark(marks, root, par, s0, s1, sm, dev, tolerance)
            else:
                kt = free_edges[e.index]
                p = max(degree, e.curve.degree)
                t = _samples(kt)
                X = old_edge_pts.get((e.index, len(t)))
                if X is None:
                    X = apply_to(f, e.curve.evaluate(t), f"edge {e.index}")
                    old_edge_pts[(e.index, len(t))] = X
                fit = fit_curve(t, X, kt, p)
                curves[e.index] = fit
                tm = _midpoints(t)
                dev = np.linalg.norm(fit.evaluate(tm) - f(e.curve.evaluate(tm)), axis=1)
                bad = dev > tolerance
                if bad.any():
                    vals = np.unique(kt)
                    spans = np.searchsorted(vals, tm[bad], side="right") - 1
                    mids = {0.5 * (vals[s] + vals[s + 1]) for s in spans}
                    if len(np.unique(kt)) + len(mids) <= max_spans:
                        free_edges[e.index] = np.sort(np.concatenate([kt, sorted(mids)]))
                        inserted += len(mids)
        # 2. faces, boundary rows fixed to their edges
        surfaces = []
        for fi, face in enumerate(faces):
            s = face.surface
            knots, degs, roots = [], [], []
            for d in (0, 1):
                root, par = uf.find((fi, d))
                knots.append(_face_knots(classes[root], par, *_range(s, d)))
                degs.append(classes[root].degree)
                roots.append((root, par))
            u, v = _samples(knots[0]), _samples(knots[1])
            X = apply_to(f, s.evaluate_grid(u, v).reshape(-1, 3), f"face {fi}").reshape(
                len(u), len(v), 3
            )
            new = _fit_face(u, v, X, knots[0], knots[1], degs[0], degs[1], fixed[fi])
            surfaces.append(new)
            um, vm = _midpoints(u), _midpoints(v)
            old = s.evaluate_grid(um, vm).reshape(-1, 3)
            dev = np.linalg.norm(new.evaluate_grid(um, vm).reshape(-1, 3) - f(old), axis=1)
            dev = dev.reshape(len(um), len(vm))
            for d, (root, par) in enumerate(roots):
                s0, s1 = _range(s, d)
                per = dev.max(axis=1 - d)
                _mark(marks, root, par, s0, s1, um if d == 0 else vm, per, tolerance)
        if not marks and all(
            _edge_ok(model, e, curves, f, tolerance)
            for e in model.edges
            if not structured[e.index] and e.curve is not None
        ):
            converged = True
            break
        for root, bad in marks.items():
            c = classes[root]
            edges = np.array([0.0, *sorted(c.breaks), 1.0])
            spans = np.clip(
                np.searchsorted(edges, sorted(bad), side="right") - 1, 0, len(edges) - 2
            )
            for sp in set(spans.tolist()):
                mid = round(0.5 * (edges[sp] + edges[sp + 1]), 12)
                if len(c.breaks) + 1 >= max_spans:
                    capped = True
                    break
                if mid not in c.breaks:
                    c.breaks[mid] = 1
                    inserted += 1
    return DeformedCad(
        model,
        surfaces,
        curves,
        f,
        method="refit",
        info={
            "rounds": rounds,
            "converged": converged,
            "knots_inserted": inserted,
            "tolerance": float(tolerance),
        },
    )


def _mark(
    marks: dict,
    root: tuple[int, int],
    par: bool,
    s0: float,
    s1: float,
    at: NDArray,
    dev: NDArray,
    tol: float,
) -> None:
    """Record the class knot spans (as normalized midpoints) where ``dev`` exceeds ``tol``."""
    bad = dev > tol
    if not bad.any():
        return
    return_set = marks.setdefault(root, set())
    r = (np.asarray(at)[bad] - s0) / (s1 - s0)
    if par:
        r = 1.0 - r
    return_set.update(np.round(r, 12).tolist())


def _edge_ok(model: CadModel, e: CadEdge, curves: list, f: Any, tol: float) -> bool:
    c = curves[e.index]
    t = np.linspace(*e.bounds, 41)
    return bool(np.linalg.norm(c.evaluate(t) - f(e.curve.evaluate(t)), axis=1).max() <= tol)

"""Nonlinear shape parameters: derivatives, independent references, invariants, bad input.

Every jacobian is checked against central differences of ``value`` and every hessian against
central differences of ``jacobian``, on random configurations drawn by hypothesis.  Values are
checked against independent formulas (trimesh's volume and area, regular polygons, arccos).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps
import trimesh
from hypothesis import assume, given
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.constraints.angle import Angle
from shapeparam.constraints.area import EnclosedArea
from shapeparam.constraints.collinear import Collinearity
from shapeparam.constraints.distance import Distance
from shapeparam.constraints.planarity import Planarity
from shapeparam.constraints.surface_area import SurfaceArea
from shapeparam.constraints.volume import EnclosedVolume
from shapeparam.errors import InputError, SolveError
from shapeparam.geometry import Geometry

SEEDS = st.integers(0, 2**32 - 1)
AMPLITUDE = st.floats(0.0, 0.25)


def dense(a) -> np.ndarray:
    return a.toarray() if sps.issparse(a) else np.asarray(a, dtype=np.float64)


def fd_jacobian(p, P: np.ndarray, h: float = 1e-6) -> np.ndarray:
    flat = P.ravel().astype(np.float64)
    out = np.zeros((p.size, flat.size))
    for c in range(flat.size):
        e = np.zeros_like(flat)
        e[c] = h
        out[:, c] = p.value((flat + e).reshape(P.shape)) - p.value((flat - e).reshape(P.shape))
        out[:, c] /= 2 * h
    return out


def fd_hessian(p, P: np.ndarray, w: np.ndarray, h: float = 1e-6) -> np.ndarray:
    flat = P.ravel().astype(np.float64)
    out = np.zeros((flat.size, flat.size))
    for c in range(flat.size):
        e = np.zeros_like(flat)
        e[c] = h
        jp = dense(p.jacobian((flat + e).reshape(P.shape)))
        jm = dense(p.jacobian((flat - e).reshape(P.shape)))
        out[:, c] = w @ (jp - jm) / (2 * h)
    return out


def check_derivatives(p, P: np.ndarray, rng: np.random.Generator, rtol: float = 1e-6) -> None:
    """Analytic jacobian/hessian against central differences, relative to their size."""
    J = dense(p.jacobian(P))
    assert J.shape == (p.size, P.size)
    Jfd = fd_jacobian(p, P)
    assert np.abs(J - Jfd).max() <= rtol * max(1.0, np.abs(J).max())
    w = rng.normal(size=p.size)
    H = dense(p.hessian(P, w))
    assert H.shape == (P.size, P.size)
    assert np.abs(H - H.T).max() <= 1e-12 * max(1.0, np.abs(H).max())
    Hfd = fd_hessian(p, P, w)
    assert np.abs(H - Hfd).max() <= rtol * max(1.0, np.abs(H).max())


def bound(p, points, **kw) -> np.ndarray:
    """Bind ``p`` to a geometry made of ``points``; return its rest coordinates."""
    g = Geometry(points, **kw)
    p.bind(g)
    return g.points[p.vertices].copy()


def ellipsoid(subdivisions: int = 1) -> trimesh.Trimesh:
    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    m.vertices = m.vertices * np.array([1.0, 0.6, 0.4])
    return m


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


# ---------------------------------------------------------------------- derivatives
@given(seed=SEEDS, dim=st.sampled_from([2, 3]))
def test_distance_derivatives(seed, dim):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(5, dim))
    assume(np.linalg.norm(pts[1] - pts[3]) > 0.1)
    p = Distance(1, 3)
    P = bound(p, pts)
    check_derivatives(p, P, rng)
    assert p.value(P)[0] == pytest.approx(np.linalg.norm(pts[1] - pts[3]), rel=1e-15)


@given(seed=SEEDS, amp=AMPLITUDE, k=st.integers(3, 12))
def test_area_2d_derivatives(seed, amp, k):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    pts = np.c_[np.cos(t), 0.5 * np.sin(t)][:: rng.choice([-1, 1])]  # either orientation
    p = EnclosedArea(np.arange(k))
    P = bound(p, pts, closed=True)
    P = P + amp * 0.1 * rng.normal(size=P.shape)
    check_derivatives(p, P, rng)


@given(seed=SEEDS, amp=AMPLITUDE, k=st.integers(3, 10))
def test_area_3d_derivatives(seed, amp, k):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    R = random_rotation(rng)
    pts = np.c_[np.cos(t), 0.5 * np.sin(t), 0 * t] @ R.T + rng.normal(size=3)
    p = EnclosedArea(np.arange(k))
    P = bound(p, pts)
    P = P + amp * 0.1 * rng.normal(size=P.shape)
    check_derivatives(p, P, rng)


@given(seed=SEEDS, amp=AMPLITUDE, n_faces=st.integers(1, 12))
def test_surface_area_derivatives(seed, amp, n_faces):
    rng = np.random.default_rng(seed)
    m = ellipsoid(1)
    faces = m.faces[rng.choice(len(m.faces), n_faces, replace=False)]
    p = SurfaceArea(faces)
    P = bound(p, m.vertices, faces=m.faces)
    P = P + amp * 0.1 * rng.normal(size=P.shape)
    check_derivatives(p, P, rng)


@given(seed=SEEDS, amp=AMPLITUDE)
def test_volume_derivatives(seed, amp):
    rng = np.random.default_rng(seed)
    m = ellipsoid(1)
    p = EnclosedVolume(m.faces[:, :: rng.choice([-1, 1])])  # outward or inward
    P = bound(p, m.vertices, faces=m.faces)
    P = P + amp * 0.2 * rng.normal(size=P.shape)
    check_derivatives(p, P, rng)


@given(seed=SEEDS, mode=st.sampled_from(["2d", "2d-direction", "3d", "3d-axis", "3d-direction"]))
def test_angle_derivatives(seed, mode):
    rng = np.random.default_rng(seed)
    dim = 2 if mode.startswith("2d") else 3
    pts = rng.normal(size=(5, dim))
    kw = {}
    if mode.endswith("direction"):
        kw["direction"] = rng.normal(size=dim)
        second = None
    else:
        second = (0, 3)  # shares vertex 0 with the first direction, like a wedge angle
    if mode == "3d-axis":
        kw["axis"] = rng.normal(size=3)
    p = Angle((0, 2), second, **kw)
    u = pts[2] - pts[0]
    w = kw.get("direction", pts[3] - pts[0] if second else None)
    assume(np.linalg.norm(u) > 0.2 and np.linalg.norm(w) > 0.2)
    cos = u @ w / np.linalg.norm(u) / np.linalg.norm(w)
    assume(abs(cos) < 0.98)
    if "axis" in kw:
        n = kw["axis"] / np.linalg.norm(kw["axis"])
        assume(np.linalg.norm(u - (u @ n) * n) > 0.2 and np.linalg.norm(w - (w @ n) * n) > 0.2)
    P = bound(p, pts)
    check_derivatives(p, P, rng, rtol=1e-5)


@given(seed=SEEDS, amp=AMPLITUDE, k=st.integers(3, 9), dim=st.sampled_from([2, 3]))
def test_collinearity_derivatives(seed, amp, k, dim):
    rng = np.random.default_rng(seed)
    line = np.linspace(0, 1, k)[:, None] * rng.normal(size=dim)
    assume(np.linalg.norm(line[-1]) > 0.3)
    pts = line + amp * 0.3 * rng.normal(size=(k, dim))
    p = Collinearity(np.arange(k))
    P = bound(p, pts)
    check_derivatives(p, P, rng)
    assert p.size == (k - 2) * (dim - 1)


@given(seed=SEEDS, amp=AMPLITUDE, k=st.integers(4, 10))
def test_planarity_derivatives(seed, amp, k):
    rng = np.random.default_rng(seed)
    R = random_rotation(rng)
    pts = np.c_[rng.uniform(-1, 1, size=(k, 2)), np.zeros(k)] @ R.T
    p = Planarity(np.arange(k))
    P = bound(p, pts)
    a, b, c = (P[i] for i in p._anchors)
    assume(np.linalg.norm(np.cross(b - a, c - a)) > 0.2)
    check_derivatives(p, P + amp * 0.2 * rng.normal(size=P.shape), rng)


def test_the_model_uses_the_analytic_hessians():
    """A ShapeParameter subclass that kept the FD default would be slow; ours override it."""
    from shapeparam.core.parameter import ShapeParameter

    for cls in (
        Distance,
        EnclosedArea,
        SurfaceArea,
        EnclosedVolume,
        Angle,
        Collinearity,
        Planarity,
    ):
        assert cls.hessian is not ShapeParameter.hessian
        assert cls.linear is False


# ---------------------------------------------------------------------- independent values
def test_volume_and_area_match_trimesh():
    rng = np.random.default_rng(5)
    m = trimesh.creation.icosphere(subdivisions=2)
    m.vertices = m.vertices * np.array([1.3, 0.7, 0.2]) + rng.normal(size=3)
    g = Geometry(m.vertices, faces=m.faces)
    v, a = EnclosedVolume.of(g), SurfaceArea.of(g)
    v.bind(g)
    a.bind(g)
    assert v.value(g.points[v.vertices])[0] == pytest.approx(m.volume, rel=1e-13)
    assert a.value(g.points[a.vertices])[0] == pytest.approx(m.area, rel=1e-13)


def test_volume_of_a_box_and_of_two_shells():
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    other = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    other.vertices += 10.0
    both = trimesh.util.concatenate([box, other])
    g = Geometry(both.vertices, faces=both.faces)
    v = EnclosedVolume.of(g)
    v.bind(g)
    assert v.value(g.points[v.vertices])[0] == pytest.approx(6.0 + 0.125, rel=1e-14)


@pytest.mark.parametrize("k", [3, 4, 7, 50])
def test_area_of_regular_polygons(k):
    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    pts = 2.0 * np.c_[np.cos(t), np.sin(t)] + 100.0  # far from the origin: centring matters
    ref = 0.5 * k * 4.0 * np.sin(2 * np.pi / k)
    for order in (1, -1):  # clockwise loops report a positive area too
        p = EnclosedArea(np.arange(k)[::order])
        p.bind(Geometry(pts, closed=True))
        assert p.value(pts[p.vertices])[0] == pytest.approx(ref, rel=1e-13)
    rot = random_rotation(np.random.default_rng(k))
    pts3 = np.c_[pts, np.zeros(k)] @ rot.T
    p = EnclosedArea(np.arange(k))
    p.bind(Geometry(pts3))
    assert p.value(pts3)[0] == pytest.approx(ref, rel=1e-12)


def test_airfoil_section_area_and_trailing_edge_angle():
    foil = sp.airfoil.naca4("0012", n=401)
    a = EnclosedArea.of(foil)
    a.bind(foil)
    # thin-airfoil reference: the NACA 4-digit area is 0.6851 t c² for the open trailing edge
    assert a.value(foil.points)[0] == pytest.approx(0.6851 * 0.12, rel=2e-3)
    n = foil.n_points
    te = Angle((0, 5), (n - 1, n - 6))
    te.bind(foil)
    u = foil.points[5] - foil.points[0]
    w = foil.points[n - 6] - foil.points[n - 1]
    ref = np.arctan2(u[0] * w[1] - u[1] * w[0], u @ w)
    assert te.value(foil.points[te.vertices])[0] == pytest.approx(ref, abs=1e-15)


@given(seed=SEEDS)
def test_unsigned_angle_matches_arccos(seed):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(4, 3))
    u, w = pts[1] - pts[0], pts[3] - pts[2]
    cos = u @ w / np.linalg.norm(u) / np.linalg.norm(w)
    assume(abs(cos) < 0.999 and min(np.linalg.norm(u), np.linalg.norm(w)) > 0.1)
    p = Angle((0, 1), (2, 3))
    P = bound(p, pts)
    assert p.value(P)[0] == pytest.approx(np.arccos(cos), abs=1e-12)


def test_signed_angle_does_not_wrap_at_pi():
    """Near ±π the value continues past π instead of jumping to −π (branch centred on rest)."""
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.01]])
    p = Angle((0, 1), (0, 2))
    P = bound(p, pts)
    assert p.value(P)[0] == pytest.approx(np.pi - 0.01, abs=1e-5)
    P2 = P.copy()
    P2[2, 1] = -0.01
    assert p.value(P2)[0] == pytest.approx(np.pi + 0.01, abs=1e-5)


def test_angle_about_an_axis_is_the_projected_angle():
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 5.0], [0.0, 1.0, -3.0]])
    p = Angle((0, 1), (0, 2), axis=(0, 0, 2.0))
    P = bound(p, pts)
    assert p.value(P)[0] == pytest.approx(np.pi / 2, abs=1e-15)


@given(seed=SEEDS, dim=st.sampled_from([2, 3]))
def test_collinearity_is_the_offset_from_the_end_line(seed, dim):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=dim), rng.normal(size=dim)
    assume(np.linalg.norm(b - a) > 0.3)
    s = np.sort(rng.uniform(0.1, 0.9, size=4))
    straight = a + s[:, None] * (b - a)
    pts = np.vstack([a, straight, b])
    p = Collinearity(np.arange(6))
    P = bound(p, pts)
    assert np.abs(p.value(P)).max() <= 1e-14 * (1 + np.abs(pts).max())
    bump = rng.normal(size=(4, dim)) * 0.1
    P2 = P.copy()
    P2[1:-1] += bump
    e = (b - a) / np.linalg.norm(b - a)
    perp = bump - np.outer(bump @ e, e)
    got = p.value(P2).reshape(4, dim - 1)
    assert np.linalg.norm(got, axis=1) == pytest.approx(np.linalg.norm(perp, axis=1), rel=1e-12)


def test_planarity_vanishes_on_planes_and_measures_distances():
    rng = np.random.default_rng(1)
    R = random_rotation(rng)
    pts = np.c_[rng.uniform(-1, 1, size=(8, 2)), np.zeros(8)] @ R.T + 3.0
    p = Planarity(np.arange(8))
    P = bound(p, pts)
    assert np.abs(p.value(P)).max() <= 1e-14 * 10
    assert len(p.anchors) == 3 and len(p.labels()) == p.size == 5
    P2 = P.copy()
    others = p._others
    P2[others] += 0.05 * R[:, 2]  # lift the non-anchor vertices along the normal
    assert np.abs(np.abs(p.value(P2)) - 0.05).max() <= 1e-13


# ---------------------------------------------------------------------- invariants
@given(seed=SEEDS)
def test_rigid_motion_invariance_and_homogeneity(seed):
    rng = np.random.default_rng(seed)
    m = ellipsoid(1)
    g = Geometry(m.vertices, faces=m.faces)
    R, t = random_rotation(rng), rng.normal(size=3)
    cases = [
        (EnclosedVolume.of(g), 3),
        (SurfaceArea.of(g), 2),
        (Distance(0, 7), 1),
        (Angle((0, 7), (3, 9)), 0),
        (EnclosedArea([0, 7, 9]), 2),
    ]
    for p, degree in cases:
        p.bind(g)
        P = g.points[p.vertices]
        val = p.value(P)[0]
        assert p.value(P @ R.T + t)[0] == pytest.approx(val, rel=1e-12)
        J = dense(p.jacobian(P)).ravel()
        # Euler: x · ∇f = degree · f ; translations: Σ_v ∂f/∂v = 0
        assert J @ P.ravel() == pytest.approx(degree * val, rel=1e-10, abs=1e-12)
        assert np.abs(J.reshape(-1, 3).sum(axis=0)).max() <= 1e-12 * max(1.0, abs(val))


def test_registered_by_name(fresh_registry):
    for name, cls in [
        ("distance", Distance),
        ("enclosed-area", EnclosedArea),
        ("surface-area", SurfaceArea),
        ("volume", EnclosedVolume),
        ("angle", Angle),
        ("collinearity", Collinearity),
        ("planarity", Planarity),
    ]:
        assert fresh_registry.parameter(name) is cls
        assert cls.kind == name


# ---------------------------------------------------------------------- bad input
def closed_geometry() -> tuple[Geometry, np.ndarray]:
    m = ellipsoid(1)
    return Geometry(m.vertices, faces=m.faces), np.array(m.faces)


def test_volume_of_an_open_surface_names_the_parameter_and_edge():
    g, faces = closed_geometry()
    model = sp.ShapeModel(g, sp.Lattice.around(g, shape=(3, 3, 3)))
    with pytest.raises(InputError, match=r"'tank'.*open: edge \(\d+, \d+\)"):
        model.add(EnclosedVolume(faces[1:]), name="tank")
    assert "tank" not in model


def test_volume_of_a_non_manifold_surface():
    g, faces = closed_geometry()
    extra = np.array([[faces[0, 0], faces[0, 1], g.n_points - 1]])
    geo = Geometry(g.points, faces=np.vstack([faces, extra]))
    p = EnclosedVolume(np.vstack([faces, extra]), name="fin")
    with pytest.raises(InputError, match=r"'fin'.*non-manifold.*shared by 3 faces"):
        p.bind(geo)


def test_volume_with_a_flipped_face():
    g, faces = closed_geometry()
    bad = faces.copy()
    bad[4] = bad[4, ::-1]
    with pytest.raises(InputError, match="inconsistent orientation"):
        EnclosedVolume(bad, name="v").bind(g)


def test_volume_needs_3d_and_a_repeated_vertex_is_refused():
    with pytest.raises(InputError, match="repeats a vertex"):
        EnclosedVolume([[0, 1, 1]])
    with pytest.raises(InputError, match="3D"):
        EnclosedVolume([[0, 1, 2], [0, 2, 1]]).bind(Geometry(np.eye(3)[:, :2]))
    with pytest.raises(InputError, match="faces"):
        EnclosedVolume.of(Geometry(np.eye(3)))


def test_degenerate_angles_are_refused_with_the_parameter_name():
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    g = Geometry(pts)
    p = Angle((0, 1), (0, 2), name="te")
    with pytest.raises(InputError, match=r"'te'.*parallel.*axis"):
        p.bind(g)
    with pytest.raises(InputError, match=r"zero length"):
        Angle((0, 1), (0, 3), name="z").bind(g)
    with pytest.raises(InputError, match="exactly one"):
        Angle((0, 1))
    with pytest.raises(InputError, match="itself"):
        Angle((1, 1), (0, 2))
    with pytest.raises(InputError, match="only applies to a 3D"):
        Angle((0, 1), (0, 2), axis=(0, 0, 1)).bind(Geometry(pts[:, :2] + np.eye(4, 2)))
    with pytest.raises(InputError, match="parallel to `axis`"):
        Angle((0, 1), (0, 2), axis=(1, 0, 0)).bind(g)


def test_degenerate_angle_met_during_a_solve_is_a_solve_error():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    p = Angle((0, 1), (0, 2), name="wedge")
    P = bound(p, pts)
    P[2] = P[0]
    with pytest.raises(SolveError, match="'wedge'"):
        p.jacobian(P)


def test_other_bad_inputs():
    g2 = Geometry(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]), closed=True)
    with pytest.raises(InputError, match="same"):
        Distance(2, 2)
    with pytest.raises(InputError, match="coincide"):
        Distance(0, 1, name="t").bind(Geometry(np.zeros((2, 2))))
    with pytest.raises(InputError, match="at least 3"):
        EnclosedArea([0, 1])
    with pytest.raises(InputError, match="no area"):
        EnclosedArea([0, 1, 2]).bind(Geometry(np.array([[0.0, 0], [1, 0], [2, 0]])))
    with pytest.raises(InputError, match="not planar"):
        EnclosedArea([0, 1, 2, 3]).bind(Geometry(np.c_[g2.points, [0, 0, 0, 0.3]]))
    with pytest.raises(InputError, match="at least 3"):
        Collinearity([0, 1])
    with pytest.raises(InputError, match="repeated"):
        Collinearity([0, 1, 0])
    with pytest.raises(InputError, match="coincide"):
        Collinearity([0, 1, 2]).bind(Geometry(np.array([[0.0, 0], [1, 0], [0, 0]])))
    with pytest.raises(InputError, match="3D"):
        Planarity([0, 1, 2, 3]).bind(g2)
    with pytest.raises(InputError, match="collinear"):
        Planarity([0, 1, 2, 3]).bind(Geometry(np.outer(np.arange(4.0), [1, 2, 3])))
    with pytest.raises(InputError, match="zero area"):
        SurfaceArea([[0, 1, 2]]).bind(Geometry(np.outer(np.arange(3.0), [1, 2, 3])))
    with pytest.raises(InputError, match="out of range"):
        Distance(0, 9).bind(g2)
    model = sp.ShapeModel(g2, sp.Lattice.around(g2, shape=(3, 3)))
    c = model.add(Collinearity([0, 1, 2]), target=0.0)  # a scalar target is broadcast
    assert model.targets[c.name].tolist() == [0.0]
    with pytest.raises(InputError, match="needs 1 values"):
        model.set_targets({c: [0.0, 0.0]})

"""The surface backend: operators against naive formulas, ARAP against libigl, the model's paths."""

from __future__ import annotations

from importlib import metadata

import numpy as np
import pytest

shapeparam_igl = pytest.importorskip(
    "shapeparam_igl", reason="plugin not installed: pip install -e plugins/shapeparam-igl"
)

import igl
import trimesh

import shapeparam as sp
from shapeparam.core.parameter import ShapeParameter
from shapeparam.errors import EmbeddingError, EnergyNotApplicableError, InputError
from shapeparam.registry import build_registry
from shapeparam.testing import DeformerContract, EnergyContract, check_affine_reproduction
from shapeparam_igl import ArapEnergy, BiharmonicEnergy, HarmonicEnergy, SurfaceDeformer
from shapeparam_igl.operators import polyline_operators, triangle_operators


def sphere(subdivisions=2, axes=(1.0, 1.0, 1.0)):
    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    return sp.Geometry(np.asarray(s.vertices) * np.asarray(axes), faces=np.asarray(s.faces))


def flat_grid(n=6, jitter=0.0, seed=0):
    """A triangulated unit square in the plane z = 0 (3D points)."""
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], axis=1)
    if jitter:
        inner = (pts[:, 0] > 0) & (pts[:, 0] < 1) & (pts[:, 1] > 0) & (pts[:, 1] < 1)
        pts[inner, :2] += jitter / n * np.random.default_rng(seed).uniform(-1, 1, (inner.sum(), 2))
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = (
        idx[:-1, :-1].ravel(),
        idx[1:, :-1].ravel(),
        idx[1:, 1:].ravel(),
        idx[:-1, 1:].ravel(),
    )
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return sp.Geometry(pts, faces=faces)


def lofted_wing(n_foil=31, n_span=7, span=3.0):
    """NACA 0012 loops at `n_span` stations, joined by triangle strips (tips open)."""
    foil = sp.airfoil.naca4("0012", n=n_foil)
    m = foil.n_points
    pts, sections = [], {}
    for k, z in enumerate(np.linspace(0, span, n_span)):
        pts.append(np.column_stack([foil.points, np.full(m, z)]))
        sections[f"s{k}"] = np.arange(k * m, (k + 1) * m)
    faces = []
    for k in range(n_span - 1):
        i = np.arange(m)
        a, b = k * m + i, k * m + (i + 1) % m
        c, d = a + m, b + m
        faces += [np.stack([a, b, d], 1), np.stack([a, d, c], 1)]
    return sp.Geometry(np.concatenate(pts), faces=np.concatenate(faces), sections=sections)


# ------------------------------------------------------------------------- discovery
def test_discovered_through_its_entry_point(monkeypatch):
    eps = {ep.name: ep.value for ep in metadata.entry_points(group="shapeparam")}
    assert eps.get("igl") == "shapeparam_igl.plugin"
    monkeypatch.delenv("SHAPEPARAM_DISABLE_PLUGINS", raising=False)
    reg = build_registry()
    entry = reg.get("deformer", "surface")
    assert entry.distribution == "shapeparam-igl" and entry.available
    assert reg.deformer("surface") is SurfaceDeformer
    assert {"harmonic", "biharmonic", "arap"} <= set(reg.available("energy"))
    monkeypatch.setenv("SHAPEPARAM_DISABLE_PLUGINS", "shapeparam-igl")
    assert "surface" not in build_registry().available("deformer")


def test_without_libigl_the_backend_is_listed_unavailable(monkeypatch):
    import sys

    for mod in [m for m in sys.modules if m.startswith("shapeparam_igl.")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, "igl", None)  # import igl -> ImportError
    monkeypatch.delenv("SHAPEPARAM_DISABLE_PLUGINS", raising=False)
    reg = build_registry()
    entry = reg.get("deformer", "surface")
    assert not entry.available
    assert "igl" in str(entry.error)
    assert "lattice" in reg.available("deformer")  # the rest of shapeparam is unaffected
    with pytest.raises(sp.errors.PluginError, match="unavailable"):
        reg.deformer("surface")


# ------------------------------------------------------------------------- the contract kit
class TestSurfaceContract(DeformerContract):
    deformers = ("surface",)


class TestSurfaceEnergies(EnergyContract):
    deformers = ("surface",)
    energies = ("harmonic", "biharmonic", "arap", "least-squares")


# ------------------------------------------------------------------------- operators
def naive_cotangent_stiffness(V, F):
    """S_ij = -½ Σ cot of the angles opposite edge ij, assembled face by face."""
    n = V.shape[0]
    S = np.zeros((n, n))
    for f in F:
        for k in range(3):
            i, j, o = f[k], f[(k + 1) % 3], f[(k + 2) % 3]
            u, v = V[i] - V[o], V[j] - V[o]
            cot = (u @ v) / np.linalg.norm(np.cross(u, v))
            S[i, j] -= 0.5 * cot
            S[j, i] -= 0.5 * cot
            S[i, i] += 0.5 * cot
            S[j, j] += 0.5 * cot
    return S


def test_stiffness_matches_the_naive_cotangent_formula():
    g = sphere(1, axes=(1.0, 0.6, 0.3))
    S, mass = triangle_operators(g.points, g.faces)
    np.testing.assert_allclose(
        S.toarray(), naive_cotangent_stiffness(g.points, g.faces), atol=1e-12
    )
    assert mass.sum() == pytest.approx(float(igl.doublearea(g.points, g.faces).sum()) / 2)


def test_stiffness_integrates_the_gradient_of_linear_fields():
    g = flat_grid(7, jitter=0.3)
    S, mass = triangle_operators(g.points, g.faces)
    u = 0.3 * g.points[:, 0] - 1.1 * g.points[:, 1] + 0.2
    assert u @ S @ u == pytest.approx(0.3**2 + 1.1**2, rel=1e-12)  # ∫|∇u|² over the unit square
    assert np.abs(S @ np.ones(g.n_points)).max() < 1e-12
    assert mass.sum() == pytest.approx(1.0, rel=1e-12)


def test_polyline_operators_are_the_1d_finite_elements():
    foil = sp.airfoil.naca4("0012", n=41)
    _, mass = polyline_operators(foil.points, foil.edges)
    seg = np.linalg.norm(np.diff(foil.points, axis=0, append=foil.points[:1]), axis=1)
    assert mass.sum() == pytest.approx(seg.sum(), rel=1e-14)
    s = np.concatenate([[0.0], np.cumsum(seg[:-1])])  # arc length at each vertex
    u = 2.0 * s  # linear in arc length along the open chain (without the closing segment):
    open_S, _ = polyline_operators(foil.points, foil.edges[:-1])  # ∫|u'|² = 4 × its length
    assert u @ open_S @ u == pytest.approx(4.0 * seg[:-1].sum(), rel=1e-12)


def test_biharmonic_kills_constants_and_interior_linear_fields():
    g = flat_grid(8)
    deformer = SurfaceDeformer(g)
    K = BiharmonicEnergy().part_matrix(deformer)
    const = np.tile([0.2, -0.4, 1.0], g.n_points)
    assert np.abs(K @ const).max() < 1e-10
    S = deformer.stiffness
    lin = 0.7 * g.points[:, 0] + 0.1 * g.points[:, 1]
    interior = np.flatnonzero(
        (g.points[:, 0] > 0.01)
        & (g.points[:, 0] < 0.99)
        & (g.points[:, 1] > 0.01)
        & (g.points[:, 1] < 0.99)
    )
    assert np.abs((S @ lin)[interior]).max() < 1e-12


def test_degenerate_meshes_name_the_culprit():
    g = flat_grid(3)
    pts = np.array(g.points)
    pts[4] = pts[0]  # collapse faces onto vertex 0
    with pytest.raises(InputError, match="face .* degenerate"):
        SurfaceDeformer(sp.Geometry(pts, faces=g.faces))
    extra = sp.Geometry(np.vstack([g.points, [[5.0, 5.0, 5.0]]]), faces=g.faces)
    with pytest.raises(InputError, match="vertex 9 belongs to no face"):
        SurfaceDeformer(extra)


# ------------------------------------------------------------------------- embedding
def test_points_on_the_surface_get_barycentric_rows_and_affine_maps_are_kept():
    g = sphere(2, axes=(1.0, 0.5, 0.3))
    deformer = SurfaceDeformer(g)
    rng = np.random.default_rng(0)
    f = rng.integers(0, len(g.faces), 50)
    w = rng.dirichlet(np.ones(3), 50)
    pts = np.einsum("kb,kbd->kd", w, g.points[g.faces[f]])
    W = deformer.basis(pts)
    np.testing.assert_allclose(W @ g.points, pts, atol=1e-12)
    np.testing.assert_allclose(np.asarray(W.sum(axis=1)).ravel(), 1.0, atol=1e-12)
    check_affine_reproduction(deformer, pts, rng)
    foil = sp.airfoil.naca4("0012", n=41)
    mid = 0.5 * (foil.points[:-1] + foil.points[1:])
    np.testing.assert_allclose(SurfaceDeformer(foil).basis(mid) @ foil.points, mid, atol=1e-14)


def test_points_off_the_surface_are_refused_by_name():
    g = sphere(1)
    with pytest.raises(EmbeddingError, match=r"point 1 .* from the surface"):
        SurfaceDeformer(g).embed(np.array([g.points[0], [0.0, 0.0, 0.0]]))


def test_surface_energies_do_not_apply_to_a_lattice():
    lattice = sp.Lattice.around(sp.airfoil.naca4("0012", n=41), shape=4)
    for energy in (HarmonicEnergy(), BiharmonicEnergy(), ArapEnergy()):
        with pytest.raises(EnergyNotApplicableError, match="surface"):
            energy.matrix(lattice)


# ------------------------------------------------------------------------- ARAP
def test_arap_charges_nothing_for_a_large_rigid_motion():
    g = sphere(2, axes=(1.0, 0.5, 0.3))
    deformer = SurfaceDeformer(g)
    th = 1.2
    R = np.array([[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]])
    D = g.points @ R.T + [0.3, -2.0, 1.0] - g.points
    arap = ArapEnergy()
    assert arap.value(deformer, D) < 1e-20
    assert HarmonicEnergy().value(deformer, D) > 1e-2  # the harmonic energy does charge it
    bend = g.points.copy()
    bend[:, 1] += 0.3 * g.points[:, 0] ** 2
    assert arap.value(deformer, bend - g.points) > 1e-3


def test_arap_solution_matches_libigl_arap_solve():
    g = sphere(2)  # near-equilateral triangles: no negative cotangent weights to clamp
    V, F = np.array(g.points), np.array(g.faces)
    left, right = np.flatnonzero(V[:, 0] < -0.8), np.flatnonzero(V[:, 0] > 0.8)
    th = 0.5
    R = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]])
    target = (V[right] - [0.9, 0, 0]) @ R.T + [0.9, 0.3, 0]
    model = sp.ShapeModel(
        g, deformer="surface", energy="arap", tol=1e-9, max_iter=300, solver="sparse"
    )
    model.add(sp.FixedRegion(left), name="left")
    model.add(sp.FixedRegion(right), name="right")
    res = model.solve({"right": target.reshape(-1)})
    assert res.max_residual < 1e-12
    data = igl.ARAPData()
    data.energy = igl.ARAP_ENERGY_TYPE_SPOKES
    data.max_iter = 3000
    b = np.concatenate([left, right]).astype(np.int32)
    igl.arap_precomputation(V, F, 3, b, data)
    ref = igl.arap_solve(np.vstack([V[left], target]), data, V.copy())
    moved = np.abs(res.points - V).max()
    assert np.abs(res.points - ref).max() < 1e-3 * moved


# ------------------------------------------------------------------------- through the model
class HalfSquaredDistance(ShapeParameter):
    """A nonlinear parameter written for this test: ½|v_i − v_j|²."""

    kind = "half-squared-distance"

    def __init__(self, i, j):
        super().__init__(np.array([i, j]))

    size = 1

    def value(self, P):
        return np.array([0.5 * np.sum((P[0] - P[1]) ** 2)])

    def jacobian(self, P):
        g = P[0] - P[1]
        return np.concatenate([g, -g])[None, :]


@pytest.mark.parametrize("energy", ["biharmonic", "harmonic"])
def test_pilot_points_thickness_and_a_nonlinear_parameter_on_the_airfoil(energy):
    foil = sp.airfoil.naca4("0012", n=81)
    model = sp.ShapeModel(foil, deformer="surface", energy=energy)
    i_up, i_lo = sp.airfoil.station(foil, 0.3)
    model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    model.add(sp.PilotPoint(0), name="te")
    model.add(sp.RelativePosition(i_up, i_lo, components="y"), name="t30")
    res = model.solve({"t30": 0.16})
    assert res.max_residual < 1e-12
    j_up, j_lo = sp.airfoil.station(foil, 0.6)
    d0 = float(np.sum((foil.points[j_up] - foil.points[j_lo]) ** 2) / 2)
    model.add(HalfSquaredDistance(j_up, j_lo), name="d60")
    res = model.solve({"d60": 1.2 * d0})
    assert res.values["d60"][0] == pytest.approx(1.2 * d0, rel=1e-10)
    assert res.values["t30"][0] == pytest.approx(0.16, abs=1e-12)


def test_section_groups_move_rigidly_on_a_wing():
    wing = lofted_wing()
    model = sp.ShapeModel(wing, deformer="surface", energy="biharmonic")
    root = wing.sections["s0"][::3]
    tip = wing.sections["s6"][::3]
    model.add(sp.FixedRegion(root), name="root")
    model.add(sp.FixedRegion(tip), name="tip")
    th = np.radians(5.0)  # twist about the quarter chord, and a dihedral lift
    R = np.array([[np.cos(th), np.sin(th), 0], [-np.sin(th), np.cos(th), 0], [0, 0, 1]])
    qc = np.array([0.25, 0.0, wing.points[tip, 2][0]])
    target = (wing.points[tip] - qc) @ R.T + qc + [0.0, 0.3, 0.0]
    res = model.solve({"tip": target.reshape(-1)})
    assert res.max_residual < 1e-12
    np.testing.assert_allclose(res.points[tip], target, atol=1e-12)
    np.testing.assert_allclose(res.points[root], wing.points[root], atol=1e-12)


def test_large_surfaces_use_the_sparse_factorization_once(monkeypatch):
    from shapeparam.core import model as model_module
    from shapeparam.core.schur import SchurKKT
    from shapeparam.core.solver import DENSE_LIMIT, SparseKKT

    g = sphere(4)  # 2562 vertices: 7686 unknowns
    assert 3 * g.n_points > DENSE_LIMIT
    made = []
    real = model_module.factorize

    def counting(K, J, **kw):
        fac = real(K, J, **kw)
        made.append(fac)
        return fac

    monkeypatch.setattr(model_module, "factorize", counting)
    model = sp.ShapeModel(g, deformer="surface", energy="biharmonic")
    rng = np.random.default_rng(0)
    for v in rng.choice(g.n_points, 6, replace=False):
        model.add(sp.PilotPoint(int(v)))
    top = model.add(sp.PilotPoint(int(np.argmax(g.points[:, 2])), components="z"), name="top")
    for z in (1.1, 1.2, 0.9):
        res = model.solve({top: z})
        assert res.values["top"][0] == pytest.approx(z, abs=1e-10)
    # one sparse factorization for the three solves (the saddle-point LU or the Schur method)
    assert len(made) == 1 and isinstance(made[0], (SparseKKT, SchurKKT))


def test_registers_its_own_benchmark_configurations():
    from shapeparam.benchmark import configs_for

    reg = sp.get_registry()
    assert {e.name: e.distribution for e in reg.benchmarks() if e.name.startswith("surface")} == {
        "surface-arap": "shapeparam-igl",
        "surface-biharmonic": "shapeparam-igl",
    }
    labels = [c.label for c in configs_for(reg, ["surface"])]
    assert labels == ["surface-arap", "surface-biharmonic"]
    arap = configs_for(reg, ["surface-arap"])[0]
    assert arap.problems == ("airfoil", "wing") and arap.model_options["max_iter"] == 2000

"""Curvilinear lattices: inversion to 1e-12 of the block, every failure named, the peer's map."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline

import shapeparam as sp
from shapeparam.errors import InputError, PointsNotEmbeddedError
from shapeparam.lattice.curvilinear import CurvilinearLattice, box_grid
from shapeparam.lattice.energies import ElasticEnergy, LaplacianEnergy
from shapeparam.lattice.lattice import Lattice


def wing_block(shape=(10, 4, 2), sweep=0.5, taper=0.5, twist=0.15, dihedral=0.05):
    """A swept, tapered, twisted block with dihedral (what pyGeo's genFFD scripts make)."""
    i, j, k = np.meshgrid(*[np.linspace(0, 1, n) for n in shape], indexing="ij")
    span = 8.0 * i
    chord = 1.0 - taper * i
    x = chord * (1.2 * j - 0.1)
    z = (k - 0.5) * 0.3 * chord
    a = twist * i
    xr, zr = x * np.cos(a) + z * np.sin(a), -x * np.sin(a) + z * np.cos(a)
    return np.stack([xr + span * np.tan(sweep), span, zr + dihedral * span], axis=-1)


def random_block(rng, shape):
    d = len(shape)
    grid = box_grid(np.zeros(d), rng.uniform(1, 3, d), shape)
    h = min(1.0 / (n - 1) for n in shape)
    grid += rng.uniform(-0.15, 0.15, grid.shape) * h  # perturbed, not folded
    shear = np.eye(d) + rng.uniform(-0.4, 0.4, (d, d))
    return grid @ shear.T + rng.normal(size=d) * 5


def scipy_map(grid, u, degrees):
    """Independent tensor-product B-spline evaluation (scipy) with pyGeo's clamped knots."""
    d = grid.shape[-1]
    mats = []
    for a, p in enumerate(degrees):
        n = grid.shape[a]
        knots = np.concatenate([np.zeros(p), np.linspace(0, 1, n - p + 1), np.ones(p)])
        M = BSpline.design_matrix(np.minimum(u[:, a], 1 - 1e-15), knots, p).toarray()
        mats.append(M)
    if d == 2:
        return np.einsum("mi,mj,ijc->mc", mats[0], mats[1], grid)
    return np.einsum("mi,mj,mk,ijkc->mc", mats[0], mats[1], mats[2], grid)


@given(seed=st.integers(0, 10_000), dim=st.sampled_from([2, 3]), deg=st.integers(1, 3))
@settings(max_examples=25, deadline=None)
def test_embedding_inverts_the_map_to_1e12_of_the_block(seed, dim, deg):
    rng = np.random.default_rng(seed)
    shape = tuple(rng.integers(2, 6, dim))
    lat = CurvilinearLattice(random_block(rng, shape), degree=[min(deg, n - 1) for n in shape])
    u = rng.uniform(0, 1, (200, dim))
    u[:4] = np.clip(np.round(u[:4]), 0, 1)  # corners and faces
    X = lat.evaluate(u)
    back = lat.to_local(X)
    assert np.abs(lat.evaluate(back) - X).max() <= 1e-12 * lat.size
    assert np.allclose(back, u, atol=1e-8)


def test_the_map_is_the_peer_spline_volume_of_the_file_points():
    grid = wing_block()
    lat = CurvilinearLattice(grid)
    u = np.random.default_rng(1).uniform(0, 1, (300, 3))
    assert np.allclose(lat.evaluate(u), scipy_map(grid, u, lat.degrees), atol=1e-12)
    # moving one control layer moves embedded points by the spline of the moved grid
    D = np.zeros((*lat.shape, 3))
    D[2, :, :, 2] = 0.1
    moved = scipy_map(grid + D, u, lat.degrees)
    emb = lat.embed(lat.evaluate(u))
    assert np.allclose(emb.apply(D.reshape(-1, 3)), moved, atol=1e-12 * lat.size)
    assert lat.control_grid.tobytes() == grid.tobytes()  # kept exactly


def test_a_greville_box_is_the_existing_clamped_lattice():
    rng = np.random.default_rng(2)
    box = Lattice((0.5, -1, 2), (2, 1, 3), (6, 3, 4))
    cl = CurvilinearLattice(box.control_grid)
    pts = box.origin + rng.uniform(0, 1, (500, 3)) * box.lengths
    assert abs(cl.basis(pts) - box.basis(pts)).max() < 1e-12


def test_blender_kinds_on_a_box_are_the_blender_lattice():
    rng = np.random.default_rng(3)
    box = Lattice((0, 0), (2, 1), (5, 4), convention="blender")
    cl = CurvilinearLattice(box.control_grid, basis="blender-bspline")
    pts = rng.uniform(-0.3, 1.3, (300, 2)) * [2, 1]  # some outside: extrapolated
    assert abs(cl.basis(pts) - box.basis(pts)).max() < 1e-12
    mixed = CurvilinearLattice(box.control_grid, basis=["blender-linear", "blender-cardinal"])
    W = mixed.basis(pts)
    assert np.allclose(W.sum(axis=1), 1.0)


def test_affine_maps_of_the_controls_move_points_by_the_same_map():
    rng = np.random.default_rng(4)
    lat = CurvilinearLattice(wing_block(), degree=[3, 2, 1])
    pts = lat.evaluate(rng.uniform(0, 1, (400, 3)))
    A = np.eye(3) + 0.1 * rng.normal(size=(3, 3))
    b = rng.normal(size=3)
    D = lat.control_points @ (A - np.eye(3)).T + b
    assert lat.reproduces_affine
    assert np.allclose(lat.embed(pts).apply(D), pts @ A.T + b, atol=1e-10)


def test_every_point_that_cannot_be_embedded_is_named_with_its_distance():
    lat = CurvilinearLattice(wing_block())
    inside = lat.evaluate(np.random.default_rng(5).uniform(0, 1, (50, 3)))
    top = lat.evaluate([[0.5, 0.5, 1.0]])[0]
    normal = np.cross(*(lat.evaluate([[0.51, 0.5, 1], [0.5, 0.51, 1]]) - top))
    normal /= np.linalg.norm(normal)
    far = [top + 0.2 * normal * np.sign(normal[2]), [100.0, 0.0, 0.0]]
    pts = np.vstack([inside[:7], far[0], inside[7:], far[1]])
    with pytest.raises(PointsNotEmbeddedError, match=r"2 of 52 points.*points 7 \(outside") as e:
        lat.embed(pts)
    assert e.value.indices.tolist() == [7, 51]
    assert 0.2 - 1e-9 <= e.value.distances[0] <= 0.21  # from the nearest block point found
    assert e.value.distances[1] > 90 and not e.value.folded.any()
    lenient = CurvilinearLattice(wing_block(), outside="ignore")
    emb = lenient.embed(pts)
    moved = emb.apply(np.full((lenient.n_control, 3), 0.3))
    assert np.allclose(moved[[7, 51]], pts[[7, 51]])  # unmoved
    assert np.allclose(np.delete(moved - pts, [7, 51], axis=0), 0.3)


def test_degenerate_and_folded_rest_lattices_are_refused():
    grid = box_grid((0, 0, 0), (1, 1, 1), (3, 3, 3))
    flat = grid.copy()
    flat[1, :, :, 0] = flat[0, :, :, 0]  # layer 1 on layer 0: zero-volume cells
    with pytest.raises(InputError, match=r"cell \(0, 0, 0\).*zero volume"):
        CurvilinearLattice(flat)
    folded = grid.copy()
    folded[1, 1, 1] = [1.4, 0.5, 0.5]  # pushed through its neighbour: inverted cells
    with pytest.raises(InputError, match="inverted"):
        CurvilinearLattice(folded)
    with pytest.raises(InputError, match=r"\(n0, n1, 2\) or \(n0, n1, n2, 3\)"):
        CurvilinearLattice(np.zeros((3, 3, 3)))
    nan = grid.copy()
    nan[2, 1, 0, 1] = np.nan
    with pytest.raises(InputError, match=r"control \(2, 1, 0\)"):
        CurvilinearLattice(nan)


def test_energies_live_on_the_curvilinear_rest_lattice():
    lat = CurvilinearLattice(wing_block((5, 3, 2)))
    K = ElasticEnergy(1.0, 0.3).matrix(lat)
    P = lat.control_points
    rot = np.cross(np.array([0.1, -0.2, 0.3]), P - P.mean(axis=0))  # infinitesimal rotation
    trans = np.tile([0.3, -0.1, 0.2], (lat.n_control, 1))
    stretch = P * [0.01, 0, 0]
    for D in (rot, trans):
        assert abs(D.ravel() @ K @ D.ravel()) < 1e-12 * np.abs(K).max()
    assert stretch.ravel() @ K @ stretch.ravel() > 0
    L = LaplacianEnergy().matrix(lat)
    assert abs(trans.ravel() @ L @ trans.ravel()) < 1e-12


def test_a_model_on_a_swept_lattice_meets_its_targets_with_exact_sensitivities():
    lat = CurvilinearLattice(wing_block((6, 4, 2)))
    rng = np.random.default_rng(6)
    pts = lat.evaluate(rng.uniform(0.05, 0.95, (120, 3)))
    geom = sp.Geometry(pts)
    model = sp.ShapeModel(geom, deformer=lat, energy="elastic")
    a = model.add(sp.PilotPoint(3), name="a")
    model.add(sp.PilotPoint(10), name="b")
    target = pts[3] + [0.0, 0.0, 0.05]
    result = model.solve({a: target})
    assert np.abs(result.points[3] - target).max() < 1e-10
    assert np.abs(result.points[10] - pts[10]).max() < 1e-10
    S = model.sensitivities()
    h = 1e-6
    bumped = model.solve({a: target + [0, 0, h]}).points
    assert np.allclose((bumped - result.points).ravel() / h, S[:, 2], atol=1e-6)


def test_the_compiled_and_numpy_newton_agree():
    from shapeparam.lattice import _newton_jit
    from shapeparam.lattice.inversion import invert

    if not _newton_jit.available():
        pytest.skip("numba is not installed: only the numpy Newton runs")
    rng = np.random.default_rng(11)
    for shape, deg in (((6, 4, 3), [3, 2, 1]), ((5, 4), [2, 3]), ((4, 3, 3), None)):
        basis = "bernstein" if deg is None else "bspline"
        lat = CurvilinearLattice(random_block(rng, shape), basis=basis, degree=deg)
        x = lat.evaluate(rng.uniform(0, 1, (300, len(shape))))
        x[:5] = lat.control_points.max(axis=0) + lat.size * rng.uniform(0.1, 1, (5, len(shape)))
        tree, samples, at = lat._sampled()
        args = (x - lat._center, lat._rest_axes, lat._rel_points, tree, samples)
        kw = {"tol": lat.tolerance, "orientation": lat._orientation, "sample_jacobians": at}
        fast, slow = invert(*args, compiled=True, **kw), invert(*args, compiled=False, **kw)
        assert np.array_equal(fast.embedded, slow.embedded) and not fast.embedded[:5].any()
        ok = fast.embedded
        assert np.allclose(fast.u[ok], slow.u[ok], atol=1e-9)
        assert fast.distance[ok].max() <= lat.tolerance


def test_a_curvilinear_model_round_trips_through_a_case_file(tmp_path):
    from shapeparam.case import load_case

    foil = sp.airfoil.naca4("0012", n=41)
    grid = box_grid((-0.2, -0.3), (1.4, 0.6), (5, 4))
    grid[..., 0] += 0.1 * grid[..., 1]  # sheared: not a box
    lat = CurvilinearLattice(grid, degree=[2, 3])
    model = sp.ShapeModel(foil, deformer=lat, energy="elastic")
    le = model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    path = model.save(tmp_path / "case.toml")
    again = load_case(path).model
    assert again.deformer.control_grid.tobytes() == lat.control_grid.tobytes()
    assert again.deformer.degrees == (2, 3)
    target = foil.points[foil.nearest((0, 0))] + [0.0, 0.01]
    assert np.array_equal(model.solve({le: target}).points, again.solve({"le": target}).points)

"""The RBF backend: interpolation against scipy, affine reproduction, energies, discovery."""

from __future__ import annotations

from importlib import metadata
from typing import ClassVar

import numpy as np
import pytest
import scipy.sparse as sps
from hypothesis import given
from hypothesis import strategies as st

shapeparam_rbf = pytest.importorskip(
    "shapeparam_rbf", reason="plugin not installed: pip install -e plugins/shapeparam-rbf"
)

import shapeparam as sp
from shapeparam.errors import EnergyNotApplicableError, InputError
from shapeparam.registry import build_registry
from shapeparam.testing import DeformerContract, EnergyContract
from shapeparam_rbf import KERNELS, NAME_TO_MIN_DEGREE, RBFDeformer
from shapeparam_rbf.energies import BendingEnergy, CentreLaplacianEnergy

# our kernel -> scipy RBFInterpolator kernel (our length scale is 1/epsilon)
SCIPY_NAME = {
    "thin-plate": "thin_plate_spline",
    "biharmonic": "linear",
    "multiquadric": "multiquadric",
    "gaussian": "gaussian",
}


# ------------------------------------------------------------------------- discovery
def test_discovered_through_its_entry_point(monkeypatch):
    eps = {ep.name: ep.value for ep in metadata.entry_points(group="shapeparam")}
    assert eps.get("rbf") == "shapeparam_rbf.plugin"
    monkeypatch.delenv("SHAPEPARAM_DISABLE_PLUGINS", raising=False)
    reg = build_registry()
    entry = reg.get("deformer", "rbf")
    assert entry.distribution == "shapeparam-rbf" and entry.available
    assert reg.deformer("rbf") is RBFDeformer
    assert {"rbf-bending", "rbf-laplacian"} <= set(reg.available("energy"))
    monkeypatch.setenv("SHAPEPARAM_DISABLE_PLUGINS", "rbf")
    assert "rbf" not in build_registry().available("deformer")


# ------------------------------------------------------------------------- the contract kit
class TestRBFContract(DeformerContract):
    deformers = ("rbf",)


class TestRBFSurfaceCentresContract(DeformerContract):
    deformers = ("rbf",)
    options: ClassVar = {"rbf": {"centres": "surface", "n_centres": 20, "kernel": "wendland-c2"}}


class TestRBFEnergies(EnergyContract):
    deformers = ("rbf",)
    energies = ("rbf-bending", "rbf-laplacian")


# ------------------------------------------------------------------------- kernels table
def test_min_degrees_agree_with_scipy():
    from scipy.interpolate._rbfinterp import _NAME_TO_MIN_DEGREE as scipy_min

    for ours, theirs in SCIPY_NAME.items():
        assert NAME_TO_MIN_DEGREE[ours] == scipy_min.get(theirs, -1)


@pytest.mark.parametrize("kernel", sorted(SCIPY_NAME))
@pytest.mark.parametrize("dim", [2, 3])
def test_interpolant_matches_scipy_rbfinterpolator(kernel, dim):
    from scipy.interpolate import RBFInterpolator

    rng = np.random.default_rng(dim)
    centres = rng.uniform(-1, 1, size=(25, dim))
    values = rng.normal(size=(25, dim))
    x = rng.uniform(-1.2, 1.2, size=(40, dim))
    rbf = RBFDeformer(centres, kernel, length_scale=0.7)
    eps = 1.0 if not KERNELS[kernel].scaled else 1.0 / 0.7
    ref = RBFInterpolator(centres, values, kernel=SCIPY_NAME[kernel], epsilon=eps, degree=1)(x)
    np.testing.assert_allclose(rbf.deform(x, values) - x, ref, atol=1e-9)


@pytest.mark.parametrize("kernel", sorted(KERNELS))
def test_centre_values_are_interpolated(kernel):
    rng = np.random.default_rng(3)
    centres = rng.uniform(0, 1, size=(15, 2))
    rbf = RBFDeformer(centres, kernel)
    D = rng.normal(size=centres.shape)
    np.testing.assert_allclose(rbf.deform(centres, D), centres + D, atol=1e-8)


def test_wendland_is_compact_and_its_sparse_path_equals_a_dense_solve():
    rng = np.random.default_rng(4)
    centres = rng.uniform(0, 1, size=(60, 2))
    x = rng.uniform(0, 1, size=(300, 2))
    rho = 0.3
    rbf = RBFDeformer(centres, "wendland-c2", length_scale=rho)
    emb = rbf.embed(x)
    phi = emb._phi
    assert sps.issparse(phi) and phi.nnz < 0.5 * phi.shape[0] * phi.shape[1]

    # independent dense reference: naive assembly and numpy solve
    def w(r):
        q = r / rho
        return np.where(q < 1, (1 - q) ** 4 * (4 * q + 1), 0.0)

    r_cc = np.linalg.norm(centres[:, None] - centres[None], axis=2)
    r_xc = np.linalg.norm(x[:, None] - centres[None], axis=2)
    P = np.hstack([np.ones((60, 1)), centres])
    M = np.block([[w(r_cc), P], [P.T, np.zeros((3, 3))]])
    D = rng.normal(size=(60, 2))
    coef = np.linalg.solve(M, np.vstack([D, np.zeros((3, 2))]))
    ref = w(r_xc) @ coef[:60] + np.hstack([np.ones((300, 1)), x]) @ coef[60:]
    np.testing.assert_allclose(emb.displacement(D), ref, atol=1e-10)


# ------------------------------------------------------------------------- affine reproduction
@given(
    kernel=st.sampled_from(sorted(KERNELS)),
    seed=st.integers(0, 10_000),
    dim=st.sampled_from([2, 3]),
)
def test_affine_motions_are_reproduced(kernel, seed, dim):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-1, 1, size=(4 * dim + 6, dim))
    x = rng.uniform(-2, 2, size=(30, dim))  # also outside the hull of the centres
    A = np.eye(dim) + 0.3 * rng.normal(size=(dim, dim))
    t = rng.normal(size=dim)
    rbf = RBFDeformer(centres, kernel)
    D = centres @ (A - np.eye(dim)).T + t
    np.testing.assert_allclose(rbf.deform(x, D), x @ A.T + t, atol=1e-8)


def test_without_the_affine_part_affine_motions_are_not_reproduced():
    rng = np.random.default_rng(5)
    centres = rng.uniform(0, 1, size=(12, 2))
    rbf = RBFDeformer(centres, "gaussian", degree=-1)
    assert not rbf.reproduces_affine
    x = np.array([[3.0, 3.0]])  # far from every centre: a Gaussian interpolant decays to 0
    assert np.abs(rbf.deform(x, np.ones((12, 2))) - x).max() < 1e-3


# ------------------------------------------------------------------------- energies
def test_thin_plate_energy_is_the_bending_energy_of_the_interpolant():
    """Dᵀ K D = ∫_R² s_xx² + 2 s_xy² + s_yy² (Duchon), by Gauss quadrature on graded panels."""
    rng = np.random.default_rng(1)
    c = rng.uniform(0, 1, size=(7, 2))
    rbf = RBFDeformer(c, "thin-plate")
    F = rng.normal(size=7)
    K = BendingEnergy().part_matrix(rbf).toarray()[::2, ::2]  # x components only
    lam = rbf.interpolation.coefficients(F[:, None])[:7, 0]

    def integrand(x, y):
        sxx = np.zeros_like(x)
        sxy = np.zeros_like(x)
        syy = np.zeros_like(x)
        for (cx, cy), a in zip(c, lam):
            dx, dy = x - cx, y - cy
            r2 = dx * dx + dy * dy
            sxx += a * (np.log(r2) + 1 + 2 * dx * dx / r2)
            syy += a * (np.log(r2) + 1 + 2 * dy * dy / r2)
            sxy += a * 2 * dx * dy / r2
        return sxx**2 + 2 * sxy**2 + syy**2

    inner = np.linspace(-0.5, 1.5, 101)
    out, h = [1.5], 0.02
    while out[-1] < 2000:
        h *= 1.15
        out.append(out[-1] + h)
    right = np.array(out)
    breaks = np.unique(np.concatenate([(1.0 - right)[::-1], inner, right]))
    g, w = np.polynomial.legendre.leggauss(6)
    a, b = breaks[:-1], breaks[1:]
    xs = ((b - a)[:, None] * (g + 1) / 2 + a[:, None]).ravel()
    ws = ((b - a)[:, None] * w / 2).ravel()
    total = 0.0
    for i in range(0, xs.size, 200):
        X, Y = np.meshgrid(xs[i : i + 200], xs, indexing="ij")
        total += float((integrand(X, Y) * np.outer(ws[i : i + 200], ws)).sum())
    assert total == pytest.approx(F @ K @ F, rel=1e-3)


@pytest.mark.parametrize("kernel", sorted(KERNELS))
def test_bending_energy_vanishes_on_affine_motions_only(kernel):
    geometry = sp.airfoil.naca4("0012", n=41)
    rbf = RBFDeformer.around(geometry, grid_shape=(5, 4), kernel=kernel)
    K = BendingEnergy().part_matrix(rbf).toarray()
    A = np.array([[0.1, 0.3], [-0.2, 0.05]])
    D = (rbf.control_points @ A.T + [0.4, -0.1]).reshape(-1)
    assert abs(D @ K @ D) <= 1e-9 * np.abs(K).max()
    rng = np.random.default_rng(0)
    R = rng.normal(size=D.size)
    assert R @ K @ R > 1e-6 * np.abs(K).max()


def test_grid_laplacian_uses_the_lattice_stencil_and_kills_translations():
    from shapeparam.lattice.energies import LaplacianEnergy

    geometry = sp.airfoil.naca4("0012", n=41)
    rbf = RBFDeformer.around(geometry, grid_shape=(6, 4))
    lattice = sp.Lattice.around(geometry, shape=(6, 4))
    K = CentreLaplacianEnergy().part_matrix(rbf)
    assert abs(K - LaplacianEnergy().part_matrix(lattice)).max() < 1e-14
    scattered = RBFDeformer.on_surface(geometry, n_centres=15)
    Ks = CentreLaplacianEnergy(neighbours=4).part_matrix(scattered)
    shift = np.tile([0.3, -0.7], 15)
    assert abs(shift @ (Ks @ shift)) < 1e-12


def test_rbf_energies_do_not_apply_to_a_lattice():
    lattice = sp.Lattice.around(sp.airfoil.naca4("0012", n=41), shape=4)
    for energy in (BendingEnergy(), CentreLaplacianEnergy()):
        with pytest.raises(EnergyNotApplicableError, match="RBF"):
            energy.matrix(lattice)


# ------------------------------------------------------------------------- through the model
@pytest.mark.parametrize("energy", ["least-squares", "rbf-bending", "rbf-laplacian"])
def test_pilot_points_and_thickness_through_the_model(energy):
    foil = sp.airfoil.naca4("0012", n=101)
    model = sp.ShapeModel(
        foil, deformer="rbf", energy=energy, deformer_options={"grid_shape": (8, 4)}
    )
    i_up, i_lo = sp.airfoil.station(foil, 0.3)
    model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    model.add(sp.PilotPoint(0), name="te")
    model.add(sp.RelativePosition(i_up, i_lo, components="y"), name="t30")
    res = model.solve({"t30": 0.15})
    assert res.max_residual < 1e-12
    assert res.points[i_up, 1] - res.points[i_lo, 1] == pytest.approx(0.15, abs=1e-12)
    model.rebase()
    assert isinstance(model.deformer, RBFDeformer) and model.deformer.grid_shape == (8, 4)


def test_bad_input_names_the_argument():
    pts = np.random.default_rng(0).uniform(size=(10, 2))
    with pytest.raises(InputError, match="unknown RBF `kernel`"):
        RBFDeformer(pts, "cubic-spline")
    with pytest.raises(InputError, match="`degree` >= 1"):
        RBFDeformer(pts, "thin-plate", degree=0)
    with pytest.raises(InputError, match="coincide"):
        RBFDeformer(np.vstack([pts, pts[:1]]))
    with pytest.raises(InputError, match="span only 1 of 2"):
        RBFDeformer(np.stack([np.linspace(0, 1, 6), np.zeros(6)], axis=1))
    with pytest.raises(InputError, match="`length_scale`"):
        RBFDeformer(pts, "gaussian", length_scale=-1.0)
    with pytest.raises(InputError, match="`centres`"):
        RBFDeformer.for_geometry(sp.Geometry(pts), centres="random")


def test_registers_its_own_benchmark_configuration():
    from shapeparam.benchmark import configs_for

    reg = sp.get_registry()
    entry = reg.get("benchmark", "rbf-bending")
    assert entry.distribution == "shapeparam-rbf"
    (cfg,) = configs_for(reg, ["rbf"])
    assert (cfg.deformer, cfg.energy) == ("rbf", "rbf-bending")
    assert cfg.options["airfoil"]["grid_shape"] == (18, 10)

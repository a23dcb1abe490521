"""Lattice energies: Laplacian (Eq. 9–10) and elastic (Eq. 11–13).

Convention checked here (paper Eq. 6): ``E(D) = Dᵀ K D`` with ``K`` the finite-element stiffness,
i.e. ``E = ∫ σ:ε dV = ∫ λ (tr ε)² + 2μ ε:ε dV`` — twice the physical strain energy.  A uniaxial
strain ``ε`` in x therefore costs ``(λ + 2μ) ε² V`` and a simple shear ``γ`` costs ``μ γ² V``.
"""

from __future__ import annotations

import inspect
import itertools
import math
from dataclasses import dataclass

import numpy as np
import pytest
import scipy.sparse as sps
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shapeparam.core.energy import Energy
from shapeparam.errors import EnergyNotApplicableError, InputError
from shapeparam.lattice.energies import (
    DEFAULT_STENCIL,
    LATTICE_ENERGIES,
    STENCILS,
    ElasticEnergy,
    LaplacianEnergy,
    elastic_stiffness,
    lame_parameters,
    lattice_laplacian,
)

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ------------------------------------------------------------------------------------ stand-ins
@dataclass
class StandInLattice:
    """The attributes the energies read from a lattice deformer, nothing else."""

    control_grid: np.ndarray
    name: str = "stand-in"

    @property
    def dim(self) -> int:
        return self.control_grid.shape[-1]

    @property
    def shape(self) -> tuple[int, ...]:
        return self.control_grid.shape[:-1]

    @property
    def n_control(self) -> int:
        return math.prod(self.shape)

    @property
    def n_dof(self) -> int:
        return self.n_control * self.dim

    @property
    def parts(self):
        return (self,)


@dataclass
class NotALattice:
    """A deformer-like object without lattice structure (an RBF, say)."""

    dim: int = 2
    n_control: int = 6
    name: str = "rbf-like"

    @property
    def parts(self):
        return (self,)


def greville(n: int, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """Greville abscissae of clamped uniform knots, degree min(3, n - 1): non-uniform at ends."""
    p = min(3, n - 1)
    inner = np.linspace(0.0, 1.0, n - p + 1)[1:-1]
    knots = np.concatenate([np.zeros(p + 1), inner, np.ones(p + 1)])
    g = np.array([knots[i + 1 : i + p + 1].mean() for i in range(n)])
    return lo + (hi - lo) * g


def tensor_grid(axes: list[np.ndarray]) -> np.ndarray:
    """Rest grid ``(*shape, d)`` of an axis-aligned lattice with the given per-axis coordinates."""
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


def greville_lattice(shape: tuple[int, ...]) -> StandInLattice:
    return StandInLattice(tensor_grid([greville(n, 0.0, 1.0 + k) for k, n in enumerate(shape)]))


def rotation(dim: int, rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(dim, dim)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


@st.composite
def axis_coords(draw, n: int) -> np.ndarray:
    steps = draw(st.lists(st.floats(0.2, 3.0), min_size=n - 1, max_size=n - 1))
    start = draw(st.floats(-2.0, 2.0))
    return start + np.concatenate([[0.0], np.cumsum(steps)])


@st.composite
def random_grids(draw, dim: int, max_n: int, rotate: bool = True) -> np.ndarray:
    """Non-uniform axis-aligned grids, optionally rigidly rotated."""
    shape = [draw(st.integers(2, max_n)) for _ in range(dim)]
    grid = tensor_grid([draw(axis_coords(n)) for n in shape])
    if rotate and draw(st.booleans()):
        R = rotation(dim, np.random.default_rng(draw(st.integers(0, 2**32 - 1))))
        grid = grid @ R.T
    return grid


def rigid_motion(grid: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random translation plus infinitesimal rotation ``t + W x`` (W skew), flat control-major."""
    d = grid.shape[-1]
    A = rng.normal(size=(d, d))
    W = A - A.T
    t = rng.normal(size=d)
    return (t + grid.reshape(-1, d) @ W.T).reshape(-1)


def smallest_eig(K: sps.sparray) -> float:
    return float(np.linalg.eigvalsh(K.toarray())[0])


def frob(K: sps.sparray) -> float:
    return float(sps.linalg.norm(K))


# -------------------------------------------------------------------------- Laplacian reference
def naive_laplacian(shape: tuple[int, ...], face_only: bool) -> np.ndarray:
    """Dense L written from Eq. 10 with plain loops: -1 on the diagonal, 1/|N(i)| on neighbours."""
    n = math.prod(shape)
    L = np.zeros((n, n))
    for idx in itertools.product(*[range(s) for s in shape]):
        nbrs = []
        for off in itertools.product((-1, 0, 1), repeat=len(shape)):
            if off == (0,) * len(shape):
                continue
            if face_only and sum(abs(o) for o in off) != 1:
                continue
            j = tuple(a + o for a, o in zip(idx, off))
            if all(0 <= a < s for a, s in zip(j, shape)):
                nbrs.append(j)
        i = np.ravel_multi_index(idx, shape)
        L[i, i] = -1.0
        for j in nbrs:
            L[i, np.ravel_multi_index(j, shape)] = 1.0 / len(nbrs)
    return L


STENCIL_CASES = [(2, "5", True), (2, "9", False), (3, "7", True), (3, "27", False)]


@pytest.mark.parametrize("dim,stencil,face_only", STENCIL_CASES)
@SETTINGS
@given(data=st.data())
def test_laplacian_matches_loop_reference(dim, stencil, face_only, data):
    shape = tuple(data.draw(st.integers(2, 5 if dim == 2 else 4)) for _ in range(dim))
    L = lattice_laplacian(shape, stencil)
    assert isinstance(L, sps.csr_array)
    np.testing.assert_allclose(L.toarray(), naive_laplacian(shape, face_only), atol=1e-15)


@pytest.mark.parametrize("dim,stencil,face_only", STENCIL_CASES)
def test_laplacian_boundary_rows_sum_to_zero_with_reduced_counts(dim, stencil, face_only):
    shape = (4, 5) if dim == 2 else (3, 4, 5)
    L = lattice_laplacian(shape, stencil).toarray()
    np.testing.assert_allclose(L.sum(axis=1), 0.0, atol=1e-14)
    np.testing.assert_array_equal(np.diag(L), -1.0)
    # neighbour count of a control with b of its coordinates on the boundary (and none on two
    # opposite faces): face stencil 2d - b, full stencil 3^(d-b) 2^b - 1
    for idx in itertools.product(*[range(s) for s in shape]):
        b = sum(a in (0, s - 1) for a, s in zip(idx, shape))
        expected = 2 * dim - b if face_only else 3 ** (dim - b) * 2**b - 1
        row = L[np.ravel_multi_index(idx, shape)]
        offdiag = np.delete(row, np.ravel_multi_index(idx, shape))
        assert np.count_nonzero(offdiag) == expected
        np.testing.assert_allclose(offdiag[offdiag != 0], 1.0 / expected)


@pytest.mark.parametrize("dim,stencil,_", STENCIL_CASES)
def test_laplacian_annihilates_linear_index_fields_on_interior_rows(dim, stencil, _):
    shape = (5, 6) if dim == 2 else (4, 5, 4)
    rng = np.random.default_rng(1)
    index = np.indices(shape).reshape(dim, -1).T.astype(float)
    field = index @ rng.normal(size=dim) + rng.normal()
    Lf = lattice_laplacian(shape, stencil) @ field
    interior = np.all((index > 0) & (index < np.array(shape) - 1), axis=1)
    np.testing.assert_allclose(Lf[interior], 0.0, atol=1e-13)
    assert np.abs(Lf[~interior]).max() > 1e-3  # the reduced stencils do see the slope


@pytest.mark.parametrize("dim,stencil,_", STENCIL_CASES)
@SETTINGS
@given(data=st.data())
def test_laplacian_energy_is_symmetric_psd_and_translation_free(dim, stencil, _, data):
    grid = data.draw(random_grids(dim, 4))
    lattice = StandInLattice(grid)
    K = LaplacianEnergy(stencil).part_matrix(lattice)
    assert K.shape == (lattice.n_dof, lattice.n_dof)
    assert abs(K - K.T).max() == 0.0
    assert smallest_eig(K) >= -1e-12 * frob(K)
    t = np.array(data.draw(st.lists(st.floats(-5, 5), min_size=dim, max_size=dim)))
    D = np.tile(t, lattice.n_control)
    assert np.abs(K @ D).max() <= 1e-12 * (1 + np.abs(t).max()) * frob(K)


@pytest.mark.parametrize("dim", [2, 3])
def test_laplacian_energy_is_sum_over_coordinates_of_squared_laplacians(dim):
    # E(D) = Σ_j |L D[:, j]|²: checks K = LᵀL ⊗ I_d with control-major dofs
    lattice = greville_lattice((4, 3) if dim == 2 else (3, 4, 3))
    rng = np.random.default_rng(7)
    D = rng.normal(size=(lattice.n_control, dim))
    energy = LaplacianEnergy()
    L = energy.laplacian(lattice)
    expected = sum(float(np.sum((L @ D[:, j]) ** 2)) for j in range(dim))
    assert energy.value(lattice, D) == pytest.approx(expected, rel=1e-12)


def test_laplacian_stencils_differ_and_defaults():
    lat2, lat3 = greville_lattice((5, 4)), greville_lattice((4, 3, 3))
    K5 = LaplacianEnergy(5).part_matrix(lat2)
    K9 = LaplacianEnergy("9").part_matrix(lat2)
    K7 = LaplacianEnergy(7).part_matrix(lat3)
    K27 = LaplacianEnergy("27").part_matrix(lat3)
    assert abs(K5 - K9).max() > 1e-2
    assert abs(K7 - K27).max() > 1e-2
    assert abs(LaplacianEnergy().part_matrix(lat2) - K9).max() == 0.0
    assert abs(LaplacianEnergy().part_matrix(lat3) - K27).max() == 0.0
    assert DEFAULT_STENCIL == {2: "9", 3: "27"}
    assert abs(LaplacianEnergy(" 5 ").part_matrix(lat2) - K5).max() == 0.0


def test_stencil_table_is_consistent():
    for dim, table in STENCILS.items():
        for key, spec in table.items():
            assert spec.dim == dim and key == str(spec.points)
            assert len(spec.offsets) == spec.points - 1
            assert len({tuple(o) for o in spec.offsets}) == spec.points - 1


@pytest.mark.parametrize("bad", ["13", 4, "nine", 3.5, True])
def test_unknown_stencil_is_an_input_error_listing_valid_ones(bad):
    with pytest.raises(InputError) as info:
        LaplacianEnergy(bad)
    message = str(info.value)
    assert "stencil" in message
    for valid in ("5", "9", "7", "27"):
        assert f"'{valid}'" in message


def test_stencil_of_the_other_dimension_is_an_input_error():
    with pytest.raises(InputError, match=r"'5', '9'"):
        LaplacianEnergy(27).part_matrix(greville_lattice((3, 3)))
    with pytest.raises(InputError, match=r"'7', '27'"):
        LaplacianEnergy("9").part_matrix(greville_lattice((3, 3, 3)))


# ------------------------------------------------------------------------------ elastic reference
def reference_energy(axes: list[np.ndarray], U: np.ndarray, lam: float, mu: float) -> float:
    """∫ λ (tr ε)² + 2μ ε:ε of the multilinear interpolant of nodal displacements ``U``.

    Written independently of the module: cell by cell in physical coordinates, tensor strains,
    3-point Gauss–Legendre per axis (exact here: the integrand is a polynomial of degree <= 2 in
    each coordinate on axis-aligned cells).
    """
    d = len(axes)
    pts, wts = np.polynomial.legendre.leggauss(3)
    pts, wts = 0.5 * (pts + 1.0), 0.5 * wts  # on [0, 1]
    total = 0.0
    for cell in itertools.product(*[range(len(a) - 1) for a in axes]):
        h = [axes[k][cell[k] + 1] - axes[k][cell[k]] for k in range(d)]
        for q in itertools.product(range(3), repeat=d):
            s = [pts[i] for i in q]
            w = math.prod(wts[i] for i in q) * math.prod(h)
            grad = np.zeros((d, d))  # grad[i, k] = ∂u_i/∂x_k
            for corner in itertools.product((0, 1), repeat=d):
                u = U[tuple(c + o for c, o in zip(cell, corner))]
                for k in range(d):
                    dphi = (1.0 if corner[k] else -1.0) / h[k]
                    for m in range(d):
                        if m != k:
                            dphi *= s[m] if corner[m] else 1.0 - s[m]
                    grad[:, k] += u * dphi
            eps = 0.5 * (grad + grad.T)
            total += w * (lam * np.trace(eps) ** 2 + 2.0 * mu * np.sum(eps * eps))
    return total


@pytest.mark.parametrize("dim,max_n", [(2, 5), (3, 3)])
@SETTINGS
@given(data=st.data(), nu=st.floats(-0.9, 0.49))
def test_elastic_energy_matches_independent_reference(dim, max_n, data, nu):
    shape = [data.draw(st.integers(2, max_n)) for _ in range(dim)]
    axes = [data.draw(axis_coords(n)) for n in shape]
    grid = tensor_grid(axes)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    U = rng.normal(size=grid.shape)
    E = data.draw(st.floats(0.1, 10.0))
    energy = ElasticEnergy(youngs_modulus=E, poisson_ratio=nu)
    lam, mu = energy.lame
    got = energy.value(StandInLattice(grid), U.reshape(-1, dim))
    assert got == pytest.approx(reference_energy(axes, U, lam, mu), rel=1e-10)


@pytest.mark.parametrize("dim", [2, 3])
@SETTINGS
@given(data=st.data())
def test_elastic_energy_of_affine_field_is_density_times_volume(dim, data):
    # any rest grid (non-uniform, rotated): u = G x has constant strain sym(G), so
    # E = V (λ tr² ε + 2μ ε:ε) exactly; V = volume (2D: area) of the lattice
    grid = data.draw(random_grids(dim, 4 if dim == 2 else 3))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    G = rng.normal(size=(dim, dim))
    D = grid.reshape(-1, dim) @ G.T + rng.normal(size=dim)
    energy = ElasticEnergy(2.5, 0.2)
    lam, mu = energy.lame
    eps = 0.5 * (G + G.T)
    e0 = grid[(0,) * dim]
    edges = [grid[tuple(-1 if m == k else 0 for m in range(dim))] - e0 for k in range(dim)]
    volume = abs(np.linalg.det(np.array(edges)))
    expected = volume * (lam * np.trace(eps) ** 2 + 2 * mu * np.sum(eps * eps))
    assert energy.value(StandInLattice(grid), D) == pytest.approx(expected, rel=1e-10)


@pytest.mark.parametrize("dim", [2, 3])
def test_unit_cell_uniaxial_strain_and_simple_shear(dim):
    cell = StandInLattice(tensor_grid([np.array([0.0, 1.0])] * dim))
    energy = ElasticEnergy(youngs_modulus=1.0, poisson_ratio=0.3)
    lam, mu = lame_parameters(1.0, 0.3)
    x = cell.control_grid.reshape(-1, dim)
    eps, gamma = 0.01, 0.02
    stretch = np.zeros_like(x)
    stretch[:, 0] = eps * x[:, 0]
    assert energy.value(cell, stretch) == pytest.approx((lam + 2 * mu) * eps**2, rel=1e-12)
    shear = np.zeros_like(x)
    shear[:, 0] = gamma * x[:, 1]  # engineering shear γ_xy = γ (tensor ε_xy = γ/2)
    assert energy.value(cell, shear) == pytest.approx(mu * gamma**2, rel=1e-12)
    # the paper's form with tensor shear strain: 4μ ε_xy² is the same number
    assert energy.value(cell, shear) == pytest.approx(4 * mu * (gamma / 2) ** 2, rel=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
@SETTINGS
@given(data=st.data())
def test_elastic_is_symmetric_psd_and_rigid_motions_are_free(dim, data):
    grid = data.draw(random_grids(dim, 5 if dim == 2 else 4))
    lattice = StandInLattice(grid)
    K = ElasticEnergy(1.0, data.draw(st.floats(-0.9, 0.49))).part_matrix(lattice)
    assert isinstance(K, sps.csr_array) and K.shape == (lattice.n_dof, lattice.n_dof)
    assert abs(K - K.T).max() == 0.0
    assert smallest_eig(K) >= -1e-12 * frob(K)
    D = rigid_motion(grid, np.random.default_rng(data.draw(st.integers(0, 2**32 - 1))))
    assert np.abs(K @ D).max() <= 1e-11 * frob(K) * np.abs(D).max()


@pytest.mark.parametrize("dim,expected", [(2, 3), (3, 6)])
@SETTINGS
@given(data=st.data())
def test_elastic_null_space_is_exactly_the_rigid_motions(dim, expected, data):
    grid = data.draw(random_grids(dim, 4 if dim == 2 else 3))
    K = ElasticEnergy(1.0, data.draw(st.floats(-0.9, 0.49))).part_matrix(StandInLattice(grid))
    w = np.linalg.eigvalsh(K.toarray())
    assert int(np.sum(w < 1e-10 * w.max())) == expected


def test_elastic_on_clamped_greville_lattice_null_space():
    # the clamped-knot rest lattice is non-uniform near the faces
    lattice = greville_lattice((6, 5, 4))
    assert not np.allclose(np.diff(lattice.control_grid[:, 0, 0, 0], 2), 0.0)
    K = ElasticEnergy().part_matrix(lattice)
    w = np.linalg.eigvalsh(K.toarray())
    assert int(np.sum(w < 1e-10 * w.max())) == 6
    D = rigid_motion(lattice.control_grid, np.random.default_rng(3))
    assert np.abs(K @ D).max() <= 1e-11 * frob(K) * np.abs(D).max()


def test_elastic_is_objective_under_rotation_of_the_whole_configuration():
    rng = np.random.default_rng(11)
    grid = greville_lattice((4, 3, 3)).control_grid
    R = rotation(3, rng)
    U = rng.normal(size=grid.shape)
    e = ElasticEnergy(1.3, 0.25)
    base = e.value(StandInLattice(grid), U.reshape(-1, 3))
    turned = e.value(StandInLattice(grid @ R.T), (U @ R.T).reshape(-1, 3))
    assert turned == pytest.approx(base, rel=1e-11)


def test_youngs_modulus_only_scales_and_poisson_ratio_shapes():
    lattice = greville_lattice((5, 4))
    K1 = ElasticEnergy(1.0, 0.3).part_matrix(lattice)
    K7 = ElasticEnergy(7.25, 0.3).part_matrix(lattice)
    np.testing.assert_allclose(K7.toarray(), 7.25 * K1.toarray(), rtol=1e-13, atol=1e-14)
    K0 = ElasticEnergy(1.0, 0.0).part_matrix(lattice).toarray()
    K4 = ElasticEnergy(1.0, 0.45).part_matrix(lattice).toarray()
    # not proportional: the best scalar multiple leaves a large residual
    c = np.sum(K0 * K4) / np.sum(K0 * K0)
    assert np.linalg.norm(K4 - c * K0) > 0.1 * np.linalg.norm(K4)


def test_lame_parameters_satisfy_textbook_relations():
    for E, nu in [(1.0, 0.3), (210e9, 0.28), (2.0, -0.5), (1.0, 0.0)]:
        lam, mu = lame_parameters(E, nu)
        assert mu == pytest.approx(E / (2 * (1 + nu)))
        assert lam + 2 * mu / 3 == pytest.approx(E / (3 * (1 - 2 * nu)))  # bulk modulus
        assert mu * (3 * lam + 2 * mu) / (lam + mu) == pytest.approx(E)  # Young's modulus


@pytest.mark.parametrize(
    "E,nu,culprit",
    [
        (0.0, 0.3, "youngs_modulus"),
        (-1.0, 0.3, "youngs_modulus"),
        (float("nan"), 0.3, "youngs_modulus"),
        (float("inf"), 0.3, "youngs_modulus"),
        (1.0, 0.5, "poisson_ratio"),
        (1.0, -1.0, "poisson_ratio"),
        (1.0, 0.7, "poisson_ratio"),
        (1.0, float("nan"), "poisson_ratio"),
        ("stiff", 0.3, "youngs_modulus"),
    ],
)
def test_bad_material_constants(E, nu, culprit):
    with pytest.raises(InputError, match=culprit):
        ElasticEnergy(E, nu)


def test_degenerate_and_malformed_lattices():
    grid = greville_lattice((4, 3)).control_grid.copy()
    grid[2] = grid[1]  # a collapsed column of cells
    with pytest.raises(InputError, match=r"cell \(1, 0\)"):
        ElasticEnergy().part_matrix(StandInLattice(grid))
    flipped = greville_lattice((4, 3)).control_grid.copy()
    flipped[3, :, 0] = 0.5 * (flipped[1, :, 0] + flipped[2, :, 0])  # last column folded back
    with pytest.raises(InputError, match=r"cell \(2, 0\)"):
        ElasticEnergy().part_matrix(StandInLattice(flipped))
    with pytest.raises(InputError, match=">= 2 controls per axis"):
        elastic_stiffness(tensor_grid([np.array([0.0]), np.array([0.0, 1.0])]))
    with pytest.raises(InputError, match="control_grid"):
        elastic_stiffness(np.zeros((3, 3, 3)))
    bad = greville_lattice((3, 3))
    bad.control_grid[1, 1, 0] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        ElasticEnergy().part_matrix(bad)


@dataclass
class MismatchedLattice:
    dim: int = 2
    n_control: int = 12
    shape: tuple = (3, 3)
    control_grid: np.ndarray = None
    name: str = "mismatched"


def test_deformer_whose_shape_disagrees_is_an_input_error():
    with pytest.raises(InputError, match="n_control 12"):
        LaplacianEnergy().part_matrix(MismatchedLattice())
    with pytest.raises(InputError, match=r"expected \(3, 4, 2\)"):
        ElasticEnergy().part_matrix(
            MismatchedLattice(shape=(3, 4), control_grid=np.zeros((3, 3, 2)))
        )


@pytest.mark.parametrize("energy", [LaplacianEnergy(), ElasticEnergy()])
def test_energy_not_applicable_without_lattice_structure(energy):
    with pytest.raises(EnergyNotApplicableError) as info:
        energy.part_matrix(NotALattice())
    message = str(info.value)
    assert repr(energy.name) in message and "'rbf-like'" in message


def test_elastic_needs_the_rest_grid_not_just_the_shape():
    @dataclass
    class ShapeOnly:
        dim: int = 2
        n_control: int = 6
        shape: tuple = (3, 2)
        name: str = "shape-only"

    assert LaplacianEnergy().part_matrix(ShapeOnly()).shape == (12, 12)
    with pytest.raises(EnergyNotApplicableError, match="control_grid"):
        ElasticEnergy().part_matrix(ShapeOnly())


def test_energy_table_metadata_matches_the_classes():
    assert set(LATTICE_ENERGIES) == {"laplacian", "elastic"}
    for name, info in LATTICE_ENERGIES.items():
        assert info.name == name == info.cls.name
        assert issubclass(info.cls, Energy) and not inspect.isabstract(info.cls)
        params = set(inspect.signature(info.cls).parameters)
        assert set(info.parameters) == params
        described = info.cls().describe()
        assert described["name"] == name and set(described) - {"name"} == params


# --------------------------------------------------------------------------- the real lattice
@pytest.mark.parametrize("convention", ["clamped", "blender"])
@pytest.mark.parametrize("shape", [(6, 3), (5, 4, 3)])
def test_on_the_real_lattice(shape, convention):
    from shapeparam.geometry import Geometry
    from shapeparam.lattice import lattice as lattice_mod

    dim = len(shape)
    rng = np.random.default_rng(5)
    geometry = Geometry(rng.uniform(-1.0, 1.0, size=(40, dim)))
    lattice = lattice_mod.Lattice.around(geometry, shape=shape, convention=convention)
    grid = np.asarray(lattice.control_grid)
    assert grid.shape == (*shape, dim)
    np.testing.assert_allclose(grid.reshape(-1, dim), lattice.control_points)
    for energy, null_dim in [(ElasticEnergy(), dim * (dim + 1) // 2), (LaplacianEnergy(), dim)]:
        K = energy.matrix(lattice)
        assert K.shape == (lattice.n_dof, lattice.n_dof)
        w = np.linalg.eigvalsh(K.toarray())
        assert w[0] >= -1e-12 * np.abs(w).max()
        assert int(np.sum(w < 1e-10 * w.max())) == null_dim
    D = rigid_motion(grid, rng)
    K = ElasticEnergy().matrix(lattice)
    assert np.abs(K @ D).max() <= 1e-11 * frob(K) * np.abs(D).max()


# ------------------------------------------------------------------------------ cell assembly
@pytest.mark.parametrize("dim", [2, 3])
@SETTINGS
@given(data=st.data())
def test_cell_assembly_equals_a_dense_scatter_and_is_exactly_symmetric(dim, data):
    """The stencil assembly against its definition ``Σ_c P_cᵀ K_c P_c`` summed densely."""
    from shapeparam.lattice.energies import _assemble_cells

    shape = tuple(data.draw(st.integers(2, 5 if dim == 2 else 4)) for _ in range(dim))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    corners = np.array(list(itertools.product((0, 1), repeat=dim)), dtype=np.int64)
    cells = list(itertools.product(*[range(n - 1) for n in shape]))  # C order of the origin
    md = len(corners) * dim
    A = rng.normal(size=(len(cells), md, md))
    Ke = 0.5 * (A + A.transpose(0, 2, 1))  # exactly symmetric cell matrices
    got = _assemble_cells(Ke, corners, shape)
    n_dof = math.prod(shape) * dim
    ref = np.zeros((n_dof, n_dof))
    for c, origin in enumerate(cells):
        nodes = [np.ravel_multi_index(tuple(np.add(origin, k)), shape) for k in corners]
        dofs = np.array([node * dim + j for node in nodes for j in range(dim)])
        ref[np.ix_(dofs, dofs)] += Ke[c]
    assert isinstance(got, sps.csr_array) and got.has_canonical_format
    np.testing.assert_allclose(got.toarray(), ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    assert abs(got - got.T).max() == 0.0  # bitwise, not just to rounding
    # stored entries: exactly the pairs of nodes that share a cell (all 3^d neighbours)
    idx = np.indices(shape).reshape(dim, -1).T
    near = np.abs(idx[:, None, :] - idx[None, :, :]).max(axis=-1) <= 1
    assert np.array_equal(got.toarray() != 0, np.kron(near, np.ones((dim, dim))) != 0)


# ------------------------------------------------------------------------------ box lattices
@pytest.mark.parametrize("dim", [2, 3])
@SETTINGS
@given(data=st.data())
def test_box_lattice_kronecker_stiffness_equals_the_cell_by_cell_sum(dim, data):
    """Rectilinear grids, turned (mirrored too) and moved: the Kronecker products give the
    cell-by-cell matrix to rounding, bitwise symmetric, with the rigid motions free."""
    from shapeparam.lattice.box_elastic import box_axes
    from shapeparam.lattice.energies import _cell_stiffness

    grid = data.draw(random_grids(dim, 5 if dim == 2 else 4))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    if data.draw(st.booleans()):  # a mirror image
        grid = grid * np.r_[-1.0, np.ones(dim - 1)]
    scale = data.draw(st.floats(1e-3, 1e3))  # the offset in proportion: cells stay exact
    grid = scale * (grid + rng.uniform(-5, 5, size=dim))
    frame = box_axes(grid)
    assert frame is not None
    coords, U = frame
    np.testing.assert_allclose(U.T @ U, np.eye(dim), atol=1e-14)
    nu = data.draw(st.floats(-0.9, 0.49))
    lam, mu = lame_parameters(1.0, nu)
    got = elastic_stiffness(grid, 1.0, nu)
    ref = _cell_stiffness(grid, lam, mu)
    assert isinstance(got, sps.csr_array) and got.has_canonical_format
    assert abs(got - ref).max() <= 1e-13 * abs(ref).max()
    assert abs(got - got.T).max() == 0.0
    D = rigid_motion(grid, rng)
    assert np.abs(got @ D).max() <= 1e-11 * abs(got).max() * np.abs(D).max()


def test_grids_that_are_not_boxes_are_summed_cell_by_cell():
    from shapeparam.lattice.box_elastic import box_axes
    from shapeparam.lattice.energies import _cell_stiffness

    box = tensor_grid([np.linspace(0, 1, 4), np.linspace(0, 2, 5), np.linspace(0, 1, 3)])
    assert box_axes(box) is not None
    sheared = box + box[..., 1:2] * np.array([0.3, 0.0, 0.0])  # cells are parallelepipeds
    bumped = box.copy()
    bumped[1, 2, 1] += 1e-9  # one control off the box by 1e-9 of its size
    bent = box.copy()
    bent[..., 2] += 0.1 * box[..., 0] ** 2  # a curved lattice
    lam, mu = lame_parameters(1.0, 0.3)
    for grid in (sheared, bumped, bent):
        assert box_axes(grid) is None
        assert abs(elastic_stiffness(grid) - _cell_stiffness(grid, lam, mu)).max() == 0.0


def test_a_box_with_a_sliver_cell_is_named_as_degenerate():
    """A cell 1e-14 as thick as the others: the cell-by-cell check names it."""
    x = np.array([0.0, 1.0, 1.0 + 1e-14, 2.0])
    grid = tensor_grid([x, np.linspace(0, 1, 3), np.linspace(0, 1, 3)])
    with pytest.raises(InputError, match=r"cell \(1, 0, 0\) is degenerate"):
        elastic_stiffness(grid)

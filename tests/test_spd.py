"""Sparse SPD factorizations (SuperLU with a lattice ordering, MKL PARDISO) against dense solves."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps
from hypothesis import given, settings
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.core.spd import NotDefinite, factor_spd, pardiso_available
from shapeparam.errors import InputError
from shapeparam.lattice.ordering import grid_dof_ordering, grid_nested_dissection

BACKENDS = [
    "superlu",
    pytest.param(
        "pardiso",
        marks=pytest.mark.skipif(
            not pardiso_available(), reason="pypardiso/MKL not installed (extra [pardiso])"
        ),
    ),
]


def lattice_energy(shape, energy="elastic"):
    pts = np.random.default_rng(0).uniform(-1, 1, size=(40, len(shape)))
    lat = sp.Lattice.around(sp.Geometry(pts), shape=shape)
    model = sp.ShapeModel(sp.Geometry(pts), lat, energy=energy)
    return sps.csr_array(model.K), lat


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("shape", [(6, 5, 4), (9, 7)])
def test_solves_equal_a_dense_solve(backend, shape):
    K, lat = lattice_energy(shape)
    M = sps.csr_array(K + 1e-2 * sps.eye(K.shape[0]))  # SPD
    B = np.random.default_rng(1).normal(size=(K.shape[0], 5))
    fac = factor_spd(M, ordering=lat.dof_ordering(), backend=backend)
    assert fac.backend == backend
    ref = np.linalg.solve(M.toarray(), B)
    np.testing.assert_allclose(fac.solve(B), ref, rtol=0, atol=1e-11 * np.abs(ref).max())
    np.testing.assert_allclose(fac.solve(B[:, 0]), ref[:, 0], atol=1e-11 * np.abs(ref).max())


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_singular_energy_is_not_definite(backend):
    K, lat = lattice_energy((5, 4, 4), "laplacian")  # affine fields cost nothing
    with pytest.raises(NotDefinite, match="singular"):
        factor_spd(K, ordering=lat.dof_ordering(), backend=backend)


@settings(max_examples=40, deadline=None)
@given(shape=st.lists(st.integers(1, 9), min_size=1, max_size=3))
def test_nested_dissection_is_a_permutation_with_separators_last(shape):
    shape = tuple(shape)
    p = grid_nested_dissection(shape)
    n = int(np.prod(shape))
    assert np.array_equal(np.sort(p), np.arange(n))
    q = grid_dof_ordering(shape, 3)
    assert np.array_equal(np.sort(q), np.arange(3 * n))
    assert np.array_equal(q[::3] // 3, p)
    if max(shape) > 2:  # the last node eliminated lies on the first (middle) separator
        axis = int(np.argmax(shape))
        assert np.unravel_index(p[-1], shape)[axis] == shape[axis] // 2


def test_nested_dissection_fills_less_than_minimum_degree():
    import scipy.sparse.linalg as spla

    K, lat = lattice_energy((10, 10, 10))
    M = sps.csc_array(K + 1e-2 * sps.eye(K.shape[0]))
    p = lat.dof_ordering()
    opts = {"diag_pivot_thresh": 0.0, "options": {"SymmetricMode": True}}
    nd = spla.splu(sps.csc_array(M[p][:, p]), permc_spec="NATURAL", **opts)
    md = spla.splu(M, permc_spec="MMD_AT_PLUS_A", **opts)
    assert nd.L.nnz < md.L.nnz


def test_backend_choice_is_checked(monkeypatch):
    M = sps.csr_array(np.eye(3))
    with pytest.raises(InputError, match="choose one of"):
        factor_spd(M, backend="cholmod")
    monkeypatch.setenv("SHAPEPARAM_SPD_BACKEND", "umfpack")
    with pytest.raises(InputError, match="SHAPEPARAM_SPD_BACKEND"):
        factor_spd(M)
    monkeypatch.setenv("SHAPEPARAM_SPD_BACKEND", "superlu")
    assert factor_spd(M, backend="auto").backend == "superlu"
    with pytest.raises(InputError, match="permutation"):
        factor_spd(M, ordering=[0, 0, 1], backend="superlu")


@pytest.mark.parametrize("backend", BACKENDS)
def test_model_solution_does_not_depend_on_the_backend(backend, monkeypatch):
    """A large-lattice linear solve through the model equals the dense solver's to 1e-12."""
    monkeypatch.setenv("SHAPEPARAM_SPD_BACKEND", backend)
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(300, 3)) * [1.0, 0.4, 0.2]
    g = sp.Geometry(pts)
    moves = {v: rng.uniform(-0.05, 0.05, 3) for v in (0, 17, 99, 250)}
    out = {}
    for solver in ("dense", "sparse"):
        lattice = sp.Lattice.around(g, shape=(7, 6, 5))
        model = sp.ShapeModel(g, lattice, energy="elastic", solver=solver)
        targets = {model.add(sp.PilotPoint(v)): pts[v] + dv for v, dv in moves.items()}
        out[solver] = model.solve(targets).points
        if solver == "sparse":
            fac = model._build_system().fac
            assert type(fac).__name__ == "SchurKKT" and fac.backend == backend
    np.testing.assert_allclose(out["sparse"], out["dense"], atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_unrefined_solves_are_solves_to_rounding(backend):
    """``refine=False`` skips iterative refinement: still a backward-stable solve."""
    K, lat = lattice_energy((6, 5, 4))
    M = sps.csr_array(K + 1e-6 * sps.eye(K.shape[0]))  # SPD, badly conditioned
    B = np.random.default_rng(2).normal(size=(K.shape[0], 7))
    fac = factor_spd(M, ordering=lat.dof_ordering(), backend=backend)
    ref = np.linalg.solve(M.toarray(), B)
    raw, refined = fac.solve(B, refine=False), fac.solve(B)
    np.testing.assert_allclose(raw, ref, atol=1e-8 * np.abs(ref).max())
    np.testing.assert_allclose(refined, ref, atol=1e-8 * np.abs(ref).max())
    bound = 1e-12 * float(np.abs(M).sum(axis=1).max()) * np.abs(ref).max()
    for x in (raw, refined):  # residuals at rounding level of |M| |x|
        assert np.abs(M @ x - B).max() < bound


@pytest.mark.parametrize("backend", BACKENDS)
def test_solve_into_fills_a_column_block_in_place(backend):
    """The gain's solves write into column blocks of one Fortran-ordered array."""
    K, lat = lattice_energy((5, 4, 4))
    M = sps.csr_array(K + 1e-2 * sps.eye(K.shape[0]))
    B = np.asfortranarray(np.random.default_rng(4).normal(size=(K.shape[0], 6)))
    fac = factor_spd(M, ordering=lat.dof_ordering(), backend=backend)
    out = np.full((K.shape[0], 10), 7.0, order="F")
    fac.solve_into(B, out[:, 2:8], refine=False)
    ref = np.linalg.solve(M.toarray(), B)
    np.testing.assert_allclose(out[:, 2:8], ref, rtol=0, atol=1e-11 * np.abs(ref).max())
    assert (out[:, :2] == 7.0).all() and (out[:, 8:] == 7.0).all()  # nothing else written
    np.testing.assert_array_equal(out[:, 2:8], fac.solve(B, refine=False))
    if backend == "pardiso":  # PARDISO reads and writes raw memory: the layout is checked
        with pytest.raises(ValueError, match="Fortran"):
            fac.solve_into(np.ascontiguousarray(B), out[:, 2:8])


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 30), density=st.floats(0.0, 0.6), seed=st.integers(0, 2**31 - 1))
def test_upper_triangle_equals_scipy_triu(n, density, seed):
    """PARDISO's input (the upper triangle in sorted CSR) against ``scipy.sparse.triu``."""
    from shapeparam.core.spd import _upper_triangle

    A = sps.random(n, n, density=density, random_state=seed, format="csr")
    M = sps.csr_array(A + A.T + sps.eye(n))
    data, indptr, indices = _upper_triangle(M)
    ref = sps.csr_array(sps.triu(M, format="csr"))
    ref.sort_indices()
    np.testing.assert_array_equal(indptr, ref.indptr)
    np.testing.assert_array_equal(indices, ref.indices)
    np.testing.assert_array_equal(data, ref.data)


def pilot_rows(lat, n_pilots, seed=0):
    """``J`` ``(d · n_pilots, N)``: the rows that move ``n_pilots`` random points of the lattice."""
    pts = np.random.default_rng(seed).uniform(-0.9, 0.9, size=(n_pilots, lat.dim))
    W = sps.csr_array(lat.embed(pts).rows(np.arange(n_pilots)))
    return sps.csr_array(sps.kron(W, sps.identity(lat.dim), format="csr"))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    ("shape", "energy", "n_pilots"), [((6, 5, 4), "elastic", 7), ((9, 7), "laplacian", 5)]
)
def test_augmented_solves_equal_a_dense_solve_of_the_formed_matrix(
    backend, shape, energy, n_pilots
):
    """``factor_augmented`` solves with ``K + ρJᵀJ``, where ``K`` alone is singular."""
    from shapeparam.core.spd import factor_augmented

    K, lat = lattice_energy(shape, energy)
    J = pilot_rows(lat, n_pilots)
    rho = 3.7
    M = (K + rho * (J.T @ J)).toarray()
    B = np.random.default_rng(5).normal(size=(K.shape[0], 4))
    fac = factor_augmented(K, J, rho, ordering=lat.dof_ordering(), backend=backend)
    assert fac.backend == backend
    if backend == "pardiso":  # the quasi-definite [[K, Jᵀ], [J, -I/ρ]], not the formed M
        assert type(fac).__name__ == "AugmentedPardisoFactor"
    ref = np.linalg.solve(M, B)
    tol = 1e-10 * np.abs(ref).max()
    np.testing.assert_allclose(fac.solve(B), ref, rtol=0, atol=tol)
    np.testing.assert_allclose(fac.solve(B, refine=False), ref, rtol=0, atol=tol)
    out = np.full((K.shape[0], 7), 7.0, order="F")
    fac.solve_into(np.asfortranarray(B[:, :3]), out[:, 2:5], refine=False)
    np.testing.assert_allclose(out[:, 2:5], ref[:, :3], rtol=0, atol=tol)
    assert (out[:, [0, 1, 5, 6]] == 7.0).all()


def test_augmented_upper_triangle_is_that_of_the_assembled_block_matrix():
    from shapeparam.core.spd import _augmented_upper

    K, lat = lattice_energy((4, 3, 3))
    J = pilot_rows(lat, 3)
    J.data[::5] = 0.0  # explicit zeros are kept as given
    data, indptr, indices = _augmented_upper(K, J, 2.5)
    m = J.shape[0]
    A = sps.bmat([[K, J.T], [J, -sps.identity(m) / 2.5]], format="csr")
    up = sps.csr_array((data, indices, indptr), shape=A.shape)
    assert np.array_equal((up - sps.triu(A)).toarray(), np.zeros(A.shape))
    for i in range(A.shape[0]):  # sorted rows, the diagonal first
        row = indices[indptr[i] : indptr[i + 1]]
        assert row[0] == i and np.all(np.diff(row) > 0)


@pytest.mark.skipif(not pardiso_available(), reason="pypardiso/MKL not installed (extra [pardiso])")
def test_a_perturbed_pivot_falls_back_to_the_cholesky_of_the_formed_matrix(monkeypatch):
    """Should PARDISO's LDLᵀ of the quasi-definite matrix perturb a pivot, ``M`` is formed and
    factorized by Cholesky instead — with the same solutions."""
    import shapeparam.core.spd as spd

    K, lat = lattice_energy((5, 4, 4))
    J = pilot_rows(lat, 6)
    B = np.random.default_rng(6).normal(size=(K.shape[0], 2))
    ref = np.linalg.solve((K + 2.0 * (J.T @ J)).toarray(), B)
    monkeypatch.setattr(spd._Pardiso, "perturbed", property(lambda self: 1))
    fac = spd.factor_augmented(K, J, 2.0, backend="pardiso")
    assert type(fac).__name__ == "PardisoFactor"
    np.testing.assert_allclose(fac.solve(B), ref, rtol=0, atol=1e-10 * np.abs(ref).max())


@pytest.mark.parametrize("backend", BACKENDS)
def test_rows_that_leave_the_null_space_free_are_not_definite(backend):
    """A Laplacian does not see translations; rows on ``x`` alone leave ``y`` and ``z`` free."""
    from shapeparam.core.spd import factor_augmented

    K, lat = lattice_energy((5, 4, 4), "laplacian")
    J = sps.csr_array(pilot_rows(lat, 4)[::3])
    with pytest.raises(NotDefinite, match="singular|failed"):
        factor_augmented(K, J, 1.0, ordering=lat.dof_ordering(), backend=backend)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("augmented", [False, True])
def test_solve_columns_of_sparse_and_dense_blocks(backend, augmented, monkeypatch):
    """Many columns in blocks (three blocks of 4 here), from a sparse ``B`` with duplicate
    entries (summed) or a dense one; each column comes out contiguous."""
    import shapeparam.core.spd as spd

    monkeypatch.setattr(spd, "SOLVE_BLOCK", 4)
    K, lat = lattice_energy((5, 4, 3))
    J = pilot_rows(lat, 4)
    if augmented:
        fac = spd.factor_augmented(K, J, 1.5, ordering=lat.dof_ordering(), backend=backend)
        M = (K + 1.5 * (J.T @ J)).toarray()
    else:
        M = (K + 1e-2 * sps.eye(K.shape[0])).toarray()
        fac = spd.factor_spd(sps.csr_array(M), ordering=lat.dof_ordering(), backend=backend)
    N = K.shape[0]
    rng = np.random.default_rng(7)
    B = sps.csc_array(sps.random(N, 11, density=0.1, random_state=rng))
    dense = B.toarray()
    ref = np.linalg.solve(M, dense)
    # the same matrix with its first entry split in two halves stored twice
    data = np.concatenate([[0.5 * B.data[0]], [0.5 * B.data[0]], B.data[1:]])
    indices = np.concatenate([[B.indices[0]], B.indices])
    indptr = B.indptr + (np.arange(B.indptr.size) > 0)
    split = sps.csc_array((data, indices, indptr), shape=B.shape)
    assert not split.has_canonical_format
    for rhs in (split, B, dense):
        out = fac.solve_columns(rhs, refine=False)
        assert out.shape == (N, 11) and out.strides[0] == 8
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-10 * np.abs(ref).max())


@pytest.mark.parametrize(
    ("K", "J", "rho", "culprit"),
    [
        (np.eye(3), np.ones((1, 4)), 1.0, r"J \(1, 4\)"),
        (np.ones((3, 2)), np.ones((1, 2)), 1.0, r"K \(3, 2\)"),
        (np.eye(3), np.ones((1, 3)), -1.0, "rho"),
        (np.eye(3), np.ones((1, 3)), float("nan"), "rho"),
    ],
)
def test_factor_augmented_names_bad_input(K, J, rho, culprit):
    from shapeparam.core.spd import factor_augmented

    with pytest.raises(InputError, match=culprit):
        factor_augmented(sps.csr_array(K), sps.csr_array(J), rho)

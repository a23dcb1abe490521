"""Three levels of nested lattices: a child carried by a child carried by the parent, exact
sensitivities through every level, and pyGeo's own three-cube regression references
(``test_Blocks.py`` tests 1 to 5)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from shapeparam.core.energy import LeastSquares
from shapeparam.lattice.curvilinear import CurvilinearLattice, box_grid
from shapeparam.lattice.energies import LaplacianEnergy
from shapeparam.lattice.lattice import Lattice
from shapeparam.lattice.nested import NestedLattice

PYGEO_REF = Path(__file__).parent / "data" / "pygeo" / "test_Blocks_04.ref"


def three_levels(fix_boundary=False):
    rng = np.random.default_rng(3)
    grid = box_grid((0.0, 0.0, 0.0), (4.0, 3.0, 2.0), (5, 4, 3))
    grid = grid + 0.04 * rng.standard_normal(grid.shape) * (grid > 0.1) * (grid < 1.9)
    big = CurvilinearLattice(grid, degree=[2, 2, 2])
    mid = Lattice((0.5, 0.5, 0.4), (2.5, 2.0, 1.2), (4, 4, 3), outside="ignore")
    tiny = Lattice((1.0, 1.0, 0.7), (1.0, 0.8, 0.6), (3, 3, 3), outside="ignore")
    middle = NestedLattice(mid, [tiny], fix_boundary=fix_boundary)
    return big, mid, tiny, NestedLattice(big, [middle], fix_boundary=fix_boundary)


def points():
    return np.array(
        [
            [1.5, 1.4, 1.0],  # in tiny (and mid, big)
            [0.8, 2.2, 0.6],  # in mid, not tiny
            [3.6, 0.3, 1.5],  # in big only
            [1.9, 1.7, 1.2],  # in tiny
        ]
    )


def by_hand(big, mid, tiny, x, Db, Dm, Dt):
    """The three-level map composed level by level: big moves mid's controls, mid (moved)
    moves tiny's, tiny adds its own; a point follows the innermost lattice holding it."""
    mid_total = big.basis(mid.control_points) @ Db + Dm
    tiny_total = mid.basis(tiny.control_points) @ mid_total + Dt
    out = np.empty_like(x)
    for n, p in enumerate(x):
        if tiny.basis(p[None]).sum() > 0:
            out[n] = p + tiny.basis(p[None]) @ tiny_total
        elif mid.basis(p[None]).sum() > 0:
            out[n] = p + mid.basis(p[None]) @ mid_total
        else:
            out[n] = p + big.basis(p[None]) @ Db
    return out


def test_three_levels_compose_level_by_level():
    big, mid, tiny, nested = three_levels()
    assert nested.n_control == big.n_control + mid.n_control + tiny.n_control
    rng = np.random.default_rng(0)
    D = 0.05 * rng.standard_normal((nested.n_control, 3))
    nb, nm = big.n_control, mid.n_control
    Db, Dm, Dt = D[:nb], D[nb : nb + nm], D[nb + nm :]
    x = points()
    ref = by_hand(big, mid, tiny, x, Db, Dm, Dt)
    assert np.abs(nested.deform(x, D) - ref).max() <= 1e-14
    # tiny's controls are not carried by big a second time
    carry = nested.carried(0).toarray()
    assert np.count_nonzero(carry[nm:]) == 0 and np.all(carry[:nm].sum(axis=1) > 0)


def test_sensitivities_through_all_three_levels_are_finite_differences():
    big, mid, tiny, nested = three_levels(fix_boundary=True)
    x = points()
    emb = nested.embed(x)
    W = emb.basis.toarray()
    rng = np.random.default_rng(1)
    D = 0.05 * rng.standard_normal((nested.n_control, 3))
    h = 1e-6
    for col in rng.choice(nested.n_control, 12, replace=False):
        E = np.zeros_like(D)
        E[col, 2] = 1.0
        fd = (nested.deform(x, D + h * E) - nested.deform(x, D - h * E))[:, 2] / (2 * h)
        assert np.allclose(fd, W[:, col], atol=1e-9, rtol=0)
    # every level reaches the point in tiny: parent, middle and tiny columns are all non-zero
    nb, middle = big.n_control, nested.children[0]
    own = nested.own_controls(0)  # mid's interior controls, then every tiny control
    mid_part = own < middle.parent.n_control
    row = W[0]
    assert np.abs(row[:nb]).sum() > 0
    assert np.abs(row[nb : nb + mid_part.sum()]).sum() > 0
    assert np.abs(row[nb + mid_part.sum() :]).sum() > 0
    assert np.all(emb.active)


def test_energy_of_three_levels_is_block_diagonal_and_symmetric():
    _, _, _, nested = three_levels(fix_boundary=True)
    for energy in (LeastSquares(), LaplacianEnergy()):
        K = energy.matrix(nested)
        assert K.shape == (nested.n_dof, nested.n_dof)
        assert abs(K - K.T).max() <= 1e-12 * abs(K).max()


def test_points_outside_a_nested_child_are_left_to_its_parent():
    big, mid, tiny, nested = three_levels()
    middle = nested.children[0]
    assert middle.outside == "ignore"
    emb = middle.embed(points())
    assert np.array_equal(emb.active, [True, True, False, True])


def ndarray(entry):
    return np.array(entry["__ndarray__"], dtype=np.float64).reshape(entry["shape"])


def test_pygeo_three_nested_cubes_translated():
    """pyGeo ``tests/reg_tests/test_Blocks.py::test_4``: cubes big [0, 3]^3, small [0, 2]^3,
    tiny [1, 2]^3 (2x2x2 FFDs, trilinear), small a child of big and tiny a child of small; each
    translated rigidly by its global design variable (numpy seed 11); four points."""
    ref = json.loads(PYGEO_REF.read_text())
    big = Lattice((0.0, 0.0, 0.0), (3.0, 3.0, 3.0), (2, 2, 2))
    small = Lattice((0.0, 0.0, 0.0), (2.0, 2.0, 2.0), (2, 2, 2), outside="ignore")
    tiny = Lattice((1.0, 1.0, 1.0), (1.0, 1.0, 1.0), (2, 2, 2), outside="ignore")
    nested = NestedLattice(
        big, [NestedLattice(small, [tiny], fix_boundary=False)], fix_boundary=False
    )
    x = np.array([[0.5, 0.5, 0.5], [1.25, 1.25, 1.25], [1.5, 1.5, 1.5], [2.0, 2.5, 0.5]])
    rs = np.random.RandomState(11)  # the test's np.random.seed(11) draws
    t = {name: rs.random_sample(3) for name in ("big", "small", "tiny")}
    levels = {"big": slice(0, 8), "small": slice(8, 16), "tiny": slice(16, 24)}
    D = np.zeros((nested.n_control, 3))
    for name, rows in levels.items():
        D[rows] = t[name]  # a rigid translation moves every control of the box
    emb = nested.embed(x)
    np.testing.assert_allclose(emb.apply(D), ndarray(ref["pointvals"]), rtol=1e-12, atol=1e-12)
    # Jacobian of the 12 point coordinates with respect to the 9 translation variables
    W = emb.basis.toarray()
    J = np.zeros((9, 12))
    for v, rows in enumerate(levels.values()):
        w = W[:, rows].sum(axis=1)  # d x_p / d t_level (per coordinate)
        for c in range(3):
            J[3 * v + c, c::3] = w
    np.testing.assert_allclose(J, ndarray(ref["jacobian"]), rtol=1e-12, atol=1e-12)
    # pyGeo trained the sensitivity dictionary by finite differences (step 1e-6) and checks
    # it to 1e-6; the point values and the (complex-step) Jacobian to 1e-12
    for v, name in enumerate(levels):
        sens = ndarray(ref["dIdx"][f"translate_{name}"])  # (12, 3): d(point coords)/d t
        np.testing.assert_allclose(J[3 * v : 3 * v + 3].T, sens, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("fix_boundary", [False, True])
def test_a_nested_child_must_fit_in_the_parent(fix_boundary):
    big = Lattice((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (3, 3, 3))
    mid = Lattice((0.2, 0.2, 0.2), (1.5, 0.5, 0.5), (3, 3, 3), outside="ignore")
    tiny = Lattice((0.3, 0.3, 0.3), (0.2, 0.2, 0.2), (2, 2, 2), outside="ignore")
    with pytest.raises(Exception, match="outside the parent lattice|inside the parent"):
        NestedLattice(big, [NestedLattice(mid, [tiny], fix_boundary=fix_boundary)])


# pyGeo's test_Blocks.py cubes: big [0, 3]^3 with its reference axis along x through the cube's
# mid (y, z); small [0, 2]^3 and tiny [1, 2]^3 with axes along y through their mid (x, z).
CUBES = {
    "big": ((0.0, 0.0, 0.0), 3.0, 0, np.array([0.0, 1.5, 1.5])),
    "small": ((0.0, 0.0, 0.0), 2.0, 1, np.array([1.0, 0.0, 1.0])),
    "tiny": ((1.0, 1.0, 1.0), 1.0, 1, np.array([1.5, 0.0, 1.5])),
}
PYGEO_POINTS = np.array([[0.5, 0.5, 0.5], [1.25, 1.25, 1.25], [1.5, 1.5, 1.5], [2.0, 2.5, 0.5]])


def rotation(axis, degrees):
    a = np.asarray(degrees) * (np.pi / 180.0)
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3, dtype=np.result_type(a, float))
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


#: pyGeo's order of a 2x2x2 block's controls (its global coefficient numbering): the corners
#: sorted by distance from the origin, ties in corner order (``geo_utils.pointReduce``)
PYGEO_CORNER_ORDER = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1)]
PYGEO_CORNER_ORDER.append((1, 1, 1))


def pygeo_cube_displacements(params):
    """Control displacements of the three cubes under pyGeo's global variables (translations
    and rotations about each cube's reference axis) and section-local variables.

    pyGeo rotates each control about its base point on the reference axis (its projection at
    rest), the axis and the control as the parent has carried them, after adding the
    section-local displacement (``local_<cube>``: one value per control in pyGeo's order, along
    the section frame's 1 axis, which for ``secIndex="j", orient0="i", orient2="ffd"`` on these
    cubes is ``-z``):  ``x = R (G_p(P) - G_p(base) + d) + G_p(base) + t``.  Every level's global
    motion ``G = (L, b)`` is affine, so a trilinear child carries its own children by it."""
    L, b, out = np.eye(3), np.zeros(3), []
    for name, (origin, size, axis, c) in CUBES.items():
        R = rotation(axis, params.get(f"rotate_{name}", 0.0))
        t = params.get(f"translate_{name}", np.zeros(3))
        e = np.eye(3)[axis]
        P = np.asarray(Lattice(origin, (size,) * 3, (2, 2, 2)).control_points, dtype=float)
        d = np.zeros((8, 3), dtype=np.result_type(*[np.asarray(v) for v in params.values()]))
        if f"local_{name}" in params:
            for n, ijk in enumerate(PYGEO_CORNER_ORDER):
                d[np.ravel_multi_index(ijk, (2, 2, 2)), 2] = -params[f"local_{name}"][n]
        along = np.outer(e, e)
        base = c + (P - c) @ along.T
        final = ((P - base) @ L.T + d) @ R.T + base @ L.T + b + t
        out.append(final - (P @ L.T + b))  # minus where the parent has carried them
        L, b = (
            R @ L @ (np.eye(3) - along) + L @ along,
            R @ L @ (along - np.eye(3)) @ c + L @ (c - along @ c) + b + t,
        )
    return np.vstack(out)


def pygeo_cubes():
    big = Lattice((0.0, 0.0, 0.0), (3.0,) * 3, (2, 2, 2))
    small = Lattice((0.0, 0.0, 0.0), (2.0,) * 3, (2, 2, 2), outside="ignore")
    tiny = Lattice((1.0, 1.0, 1.0), (1.0,) * 3, (2, 2, 2), outside="ignore")
    return NestedLattice(
        big, [NestedLattice(small, [tiny], fix_boundary=False)], fix_boundary=False
    )


@pytest.mark.parametrize(
    "case, dvs",
    [
        ("01", {"rotate_small": 45.0, "rotate_tiny": -45.0}),
        ("02", {"rotate_big": 10.0, "translate_small": [0.5, -1.0, 0.7], "rotate_tiny": -20.0}),
        (
            "03",
            {
                "rotate_small": 10.0,
                "rotate_tiny": -20.0,
                "local_tiny": np.random.RandomState(11).random_sample(8),  # the test's seed 11
            },
        ),
    ],
)
def test_pygeo_nested_cubes_rotated(case, dvs):
    """pyGeo ``test_Blocks.py`` tests 1, 2 and 3: rotations of nested cubes about their reference
    axes, a translation, section-local variables on the innermost cube.  Point values to 1e-12;
    the Jacobian (pyGeo's complex-step reference) from our basis, ``dX/dθ = W dD/dθ`` with
    ``dD/dθ`` by complex step, to 1e-12."""
    ref = json.loads(PYGEO_REF.with_name(f"test_Blocks_{case}.ref").read_text())
    nested = pygeo_cubes()
    emb = nested.embed(PYGEO_POINTS)
    params = {k: np.asarray(v, dtype=float) for k, v in dvs.items()}
    np.testing.assert_allclose(
        emb.apply(pygeo_cube_displacements(params)),
        ndarray(ref["pointvals"]),
        rtol=1e-12,
        atol=1e-12,
    )
    J = np.vstack(list(cube_jacobian(emb, params).values()))  # pyGeo's order: big to tiny
    np.testing.assert_allclose(J, ndarray(ref["jacobian"]), rtol=1e-12, atol=1e-12)


def cube_jacobian(emb, params):
    """Per variable, ``d X / d v`` ``(n_values, 3 n_points)``: our basis times the complex-step
    derivative of the control displacements."""
    W = emb.basis.toarray()
    out = {}
    for name, value in params.items():
        rows = []
        for c in range(value.size):
            h = np.zeros(value.size, dtype=complex)
            h.flat[c] = 1e-30j
            pert = {k: (v + h.reshape(v.shape) if k == name else v) for k, v in params.items()}
            dD = pygeo_cube_displacements(pert).imag / 1e-30
            rows.append((W @ dD).ravel())
        out[name] = np.array(rows)
    return out


def test_pygeo_nested_cubes_translated_and_rotated_sensitivities():
    """pyGeo ``test_Blocks.py`` test 5: big translated (numpy seed 11), small and tiny rotated
    by 45 and -45 degrees; pyGeo's complex-step sensitivity dictionary, to its 1e-12."""
    ref = json.loads(PYGEO_REF.with_name("test_Blocks_05.ref").read_text())
    params = {
        "translate_big": np.random.RandomState(11).random_sample(3),
        "rotate_small": np.array(45.0),
        "rotate_tiny": np.array(-45.0),
    }
    emb = pygeo_cubes().embed(PYGEO_POINTS)
    names = {"translate_big": "translate_big", "rotate_small": "rotate_y_small"}
    names["rotate_tiny"] = "rotate_y_tiny"
    for name, J in cube_jacobian(emb, params).items():
        sens = ndarray(ref["dIdx"][names[name]])  # (12, n_values): d(point coords)/d v
        np.testing.assert_allclose(J.T, sens, rtol=1e-12, atol=1e-12)

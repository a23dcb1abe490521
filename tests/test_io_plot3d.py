"""pyGeo-style Plot3D FFD files: node ordering, round trips, box detection, lattice exchange."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from shapeparam.errors import FileFormatError, InputError
from shapeparam.io import (
    block_from_lattice,
    displacement_from_block,
    lattice_from_block,
    read_lattice,
    read_lattices,
    read_plot3d,
    write_lattice,
    write_plot3d,
)
from shapeparam.lattice.lattice import Lattice


def pygeo_text(blocks, fmt="{: .4e}\t") -> str:
    """Plot3D text in the loop order of pyGeo's write_wing_FFD_file (dim, k, j, i; 80 columns)."""
    out = [f"{len(blocks)}\n"]
    out += ["{}\t{}\t{}\n".format(*b.shape[:3]) for b in blocks]
    for b in blocks:
        ni, nj, nk, _ = b.shape
        for dim in range(3):
            line = ""
            for k in range(nk):
                for j in range(nj):
                    for i in range(ni):
                        line += fmt.format(b[i, j, k, dim])
                        if len(line) + 11 > 80:
                            out.append(line + "\n")
                            line = ""
            if line:
                out.append(line + "\n")
    return "".join(out)


def box_block(origin, lengths, ticks, R=None) -> np.ndarray:
    """Nodes origin + R (a_i, b_j, c_k) of a tensor grid with per-axis ticks in [0, 1]."""
    R = np.eye(3) if R is None else R
    grid = np.stack(np.meshgrid(*ticks, indexing="ij"), axis=-1) * lengths
    return np.asarray(origin) + grid @ np.asarray(R).T


def test_reads_pygeo_written_text_in_fortran_order(tmp_path):
    block = box_block([0, 0, 0], [1.0, 0.2, 2.0], [np.linspace(0, 1, 3)] * 3)
    block[1, 0, 1] = [7.0, 8.0, 9.0]  # one distinguishable node
    path = tmp_path / "ffd.xyz"
    path.write_text(pygeo_text([block]))
    (read,) = read_plot3d(path)
    assert read.shape == (3, 3, 3, 3)
    assert np.allclose(read, block, atol=5e-5 * 9)
    assert read[1, 0, 1].tolist() == [7.0, 8.0, 9.0]


def test_single_block_without_count(tmp_path):
    path = tmp_path / "ffd.xyz"
    x = np.arange(8.0)
    path.write_text("2 2 2\n" + " ".join(map(str, x)) + "\n" + " ".join(["0"] * 16) + "\n")
    (b,) = read_plot3d(path)
    assert b[1, 0, 0, 0] == 1.0 and b[0, 1, 0, 0] == 2.0 and b[0, 0, 1, 0] == 4.0  # i fastest


@st.composite
def block_lists(draw):
    n = draw(st.integers(1, 3))
    shapes = [draw(st.tuples(*[st.integers(1, 4)] * 3)) for _ in range(n)]
    el = st.floats(allow_nan=False, allow_infinity=False, width=64)
    return [draw(arrays(np.float64, (*s, 3), elements=el)) for s in shapes]


@settings(max_examples=40, deadline=None)
@given(blocks=block_lists())
def test_round_trip_is_bit_exact(tmp_path_factory, blocks):
    path = tmp_path_factory.mktemp("p3d") / "ffd.xyz"
    write_plot3d(path, blocks)
    read = read_plot3d(path)
    assert len(read) == len(blocks)
    for a, b in zip(read, blocks, strict=True):
        assert a.tobytes() == b.tobytes()


def test_written_file_has_the_pygeo_layout(tmp_path):
    rng = np.random.default_rng(0)
    blocks = [rng.normal(size=(3, 2, 4, 3)), rng.normal(size=(2, 2, 2, 3))]
    path = tmp_path / "ffd.xyz"
    write_plot3d(path, blocks)
    tokens = path.read_text().split()
    assert tokens[:7] == ["2", "3", "2", "4", "2", "2", "2"]
    values = np.array(tokens[7:], dtype=float)
    first = values[: 3 * 24].reshape(3, 24)  # x, y, z of block 0
    for dim in range(3):
        assert np.array_equal(first[dim], blocks[0][..., dim].ravel(order="F"))


# ------------------------------------------------------------------------------- box detection
rotations = st.integers(0, 2**32 - 1).map(
    lambda s: Rotation.random(random_state=np.random.default_rng(s)).as_matrix()
)


@settings(max_examples=40, deadline=None)
@given(
    R=rotations,
    origin=arrays(np.float64, 3, elements=st.floats(-10, 10)),
    lengths=arrays(np.float64, 3, elements=st.floats(0.1, 5)),
    shape=st.tuples(*[st.integers(2, 6)] * 3),
    cosine=st.booleans(),
)
def test_box_of_a_rotated_block(R, origin, lengths, shape, cosine):
    ticks = [
        (1 - np.cos(np.linspace(0, np.pi, n))) / 2 if cosine else np.linspace(0, 1, n)
        for n in shape
    ]
    box = lattice_from_block(box_block(origin, lengths, ticks, R))
    assert box["shape"] == shape
    assert np.allclose(box["origin"], origin, atol=1e-12)
    assert np.allclose(box["lengths"], lengths, rtol=1e-12)
    assert np.allclose(box["rotation"], R, atol=1e-12)
    for got, want in zip(box["parameters"], ticks, strict=True):
        assert np.allclose(got, want, atol=1e-12)
    assert box["deviation"] < 1e-12


def test_left_handed_block_is_still_a_box():
    block = box_block([0, 0, 0], [1, 2, 3], [np.linspace(0, 1, 3)] * 3, np.diag([1, 1, -1]))
    box = lattice_from_block(block)
    assert np.isclose(np.linalg.det(box["rotation"]), -1)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda b: b.__setitem__((1, 1, 1), b[1, 1, 1] + [0.0, 0.05, 0.0]), r"node \(1, 1, 1\)"),
        (
            lambda b: b.__setitem__((slice(None), slice(None), -1, 0), b[:, :, -1, 0] + 0.3),
            "not orthogonal",
        ),
        (lambda b: b.__setitem__(-1, b[0]), "axis 0 has zero length"),
    ],
)
def test_not_a_box(edit, match):
    block = box_block([0, 0, 0], [1, 1, 1], [np.linspace(0, 1, 3)] * 3)
    edit(block)
    with pytest.raises(InputError, match=f"block 2 is not a regular box.*({match})"):
        lattice_from_block(block, index=2)


def test_non_increasing_ticks():
    block = box_block(
        [0, 0, 0], [1, 1, 1], [np.array([0, 0.7, 0.5, 1.0])] + [np.linspace(0, 1, 2)] * 2
    )
    with pytest.raises(InputError, match="not increasing along axis 0"):
        lattice_from_block(block)


def test_pygeo_precision_box_is_accepted(tmp_path):
    R = Rotation.from_euler("xyz", [3, 20, -40], degrees=True).as_matrix()
    block = box_block(
        [0.1, -2.0, 0.3], [12.0, 3.0, 1.5], [np.linspace(0, 1, n) for n in (8, 3, 2)], R
    )
    path = tmp_path / "wing_ffd.xyz"
    path.write_text(pygeo_text([block]))  # five significant digits
    lat = read_lattice(path)
    assert lat.shape == (8, 3, 2)
    assert np.allclose(lat.lengths, [12.0, 3.0, 1.5], rtol=1e-4)
    assert np.allclose(lat.rotation, R, atol=1e-4)


# ------------------------------------------------------------------------------- lattices
@pytest.mark.parametrize("convention", ["clamped", "blender"])
@pytest.mark.parametrize("shape", [(6, 4, 3), (5, 7)])
def test_lattice_round_trip(tmp_path, convention, shape):
    d = len(shape)
    R = Rotation.from_euler("xyz", [10, 20, 30], degrees=True).as_matrix()
    if d == 2:
        R = Rotation.from_euler("z", 35, degrees=True).as_matrix()[:2, :2]
    lat = Lattice(
        np.arange(1.0, d + 1), np.linspace(2.0, 0.5, d), shape, rotation=R, convention=convention
    )
    path = tmp_path / "lat.xyz"
    write_lattice(path, lat)
    back = read_lattice(path, convention=convention)
    assert back.shape == lat.shape and back.convention == convention
    assert np.allclose(back.origin, lat.origin, atol=1e-13)
    assert np.allclose(back.lengths, lat.lengths, rtol=1e-13)
    assert np.allclose(back.rotation, lat.rotation, atol=1e-13)
    assert np.allclose(back.control_grid, lat.control_grid, atol=1e-13)
    # the same deformation: same basis at random points inside the box
    u = np.random.default_rng(1).random((50, d))
    pts = lat.origin + (u * lat.lengths) @ lat.rotation.T
    assert np.allclose(back.basis(pts).toarray(), lat.basis(pts).toarray(), atol=1e-12)


def test_deformed_lattice_export(tmp_path):
    lat = Lattice([0.0, 0.0, 0.0], [1.0, 2.0, 3.0], (4, 3, 5))
    D = np.random.default_rng(2).normal(size=(lat.n_control, 3)) * 0.1
    path = tmp_path / "deformed.xyz"
    write_lattice(path, lat, D)
    (block,) = read_plot3d(path)
    assert block.shape == (4, 3, 5, 3)
    assert np.array_equal(block, block_from_lattice(lat, D))
    i, j, k = 2, 1, 3  # control (i, j, k) is row (i * n1 + j) * n2 + k of D
    assert np.allclose(block[i, j, k], lat.control_grid[i, j, k] + D[(i * 3 + j) * 5 + k])
    assert np.allclose(displacement_from_block(lat, block), D, atol=1e-15)


def test_multi_block_files(tmp_path):
    a = Lattice([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 3)
    b = Lattice([1.0, 0.0, 0.0], [2.0, 1.0, 1.0], (4, 3, 2))
    path = tmp_path / "two.xyz"
    write_lattice(path, [a, b])
    lats = read_lattices(path)
    assert [lat.shape for lat in lats] == [a.shape, b.shape]
    assert np.allclose(read_lattice(path, block=1).origin, b.origin)
    with pytest.raises(InputError, match="2 blocks"):
        read_lattice(path)
    with pytest.raises(InputError, match="out of range"):
        read_lattice(path, block=2)


def test_deformed_block_is_not_a_lattice(tmp_path):
    lat = Lattice([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 3)
    D = np.zeros((lat.n_control, 3))
    D[13] = [0.0, 0.0, 0.2]  # the centre control
    path = tmp_path / "deformed.xyz"
    write_lattice(path, [Lattice([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 2), lat], [None, D])
    with pytest.raises(FileFormatError, match="block 1 is not a regular box; shapeparam lattices"):
        read_lattices(path)


# ------------------------------------------------------------------------------- malformed
@pytest.mark.parametrize(
    ("text", "match", "line"),
    [
        ("", "empty", None),
        ("0\n", "block count is 0", 1),
        ("x\n", "block count: 'x' is not an integer", 1),
        ("1 2\n", "first line|ends early", 1),
        ("2\n2 2 2\n", "dimensions of 2 blocks need 6", 2),
        ("1\n2 0 2\n", "dimensions \\[2, 0, 2\\]", 2),
        ("1\n2 2.5 2\n", "'2.5' is not an integer", 2),
        ("1\n1 1 1\n0.0 1.0\n", "ends early: block 0", 3),
        ("1\n1 1 1\n0.0 1.0 z\n", "'z' is not a number", 3),
        ("1\n1 1 1\n0.0\nnan\n2.0\n", r"y of node \(0, 0, 0\) is not finite", 4),
        ("1\n1 1 1\n0.0 1.0 2.0\n3.0\n", "unexpected data", 4),
    ],
)
def test_malformed(tmp_path, text, match, line):
    path = tmp_path / "bad.xyz"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=match) as info:
        read_plot3d(path)
    assert info.value.line == line


def test_writer_checks_blocks(tmp_path):
    with pytest.raises(InputError, match="empty"):
        write_plot3d(tmp_path / "a.xyz", [])
    with pytest.raises(InputError, match=r"blocks\[0\]"):
        write_plot3d(tmp_path / "a.xyz", [np.zeros((2, 2, 3))])
    with pytest.raises(InputError, match="non-finite"):
        write_plot3d(tmp_path / "a.xyz", [np.full((1, 1, 1, 3), np.nan)])
    lat = Lattice([0.0, 0.0], [1.0, 1.0], 3)
    with pytest.raises(InputError, match="`D` has 4 entries"):
        block_from_lattice(lat, np.zeros(4))

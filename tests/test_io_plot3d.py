"""pyGeo-style Plot3D FFD files: node ordering, round trips, box detection, lattice exchange."""

from __future__ import annotations

from pathlib import Path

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
    (nodes,) = read_plot3d(path)
    assert lat.control_grid.tobytes() == nodes.tobytes()  # the file's points, not re-placed
    box = lattice_from_block(nodes)  # the box fit stays available as a utility
    assert np.allclose(box["lengths"], [12.0, 3.0, 1.5], rtol=1e-4)
    assert np.allclose(box["rotation"], R, atol=1e-4)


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
    assert back.shape == lat.shape
    assert back.control_grid.tobytes() == lat.control_grid.tobytes()  # bit-identical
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
    assert np.array_equal(read_lattice(path, block=1).control_grid, b.control_grid)
    with pytest.raises(InputError, match="2 blocks"):
        read_lattice(path)
    with pytest.raises(InputError, match="out of range"):
        read_lattice(path, block=2)


def test_a_deformed_block_is_a_curvilinear_lattice(tmp_path):
    lat = Lattice([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 3)
    D = np.zeros((lat.n_control, 3))
    D[13] = [0.0, 0.0, 0.2]  # the centre control
    path = tmp_path / "deformed.xyz"
    write_lattice(path, [Lattice([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 2), lat], [None, D])
    _, curved = read_lattices(path)
    assert np.array_equal(curved.control_points, lat.control_points + D)
    # the rest map of the read lattice is the deformed map of the box lattice
    pts = np.random.default_rng(3).random((40, 3))
    assert np.allclose(curved.evaluate(pts), lat.embed(pts).apply(D), atol=1e-13)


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


# ------------------------------------------------------------------------------- peers, binary
DATA = Path(__file__).parent / "data"


def test_pygeo_swept_wing_box_is_read_on_its_own_points():
    """pyGeo's paper/ffd.xyz (swept, 6x2x8) was refused as 'not orthogonal'; now it is the
    clamped B-spline volume of its nodes, as pyGeo builds it (order min(4, n))."""
    from scipy.interpolate import BSpline

    path = DATA / "pygeo" / "ffd.xyz"
    (nodes,) = read_plot3d(path)
    lat = read_lattice(path)
    assert lat.shape == (6, 2, 8) and lat.degrees == (3, 1, 3)
    assert lat.control_grid.tobytes() == nodes.tobytes()
    u = np.random.default_rng(7).uniform(0, 1 - 1e-12, (200, 3))
    mats = []
    for a, n in enumerate(lat.shape):
        k = min(4, n)  # pyGeo's order; knots as its uniformKnots(N, k)
        knots = np.zeros(n + k)
        knots[-k:] = 1.0
        knots[k - 1 : -k + 1] = np.linspace(0, 1, n - k + 2)
        mats.append(BSpline.design_matrix(u[:, a], knots, k - 1).toarray())
    ref = np.einsum("mi,mj,mk,ijkc->mc", *mats, nodes)
    assert np.abs(lat.evaluate(u) - ref).max() <= 1e-12 * lat.size
    emb = lat.embed(ref)  # Newton inversion of the swept block
    assert np.abs(emb.apply(np.zeros((lat.n_control, 3))) - ref).max() == 0.0
    D = np.zeros((*lat.shape, 3))
    D[:, :, 3, 1] = 0.1  # one spanwise layer
    moved = np.einsum("mi,mj,mk,ijkc->mc", *mats, nodes + D)
    assert np.abs(emb.apply(D.reshape(-1, 3)) - moved).max() <= 1e-12 * lat.size


@pytest.mark.parametrize("binary", [None, "raw", "fortran"])
def test_round_trip_is_bit_identical_in_every_layout(tmp_path, binary):
    rng = np.random.default_rng(8)
    blocks = [
        box_block([0, 0, 0], [1, 2, 3], [np.linspace(0, 1, n) for n in (4, 3, 2)]),
        box_block([1e7, 0, -5], [3e6, 1e6, 2e6], [np.linspace(0, 1, n) for n in (2, 5, 3)]),
    ]
    for b in blocks:  # digits that need all 17 to round-trip
        b += rng.uniform(-1e-3, 1e-3, b.shape) * np.abs(b).max()
    path = tmp_path / "b.xyz"
    write_plot3d(path, blocks, binary=binary)
    back = read_plot3d(path)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(blocks, back))
    path2 = tmp_path / "again.xyz"
    write_plot3d(path2, back, binary=binary)
    assert path2.read_bytes() == path.read_bytes()
    lats = read_lattices(path)
    write_lattice(tmp_path / "lat.xyz", lats, binary=binary)
    assert (tmp_path / "lat.xyz").read_bytes() == path.read_bytes()


def test_pygeo_file_round_trips_bit_identical(tmp_path):
    lat = read_lattice(DATA / "pygeo" / "ffd.xyz")
    for binary in (None, "raw", "fortran"):
        out = tmp_path / f"ffd-{binary}.xyz"
        write_lattice(out, lat, binary=binary)
        assert read_lattice(out).control_grid.tobytes() == lat.control_grid.tobytes()


def test_raw_binary_is_what_numpy_tofile_writes(tmp_path):
    """pyGeo's writeValues(binary=True) is numpy's tofile: int64 counts, float64 values."""
    block = np.random.default_rng(9).normal(size=(3, 2, 2, 3))
    path = tmp_path / "raw.xyz"
    with open(path, "wb") as fh:
        np.array([1], dtype=np.int64).tofile(fh)
        np.array(block.shape[:3], dtype=np.int64).tofile(fh)
        for axis in range(3):
            block[..., axis].flatten(order="F").tofile(fh)
    (back,) = read_plot3d(path)
    assert back.tobytes() == block.tobytes()


def test_bad_binary_files_are_named(tmp_path):
    blocks = [np.zeros((2, 2, 2, 3)) + np.arange(2)[:, None, None, None]]
    good = tmp_path / "g.xyz"
    write_plot3d(good, blocks, binary="raw")
    bad = tmp_path / "short.xyz"
    bad.write_bytes(good.read_bytes()[:-8])
    with pytest.raises(FileFormatError, match=r"short.xyz: the block dimensions \[\(2, 2, 2\)\]"):
        read_plot3d(bad)
    write_plot3d(good, blocks, binary="fortran")
    data = bytearray(good.read_bytes())
    data[16:20] = np.array([3], "<i4").tobytes()  # declare 3x2x2 nodes for 2x2x2 data
    bad.write_bytes(bytes(data))
    with pytest.raises(FileFormatError, match=r"block 0 \(3x2x2 nodes\) needs a record of 288"):
        read_plot3d(bad)


def test_inconsistent_ascii_block_sizes_are_named(tmp_path):
    path = tmp_path / "two.xyz"
    write_plot3d(path, [np.zeros((2, 2, 2, 3)), np.ones((2, 2, 3, 3))])
    lines = path.read_text().splitlines()
    lines[2] = "2 2 2"  # the second block claims fewer nodes than it has
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FileFormatError, match="unexpected data after the last block"):
        read_plot3d(path)


def test_a_folded_block_in_a_file_is_named(tmp_path):
    block = box_block([0, 0, 0], [1, 1, 1], [np.linspace(0, 1, 3)] * 3)
    block[1, 1, 1] = [1.6, 0.5, 0.5]
    path = tmp_path / "folded.xyz"
    write_plot3d(path, [box_block([0, 0, 0], [1, 1, 1], [np.linspace(0, 1, 2)] * 3), block])
    with pytest.raises(FileFormatError, match=r"folded.xyz: block 1: rest lattice cell .*inverted"):
        read_lattices(path)

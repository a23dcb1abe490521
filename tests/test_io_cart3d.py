"""Cart3D .tri: round trips of every variant, independent encodings, malformed files."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from shapeparam.errors import FileFormatError, InputError
from shapeparam.geometry import Geometry
from shapeparam.io import read_tri, write_tri

# every coordinate a geometry accepts (shapeparam.geometry.COORDINATE_LIMIT)
finite = st.floats(-1e50, 1e50, allow_nan=False, allow_infinity=False, width=64)


@st.composite
def triangulations(draw):
    n = draw(st.integers(3, 12))
    m = draw(st.integers(1, 10))
    points = draw(arrays(np.float64, (n, 3), elements=finite))
    faces = draw(arrays(np.int64, (m, 3), elements=st.integers(0, n - 1)))
    comps = draw(st.none() | arrays(np.int64, (m,), elements=st.integers(-(2**31) + 1, 2**31 - 1)))
    return Geometry(points, faces=faces, components=comps)


def fortran_records(endian: str, *payloads: bytes) -> bytes:
    """Independent encoder of Fortran unformatted sequential records (struct based)."""
    e = "<" if endian == "little" else ">"
    return b"".join(
        struct.pack(f"{e}i", len(p)) + p + struct.pack(f"{e}i", len(p)) for p in payloads
    )


@settings(max_examples=40, deadline=None)
@given(g=triangulations())
def test_ascii_round_trip_is_bit_exact(tmp_path_factory, g):
    path = tmp_path_factory.mktemp("tri") / "g.tri"
    write_tri(path, g)
    r = read_tri(path)
    assert r.points.tobytes() == g.points.tobytes()  # also distinguishes -0.0 from 0.0
    assert np.array_equal(r.faces, g.faces)
    if g.components is None:
        assert r.components is None
    else:
        assert np.array_equal(r.components, g.components)


@settings(max_examples=40, deadline=None)
@given(
    g=triangulations(),
    precision=st.sampled_from(["single", "double"]),
    endian=st.sampled_from(["little", "big"]),
)
def test_binary_round_trip(tmp_path_factory, g, precision, endian):
    if precision == "single":  # keep the coordinates representable in float32
        g = g.with_points(np.clip(g.points, -1e38, 1e38))
    path = tmp_path_factory.mktemp("tri") / "g.tri"
    write_tri(path, g, binary=True, precision=precision, endian=endian)
    r = read_tri(path)
    dtype = np.float32 if precision == "single" else np.float64
    assert r.points.tobytes() == g.points.astype(dtype).astype(np.float64).tobytes()
    assert np.array_equal(r.faces, g.faces)
    assert (r.components is None) == (g.components is None)
    if g.components is not None:
        assert np.array_equal(r.components, g.components)
    assert r.metadata["encoding"] == "binary"
    assert (r.metadata["precision"], r.metadata["endian"]) == (precision, endian)


def test_binary_layout_matches_an_independent_encoding(tmp_path):
    pts = np.array([[0.0, 0.5, -1.25], [1.0, 2.0, 3.0], [4.0, -5.0, 6.5]])
    g = Geometry(pts, faces=[[0, 1, 2]], components=[7])
    path = tmp_path / "g.tri"
    write_tri(path, g, binary=True, precision="single", endian="big")
    expected = fortran_records(
        "big",
        struct.pack(">2i", 3, 1),
        struct.pack(">9f", *pts.ravel()),
        struct.pack(">3i", 1, 2, 3),
        struct.pack(">i", 7),
    )
    assert path.read_bytes() == expected


def test_reads_an_independently_encoded_binary_file(tmp_path):
    pts = np.random.default_rng(3).normal(size=(4, 3))
    data = fortran_records(
        "little",
        struct.pack("<2i", 4, 2),
        struct.pack("<12d", *pts.ravel()),
        struct.pack("<6i", 1, 2, 3, 2, 3, 4),
    )
    path = tmp_path / "g.tri"
    path.write_bytes(data)
    g = read_tri(path)
    assert g.points.tobytes() == pts.tobytes()
    assert g.faces.tolist() == [[0, 1, 2], [1, 2, 3]]
    assert g.components is None


def test_reads_a_hand_written_ascii_file(tmp_path):
    path = tmp_path / "two.tri"
    path.write_text(
        "4 2\n0.0 0.0 0.0\n1.0 0.0 0.0\n  1.0   1.0 0.0\n0 1 1e-3\n1 2 3\n1 3 4\n1\n2\n"
    )
    g = read_tri(path)
    assert g.points.tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1e-3]]
    assert g.faces.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert g.components.tolist() == [1, 2]
    assert g.name == "two"


def test_ascii_written_file_is_one_based_one_record_per_line(tmp_path):
    g = Geometry(np.eye(3), faces=[[0, 1, 2], [2, 1, 0]], components=[5, 6])
    path = tmp_path / "g.tri"
    write_tri(path, g)
    lines = path.read_text().splitlines()
    assert lines[0].split() == ["3", "2"]
    assert [float(v) for v in lines[1].split()] == [1.0, 0.0, 0.0]
    assert lines[4:6] == ["1 2 3", "3 2 1"]
    assert lines[6:] == ["5", "6"]


def test_triq_scalars_round_trip(tmp_path):
    g = Geometry(np.eye(3), faces=[[0, 1, 2]])
    scalars = np.array([[0.1, 1.0], [0.2, 2.0], [0.3, 3.0]])
    for binary in (False, True):
        path = tmp_path / f"q{binary}.tri"
        write_tri(path, g, scalars=scalars, binary=binary)
        r = read_tri(path)
        assert r.metadata["scalars"].tobytes() == scalars.tobytes()
        assert r.components.tolist() == [0]  # required before scalars: zeros written


def test_variant_is_kept_by_default(tmp_path):
    g = Geometry(np.eye(3) * 0.1, faces=[[0, 1, 2]])
    first = tmp_path / "a.tri"
    write_tri(first, g, binary=True, precision="single", endian="big")
    again = tmp_path / "b.tri"
    write_tri(again, read_tri(first))
    assert again.read_bytes() == first.read_bytes()


@pytest.mark.parametrize(
    ("text", "match", "line"),
    [
        ("", "empty", None),
        ("   \n\n", "empty", None),
        ("3\n", "header", 1),
        ("3 1 0 9\n", "header", 1),
        ("three 1\n", "'three' is not a valid integer", 1),
        ("0 0\n", "0 vertices", 1),
        ("3 -1\n0 0 0\n1 0 0\n0 1 0\n", "-1 triangles", 1),
        ("3 1\n0 0 0\n1 0 0\n", "ends after 2 of 3 vertices", 3),
        ("3 1\n0 0 0\n1 0\n0 1 0\n1 2 3\n", "vertex 1 has 2 values", 3),
        ("3 1\n0 0 0\n1 0 x\n0 1 0\n1 2 3\n", "vertex 1: 'x' is not a valid number", 3),
        ("3 1\n\n0 0 0\n  \n1 0 x\n0 1 0\n1 2 3\n", "vertex 1: 'x'", 5),  # blank lines count
        ("3 1\n0 0 0\n1 0 nan\n0 1 0\n1 2 3\n", "vertex 1 has a non-finite", 3),
        ("3 1\n0 0 0\n1 0 inf\n0 1 0\n1 2 3\n", "non-finite", 3),
        ("3 1\n0 0 0\n1 0 0\n0 1 0\n", "ends after 0 of 1 triangles", 4),
        ("3 1\n0 0 0\n1 0 0\n0 1 0\n1 2 3 1\n", "must be triangles", 5),
        ("3 1\n0 0 0\n1 0 0\n0 1 0\n1 2\n", "must be triangles", 5),
        ("3 1\n0 0 0\n1 0 0\n0 1 0\n1 2 4\n", "references vertex 4 outside 1..3", 5),
        ("3 1\n0 0 0\n1 0 0\n0 1 0\n0 1 2\n", "references vertex 0 outside", 5),
        ("3 1\n0 0 0\n1 0 0\n0 1 0\n1 2 3.0\n", "'3.0' is not a valid integer", 5),
        ("3 1\n0 0 0\n1 0 0\n0 1 0\n1 2 3\n1 2\n", "component id of triangle 0 has 2", 6),
        ("3 1\n0 0 0\n1 0 0\n0 1 0\n1 2 3\n1\n1\n", "unexpected data", 7),
        ("3 2\n0 0 0\n1 0 0\n0 1 0\n1 2 3\n1 2 3\n1\n", "ends after 1 of 2 component", 7),
        ("3 1 2\n0 0 0\n1 0 0\n0 1 0\n1 2 3\n", "scalars", 5),
        ("3 1 2\n0 0 0\n1 0 0\n0 1 0\n1 2 3\n1\n0 0\n", "ends after 1 of 3 rows", 7),
        ("3 1\n0 0 0\n1 0 0\n0 1\x00 0\n1 2 3\n", "NUL", 4),
    ],
)
def test_malformed_ascii(tmp_path, text, match, line):
    path = tmp_path / "bad.tri"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=match) as info:
        read_tri(path)
    assert info.value.line == line
    assert str(path) in str(info.value)


def _valid_binary(endian="little") -> bytes:
    e = "<" if endian == "little" else ">"
    return fortran_records(
        endian,
        struct.pack(f"{e}2i", 3, 1),
        struct.pack(f"{e}9d", 0, 0, 0, 1, 0, 0, 0, 1, 0),
        struct.pack(f"{e}3i", 1, 2, 3),
        struct.pack(f"{e}i", 4),
    )


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda b: b[:-1], "truncated|declares"),
        (lambda b: b[:10], "declares"),
        (lambda b: b[:16], "ends after the header"),
        (lambda b: b + b"\x01\x02", "truncated record marker"),
        (lambda b: b[:-4] + struct.pack("<i", 5), "does not match"),
        (
            lambda b: b.replace(struct.pack("<3i", 1, 2, 3), struct.pack("<3i", 1, 2, 9)),
            "references vertex 9 outside 1..3",
        ),
        (
            lambda b: b.replace(struct.pack("<d", 1.0), struct.pack("<d", float("nan")), 1),
            "vertex 1 has a non-finite",
        ),
        (
            lambda b: b.replace(struct.pack("<2i", 3, 1), struct.pack("<2i", 4, 1)),
            "vertex record .* 4 vertices",
        ),
        (
            lambda b: b.replace(struct.pack("<2i", 3, 1), struct.pack("<2i", 3, 2)),
            "triangle record",
        ),
        (lambda b: b + fortran_records("little", b"\x00" * 4), "unexpected record 4"),
    ],
)
def test_malformed_binary(tmp_path, mutate, match):
    path = tmp_path / "bad.tri"
    path.write_bytes(mutate(_valid_binary()))
    with pytest.raises(FileFormatError, match=match):
        read_tri(path)


def test_missing_file_is_a_file_format_error(tmp_path):
    with pytest.raises(FileFormatError, match="no such file"):
        read_tri(tmp_path / "nope.tri")


def test_writer_refuses_what_tri_cannot_hold(tmp_path):
    with pytest.raises(InputError, match="3D triangulation"):
        write_tri(tmp_path / "a.tri", Geometry([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    g = Geometry(np.eye(3) * 1e40, faces=[[0, 1, 2]])  # beyond float32
    with pytest.raises(InputError, match="single precision"):
        write_tri(tmp_path / "a.tri", g, binary=True, precision="single")
    with pytest.raises(InputError, match="precision"):
        write_tri(tmp_path / "a.tri", g, binary=True, precision="half")
    with pytest.raises(InputError, match="scalars"):
        write_tri(tmp_path / "a.tri", g, scalars=np.zeros((2, 1)))
    assert not (tmp_path / "a.tri").exists()

"""Fuzz every reader: truncated and corrupted files read cleanly or raise FileFormatError.

Each reader gets a small valid file written by the project, mangled by hypothesis (truncation,
overwritten, inserted and deleted bytes, tokens swapped for nasty ones).  The reader must
either return a result or raise :class:`FileFormatError` — never an IndexError, ValueError,
struct.error, UnicodeDecodeError, MemoryError or anything else from deep inside.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shapeparam.airfoil import naca4
from shapeparam.errors import FileFormatError
from shapeparam.geometry import Geometry
from shapeparam.io import (
    read_geometry,
    read_lattices,
    read_plot3d,
    write_geometry,
    write_lattice,
)
from shapeparam.lattice.lattice import Lattice

NASTY = [
    "nan",
    "inf",
    "-1",
    "0",
    "1e999",
    "x",
    "3.5",
    "99999999999999999999",
    "1 2",
    "\x00",
    "é",
    "",
]


def _surface() -> Geometry:
    pts = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, -1.0]]) * 0.7
    faces = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [5, 2, 1], [5, 3, 2], [5, 4, 3], [5, 1, 4]]
    return Geometry(pts, faces=faces, components=[1, 1, 2, 2, 3, 3, 4, 4], sections={"s": [1, 2]})


def _samples(directory) -> dict[str, tuple[str, bytes]]:
    """name -> (suffix, valid file contents)."""
    g = _surface()
    specs = {
        "tri-ascii": (".tri", {}),
        "tri-single-big": (".tri", {"binary": True, "precision": "single", "endian": "big"}),
        "tri-double": (".tri", {"binary": True, "scalars": np.arange(6.0)}),
        "stl-binary": (".stl", {}),
        "stl-ascii": (".stl", {"ascii": True}),
        "obj": (".obj", {}),
        "off": (".off", {}),
        "ply-binary": (".ply", {}),
        "ply-ascii": (".ply", {"ascii": True}),
        "glb": (".glb", {}),
        "vtu": (".vtu", {"point_data": {"d": np.ones((6, 3))}}),
        "vtk": (".vtk", {}),
        "vtk-ascii": (".vtk", {"binary": False}),
    }
    out = {}
    for name, (suffix, options) in specs.items():
        path = directory / f"{name}{suffix}"
        write_geometry(path, g, **options)
        out[name] = (suffix, path.read_bytes())
    foil = naca4("2412", n=9)
    for layout in ("selig", "lednicer"):
        path = directory / f"{layout}.dat"
        write_geometry(path, foil, layout=layout)
        out[layout] = (".dat", path.read_bytes())
    path = directory / "ffd.xyz"
    write_lattice(
        path,
        [Lattice([0.0, 0.0, 0.0], [1.0, 2.0, 0.5], (3, 2, 2)), Lattice([0.0, 0.0], [1.0, 1.0], 2)],
    )
    out["plot3d"] = (".xyz", path.read_bytes())
    return out


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    return _samples(tmp_path_factory.mktemp("valid"))


def _read(path, name):
    if name == "plot3d":
        read_plot3d(path)
        return read_lattices(path)
    return read_geometry(path)


@st.composite
def mangled(draw, data: bytes, text: bool):
    kind = draw(
        st.sampled_from(
            ["truncate", "overwrite", "insert", "delete", "token"]
            if text
            else ["truncate", "overwrite", "insert", "delete"]
        )
    )
    n = len(data)
    if kind == "truncate":
        return data[: draw(st.integers(0, n - 1))]
    if kind == "overwrite":
        out = bytearray(data)
        for _ in range(draw(st.integers(1, 4))):
            out[draw(st.integers(0, n - 1))] = draw(st.integers(0, 255))
        return bytes(out)
    if kind == "insert":
        at = draw(st.integers(0, n))
        return data[:at] + draw(st.binary(min_size=1, max_size=8)) + data[at:]
    if kind == "delete":
        at = draw(st.integers(0, n - 1))
        return data[:at] + data[at + draw(st.integers(1, 16)) :]
    tokens = re.split(rb"(\s+)", data)
    words = [i for i, t in enumerate(tokens) if t.strip()]
    i = draw(st.sampled_from(words))
    tokens[i] = draw(st.sampled_from(NASTY)).encode()
    return b"".join(tokens)


NAMES = [
    "tri-ascii",
    "tri-single-big",
    "tri-double",
    "stl-binary",
    "stl-ascii",
    "obj",
    "off",
    "ply-binary",
    "ply-ascii",
    "glb",
    "vtu",
    "vtk",
    "vtk-ascii",
    "selig",
    "lednicer",
    "plot3d",
]
TEXT = {
    "tri-ascii",
    "stl-ascii",
    "obj",
    "off",
    "ply-ascii",
    "vtk-ascii",
    "selig",
    "lednicer",
    "plot3d",
    "vtu",
}


@pytest.mark.parametrize("name", NAMES)
def test_valid_samples_read(tmp_path, samples, name):
    suffix, data = samples[name]
    path = tmp_path / f"ok{suffix}"
    path.write_bytes(data)
    assert _read(path, name)


@pytest.mark.parametrize("name", NAMES)
def test_mangled_files_fail_cleanly(tmp_path_factory, samples, name):
    suffix, data = samples[name]
    directory = tmp_path_factory.mktemp("fuzz")
    path = directory / f"f{suffix}"

    @settings(
        max_examples=60,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture],
    )
    @given(blob=mangled(data, name in TEXT))
    def check(blob):
        path.write_bytes(blob)
        try:
            _read(path, name)
        except FileFormatError as exc:
            assert str(path) in str(exc)

    check()

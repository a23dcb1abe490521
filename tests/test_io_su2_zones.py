"""Multi-zone SU2 meshes (``NZONE``/``IZONE``): read, write, rewrite keeping every other byte."""

from __future__ import annotations

import numpy as np
import pytest

from shapeparam.errors import FileFormatError
from shapeparam.io.su2 import read_su2, read_su2_zones, write_su2, write_su2_zones
from shapeparam.volume.build import structured_hex_mesh
from shapeparam.volume.quality import mesh_quality


def _box(n, origin):
    axes = [np.linspace(0, 1, k) for k in n]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1) + np.asarray(origin, float)
    return structured_hex_mesh(g)


def test_zones_round_trip_with_their_markers(tmp_path):
    zones = [_box((3, 3, 2), (0, 0, 0)), _box((4, 2, 3), (2, 0, 0))]
    out = write_su2_zones(tmp_path / "two.su2", zones)
    text = out.read_text()
    assert text.startswith("NZONE= 2\nIZONE= 1\n") and "\nIZONE= 2\n" in text
    back = read_su2_zones(out)
    assert len(back) == 2
    for z, b in zip(zones, back):
        np.testing.assert_array_equal(b.points, z.points)
        np.testing.assert_array_equal(b.cells[0].connectivity, z.cells[0].connectivity)
        assert sorted(b.markers) == sorted(z.markers)
        for name in z.markers:
            np.testing.assert_array_equal(
                b.markers[name][0].connectivity, z.markers[name][0].connectivity
            )
        assert mesh_quality(b).total_volume == pytest.approx(mesh_quality(z).total_volume)
    # a single-zone file is a list of one
    write_su2(tmp_path / "one.su2", zones[0])
    assert len(read_su2_zones(tmp_path / "one.su2")) == 1
    # the single-zone reader says where to go (the first IZONE line)
    with pytest.raises(FileFormatError, match=r":2: a multi-zone SU2 mesh.*read_su2_zones"):
        read_su2(out)


def test_rewriting_zones_changes_only_their_coordinates(tmp_path):
    src = write_su2_zones(
        tmp_path / "in.su2", [_box((3, 2, 2), (0, 0, 0)), _box((2, 3, 2), (5, 0, 0))]
    )
    raw = b"% two zones\r\n" + src.read_bytes().replace(b"\n", b"\r\n")
    src.write_bytes(raw)
    zones = read_su2_zones(src)
    moved = [z.with_points(z.points * (k + 2.0)) for k, z in enumerate(zones)]
    out = write_su2_zones(tmp_path / "out.su2", moved)
    a, b = raw.splitlines(keepends=True), out.read_bytes().splitlines(keepends=True)
    assert len(a) == len(b)
    pl = set(zones[0].extra["point_lines"]) | set(zones[1].extra["point_lines"])
    assert len(pl) == zones[0].n_points + zones[1].n_points
    for i, (x, y) in enumerate(zip(a, b)):
        if i in pl:
            assert x.split()[3:] == y.split()[3:] and y.endswith(b"\r\n")
        else:
            assert x == y, f"line {i + 1} changed"
    for m, r in zip(moved, read_su2_zones(out)):
        np.testing.assert_array_equal(r.points, m.points)
    assert src.read_bytes() == raw  # the input is never overwritten


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda s: s.replace("IZONE= 2", "IZONE= 3"), r"IZONE= 3 where zone 2 was expected"),
        (lambda s: s.replace("NZONE= 2", "NZONE= 3"), r":1: multi-zone: NZONE= 3 but 2 IZONE"),
        (lambda s: s[: s.index("IZONE= 2")] + "IZONE= 2\nNDIME= 3\n", r"zone 2: no NELEM="),
    ],
)
def test_bad_zones_are_named(tmp_path, edit, match):
    good = write_su2_zones(tmp_path / "g.su2", [_box((2, 2, 2), (0, 0, 0))] * 2).read_text()
    bad = tmp_path / "bad.su2"
    bad.write_text(edit(good))
    with pytest.raises(FileFormatError, match=match):
        read_su2_zones(bad)

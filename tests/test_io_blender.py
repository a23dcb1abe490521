"""Blender lattices: Blender's own deformation of a point cloud reproduced (Blender computes in
float32, so to its precision), and the .blend reader where bpy is installed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from shapeparam.errors import InputError
from shapeparam.io.blender_lattice import lattice_from_blender, read_blend_lattice

DATA = Path(__file__).parent / "data" / "blender"
#: Blender's lattice modifier works in single precision
FLOAT32_RTOL = 1e-6


def golden():
    d = json.loads((DATA / "blender_lattice.json").read_text())
    lat, D = lattice_from_blender(
        d["points_uvw"], d["interpolation"], d["matrix_world"], d["co"], d["co_deform"]
    )
    return d, lat, D


def test_blenders_own_lattice_modifier_output_is_reproduced():
    """Blender 5.0.1: a 4x3x2 lattice (B-spline, Catmull-Rom, cardinal), rotated, scaled,
    its points moved; 60 points, some outside (extrapolated), deformed by the modifier."""
    d, lat, D = golden()
    assert [b.kind for b in lat.bases] == [
        "blender-bspline",
        "blender-catmull-rom",
        "blender-cardinal",
    ]
    rest, ref = np.array(d["mesh_rest"]), np.array(d["mesh_deformed"])
    out = lat.embed(rest).apply(D)
    scale = np.abs(ref).max()
    assert np.abs(out - ref).max() <= FLOAT32_RTOL * scale
    assert np.abs(ref - rest).max() > 0.1  # a real deformation, not the identity


def test_the_blend_file_reads_the_same_lattice():
    pytest.importorskip("bpy", reason="the optional extra shapeparam[blender] is not installed")
    _, lat, D = golden()
    lat2, D2 = read_blend_lattice(DATA / "lattice.blend")
    assert np.allclose(lat2.control_grid, lat.control_grid, atol=1e-6)
    assert np.allclose(D2, D, atol=1e-6)


def test_without_bpy_the_error_names_the_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "bpy", None)
    with pytest.raises(ImportError, match=r"shapeparam\[blender\]"):
        read_blend_lattice(DATA / "lattice.blend")


def test_bad_blender_data_is_named():
    d, _, _ = golden()
    with pytest.raises(InputError, match="interpolation_type_v 'KEY_SPLINE'"):
        lattice_from_blender(
            d["points_uvw"], ["KEY_LINEAR", "KEY_SPLINE", "KEY_LINEAR"], d["matrix_world"], d["co"]
        )
    with pytest.raises(InputError, match=r"`co` must be \(24, 3\)"):
        lattice_from_blender(d["points_uvw"], d["interpolation"], d["matrix_world"], d["co"][:5])

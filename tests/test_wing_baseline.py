"""The baseline wing: closed, watertight, outward, section loops where they should be."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st

from shapeparam.airfoil import naca4_surface
from shapeparam.errors import InputError
from shapeparam.wing.baseline import section_loop, straight_wing, write_surface


def _naca_area(code: str) -> float:
    """Area of the closed-TE NACA section by a fine trapezoid rule (independent of the loop)."""
    x = 0.5 * (1 - np.cos(np.linspace(0, np.pi, 20001)))
    up, lo = naca4_surface(code, x, closed_te=True)
    return float(np.trapezoid(up[:, 1] - lo[:, 1], x))


def test_default_size_matches_the_paper():
    wing = straight_wing()
    assert wing.n_points == 8500
    assert len(wing.sections) == 85


@given(
    n_span=st.integers(2, 12),
    half=st.integers(4, 20),
    code=st.sampled_from(["0012", "2412", "0008"]),
)
def test_any_resolution_is_closed_watertight_and_outward(n_span, half, code):
    wing = straight_wing(code, n_span=n_span, n_chord=2 * half, semispan=3.0, chord=0.7)
    mesh = trimesh.Trimesh(wing.points, wing.faces, process=False)
    assert wing.n_points == n_span * 2 * half
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # outward normals
    # Euler characteristic of a sphere: V - E + F = 2
    assert wing.n_points - len(wing.edges) + len(wing.faces) == 2


def test_volume_converges_to_section_area_times_span():
    exact = _naca_area("0012") * 4.0
    errors = []
    for half in (10, 20, 40):
        wing = straight_wing(n_span=3, n_chord=2 * half, semispan=4.0)
        vol = trimesh.Trimesh(wing.points, wing.faces, process=False).volume
        errors.append(abs(vol - exact) / exact)
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 2e-3


def test_section_loops_lie_on_their_stations():
    wing = straight_wing("2412", n_span=7, n_chord=30, semispan=2.0, chord=1.5)
    meta = wing.metadata
    le, te = meta["leading_edge"], meta["trailing_edge"]
    for k, y in enumerate(meta["span_stations"]):
        loop = wing.sections[f"station-{k}"]
        P = wing.points[loop]
        assert np.all(P[:, 1] == y)
        np.testing.assert_array_equal(P[le], [0.0, y, 0.0])
        np.testing.assert_array_equal(P[te], [1.5, y, 0.0])
    # every vertex is in exactly one loop
    allv = np.sort(np.concatenate(list(wing.sections.values())))
    np.testing.assert_array_equal(allv, np.arange(wing.n_points))


def test_symmetric_loop_pairs_upper_and_lower_vertices():
    """Loop vertex i and 2m - i are mirror images for a symmetric section (the cap ladder)."""
    loop = section_loop("0012", 40)
    m = 20
    i = np.arange(1, m)
    np.testing.assert_array_equal(loop[i, 0], loop[2 * m - i, 0])
    np.testing.assert_array_equal(loop[i, 1], -loop[2 * m - i, 1])
    assert (loop[i, 1] > 0).all()


def test_caps_face_out_along_span():
    wing = straight_wing(n_span=4, n_chord=20, semispan=2.0)
    mesh = trimesh.Trimesh(wing.points, wing.faces, process=False)
    c = mesh.triangles_center
    n = mesh.face_normals
    np.testing.assert_allclose(
        n[c[:, 1] == 0.0], [[0, -1, 0]] * int((c[:, 1] == 0).sum()), atol=1e-12
    )
    np.testing.assert_allclose(
        n[c[:, 1] == 2.0], [[0, 1, 0]] * int((c[:, 1] == 2).sum()), atol=1e-12
    )


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl"])
def test_write_surface_round_trip(tmp_path, suffix):
    wing = straight_wing(n_span=4, n_chord=12)
    path = write_surface(wing, tmp_path / f"wing{suffix}")
    mesh = trimesh.load(path, process=suffix == ".stl")
    if suffix == ".stl":  # STL stores triangles; compare the vertex set
        assert len(mesh.faces) == len(wing.faces)
        np.testing.assert_allclose(
            np.unique(mesh.vertices.round(6), axis=0),
            np.unique(wing.points.round(6), axis=0),
            atol=1e-6,
        )
    else:
        np.testing.assert_allclose(mesh.vertices, wing.points, atol=1e-12)
        np.testing.assert_array_equal(mesh.faces, wing.faces)


def test_bad_inputs_name_the_argument(tmp_path):
    with pytest.raises(InputError, match="n_chord"):
        straight_wing(n_chord=11)
    with pytest.raises(InputError, match="semispan"):
        straight_wing(semispan=-1)
    with pytest.raises(InputError, match="n_span"):
        straight_wing(n_span=1)
    with pytest.raises(InputError, match="format"):
        write_surface(straight_wing(n_span=2, n_chord=8), tmp_path / "w.xyz")

"""CAD in and out: B-spline faces, tessellation, pole transfer, watertight refit, STEP/IGES files.

OpenCASCADE itself is the independent reference: its own surface evaluation, its shape checker
and its readers check what the numpy side computes and what the writers write.
"""

from __future__ import annotations

import os
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shapeparam.errors import FileFormatError, InputError

if os.environ.get("CI") == "true":  # CI installs the cad extra: a missing one is a failure
    import OCP  # noqa: F401
else:
    pytest.importorskip("OCP", reason="needs the cad extra: pip install 'shapeparam[cad]'")

from shapeparam.cad._ocp import ocp
from shapeparam.cad.loft import naca_loft_wing
from shapeparam.cad.model import read_cad
from shapeparam.cad.refit import refit
from shapeparam.cad.surface import BSplineSurface, fit_surface
from shapeparam.cad.tessellate import tessellate
from shapeparam.cad.transfer import pole_transfer
from shapeparam.cad.write import check_shape, write_cad

DATA = Path(__file__).parent / "data" / "cad"
SAMPLE = DATA / "red_cube_blue_cylinder.step"


@cache
def wing(n_sections: int = 4):
    return naca_loft_wing("0012", n_sections=n_sections, semispan=2.0, n_points=21)


@cache
def sample():
    return read_cad(SAMPLE)


def bend(P):
    """A smooth nonlinear deformation: spanwise bending and a chordwise bump."""
    P = np.asarray(P, dtype=np.float64)
    out = P.copy()
    out[:, 2] += 0.05 * P[:, 1] ** 2 + 0.02 * np.sin(np.pi * P[:, 0]) * P[:, 1]
    out[:, 0] += 0.1 * P[:, 1] * np.cos(P[:, 1])
    return out


def occ_value(face, u, v):
    s = ocp().BRep_Tool.Surface_s(face.shape)
    return np.array(
        [[s.Value(a, b).X(), s.Value(a, b).Y(), s.Value(a, b).Z()] for a, b in zip(u, v)]
    )


# ------------------------------------------------------------------ reading and surfaces
@pytest.mark.parametrize("which", ["wing", "sample"])
def test_numpy_surface_evaluation_equals_opencascade(which):
    model = wing() if which == "wing" else sample()
    rng = np.random.default_rng(3)
    for face in model.faces:
        u0, u1, v0, v1 = face.uv_bounds
        u, v = rng.uniform(u0, u1, 25), rng.uniform(v0, v1, 25)
        np.testing.assert_allclose(
            face.surface.evaluate(u, v),
            occ_value(face, u, v),
            atol=1e-12 * max(1.0, np.abs(face.surface.poles).max()),
        )
        grid = face.surface.evaluate_grid(u[:5], v[:7])
        np.testing.assert_allclose(
            grid[2, 3],
            face.surface.evaluate([u[2]], [v[3]])[0],
            atol=1e-14 * max(1.0, np.abs(face.surface.poles).max()),
        )


def test_lofted_wing_has_twenty_faces_and_shared_edges():
    m = naca_loft_wing(n_sections=11, n_points=11)
    s = m.summary()
    assert s["faces"] == 20
    # every edge but the root and tip section curves is shared by two faces
    assert s["shared_edges"] == s["edges"] - 4
    assert check_shape(m.shape)


def test_sample_step_reads_with_its_faces():
    m = sample()
    assert len(m.faces) == 9  # six cube faces, the cylinder's side and its two ends
    assert any(f.surface.weights is not None for f in m.faces)  # the cylinder is rational
    assert check_shape(m.shape)
    lo, hi = m.bounding_box()
    assert np.all(lo <= [-10, 0, 0]) and np.all(hi >= [15, 10, 10])


@settings(max_examples=20, deadline=None)
@given(st.integers(1, 3), st.integers(1, 3), st.integers(0, 3), st.integers(0, 3))
def test_fit_reproduces_a_surface_of_its_own_space(pu, pv, iu, iv):
    rng = np.random.default_rng(pu * 100 + pv * 10 + iu + 7 * iv)
    ku = np.r_[[0.0] * (pu + 1), np.sort(rng.uniform(0.1, 0.9, iu)), [1.0] * (pu + 1)]
    kv = np.r_[[0.0] * (pv + 1), np.sort(rng.uniform(0.1, 0.9, iv)), [1.0] * (pv + 1)]
    P = rng.normal(size=(len(ku) - pu - 1, len(kv) - pv - 1, 3))
    s = BSplineSurface(P, ku, kv, pu, pv)
    u, v = np.linspace(0, 1, 31), np.linspace(0, 1, 29)
    fit = fit_surface(u, v, s.evaluate_grid(u, v), ku, kv, pu, pv)
    np.testing.assert_allclose(fit.poles, P, atol=1e-9)


# ------------------------------------------------------------------ tessellation
def test_tessellation_vertices_lie_on_their_face_at_their_uv():
    m = sample()
    g = tessellate(m, 1e-4)
    fid, uv = g.metadata["cad_face"], g.metadata["cad_uv"]
    assert fid.shape == (g.points.shape[0],) and uv.shape == (g.points.shape[0], 2)
    for f in m.faces:
        sel = fid == f.index
        np.testing.assert_allclose(
            f.surface.evaluate(uv[sel, 0], uv[sel, 1]), g.points[sel], atol=1e-9
        )
    # two closed solids: every edge of the triangulation is shared by exactly two triangles
    E = np.sort(np.concatenate([g.faces[:, [0, 1]], g.faces[:, [1, 2]], g.faces[:, [2, 0]]]), 1)
    _, counts = np.unique(E, axis=0, return_counts=True)
    assert np.all(counts == 2)


def test_tessellation_refuses_a_bad_tolerance():
    with pytest.raises(InputError, match="tolerance"):
        tessellate(sample(), 0.0)


# ------------------------------------------------------------------ pole transfer
def test_pole_transfer_is_exact_for_affine_maps():
    A = np.array([[1.0, 0.2, 0.0], [0.0, 0.9, 0.1], [0.05, 0.0, 1.1]])
    b = np.array([0.3, -0.1, 0.2])
    for m in (wing(), sample()):
        d = pole_transfer(m, lambda P: np.asarray(P) @ A.T + b)
        rep = d.report()
        size = float(
            np.ptp(np.concatenate([f.surface.poles.reshape(-1, 3) for f in m.faces]), axis=0).max()
        )
        assert rep["max_deviation"] <= 1e-12 * size
        # the gaps are the file's own (its pcurves meet within its tolerance), mapped by A
        own = pole_transfer(m, lambda P: np.asarray(P)).report()["max_gap"]
        assert rep["max_gap"] <= own * np.linalg.norm(A, 2) + 1e-12 * size
        assert check_shape(d.to_shape())


def test_pole_transfer_misses_a_nonlinear_deformation():
    rep = pole_transfer(wing(), bend).report()
    assert rep["max_deviation"] > 1e-4  # the paper's caveat, measured
    assert rep["max_gap"] < 1e-12  # shared boundary poles move together


# ------------------------------------------------------------------ refit
@pytest.mark.parametrize("tol", [1e-3, 1e-5])
def test_refit_is_within_tolerance_and_watertight(tol):
    d = refit(wing(), bend, tol)
    rep = d.report(n=31)
    assert d.info["converged"]
    assert rep["max_deviation"] <= tol
    assert rep["max_gap"] <= 1e-12
    assert check_shape(d.to_shape())


def test_refit_inserts_knots_where_needed():
    loose = refit(wing(), bend, 1e-2)
    tight = refit(wing(), bend, 1e-6)
    assert tight.info["knots_inserted"] > loose.info["knots_inserted"]
    assert tight.report()["poles"] > loose.report()["poles"]
    assert tight.report()["max_deviation"] <= 1e-6


def test_refit_of_trimmed_faces_made_elsewhere():
    m = sample()
    f = lambda P: np.asarray(P) + 0.002 * np.asarray(P)[:, [0]] ** 2 * [0, 0, 1]
    d = refit(m, f, 1e-6)
    rep = d.report()
    assert rep["max_deviation"] <= 1e-6
    assert rep["max_gap"] <= 1e-6  # trimmed planar faces: fitted edges, gap measured
    assert check_shape(d.to_shape())


def test_faces_outside_the_lattice_are_named():
    import shapeparam as sp
    from shapeparam.errors import EmbeddingError

    m = wing()
    g = tessellate(m, 1e-3)
    lo, hi = g.points.min(axis=0), g.points.max(axis=0)
    half = hi.copy()
    half[1] = lo[1] + 0.5 * (hi[1] - lo[1])  # a lattice around the inner half of the span only
    model = sp.ShapeModel(g, sp.Lattice(lo - 0.1, half - lo + 0.2, (4, 4, 3), outside="ignore"))
    strict = sp.Lattice(lo - 0.1, half - lo + 0.2, (4, 4, 3))

    def deform(P):
        return strict.deform(P, model.D)

    with pytest.raises(EmbeddingError, match="face"):
        refit(m, deform, 1e-3)
    with pytest.raises(EmbeddingError, match="poles"):
        pole_transfer(m, deform)


def test_refit_refuses_bad_arguments():
    with pytest.raises(InputError, match="tolerance"):
        refit(wing(), bend, -1.0)
    with pytest.raises(InputError, match="deformation"):
        refit(wing(), 3.0, 1e-3)


# ------------------------------------------------------------------ writing
@pytest.mark.parametrize("suffix", [".step", ".iges"])
def test_written_model_reads_back_valid_with_the_same_topology(tmp_path, suffix):
    m = wing()
    d = refit(m, bend, 1e-5)
    path = write_cad(d, tmp_path / f"w{suffix}")
    back = read_cad(path)
    assert len(back.faces) == len(m.faces)
    assert len(back.edges) == len(m.edges)
    assert len(back.shared_edges) == len(m.shared_edges)
    assert check_shape(back.shape)
    # the surfaces read back are the refitted ones
    rng = np.random.default_rng(0)
    for new in d.surfaces:
        u0, u1, v0, v1 = new.bounds
        u, v = rng.uniform(u0, u1, 10), rng.uniform(v0, v1, 10)
        pts = new.evaluate(u, v)
        dist = [
            min(np.linalg.norm(f.surface.evaluate(u, v) - pts, axis=1).max() for f in back.faces)
        ]
        assert min(dist) < 1e-6


def test_write_is_whole_or_absent_and_never_overwrites_the_input(tmp_path):
    src = tmp_path / "in.step"
    src.write_bytes(SAMPLE.read_bytes())
    m = read_cad(src)
    with pytest.raises(FileFormatError, match="input"):
        write_cad(m, src)
    assert src.read_bytes() == SAMPLE.read_bytes()
    # a quadratic deformation of trimmed planes by pole transfer breaks the shape: refused whole
    bad = pole_transfer(m, lambda P: np.asarray(P) + 0.01 * np.asarray(P)[:, [0]] ** 2 * [0, 0, 1])
    with pytest.raises(InputError, match="leave edge"):
        write_cad(bad, tmp_path / "bad.step")
    assert not (tmp_path / "bad.step").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    with pytest.raises(FileFormatError, match="suffix"):
        write_cad(m, tmp_path / "out.stl")


@pytest.mark.parametrize("case", ["missing", "suffix", "directory", "garbage", "empty"])
def test_bad_cad_files_are_named(tmp_path, case):
    path = {
        "missing": tmp_path / "nope.step",
        "suffix": tmp_path / "x.stl",
        "directory": tmp_path / "dir.step",
        "garbage": tmp_path / "g.step",
        "empty": tmp_path / "e.iges",
    }[case]
    if case == "directory":
        path.mkdir()
    elif case == "garbage":
        path.write_text("ISO-10303-21;\nthis is not STEP\n")
    elif case == "empty":
        path.write_text("")
    elif case == "suffix":
        path.write_text("solid x\nendsolid x\n")
    with pytest.raises(FileFormatError) as info:
        read_cad(path)
    assert str(path) in str(info.value)


# ------------------------------------------------------------------ the whole loop
def test_sample_parameterized_deformed_and_written_back(tmp_path):
    import shapeparam as sp

    m = sample()
    g = tessellate(m, 2e-4)
    lo, hi = g.points.min(axis=0), g.points.max(axis=0)
    pad = 0.2 * (hi - lo)
    model = sp.ShapeModel(g, sp.Lattice(lo - pad, hi - lo + 2 * pad, (5, 4, 4)), energy="laplacian")
    top = int(np.argmax(g.points[:, 2] - 0.1 * np.abs(g.points[:, 0])))
    model.add(sp.PilotPoint(top, components="z"), name="top")
    res = model.solve({"top": g.points[top, 2] + 0.5})
    assert res.max_residual < 1e-9
    d = refit(m, model, 1e-4)
    rep = d.report()
    assert rep["max_deviation"] <= 1e-4 and rep["max_gap"] <= 1e-4
    out = write_cad(d, tmp_path / "deformed.step")
    back = read_cad(out)
    assert len(back.faces) == len(m.faces) and check_shape(back.shape)
    # the pilot point's vertex lies on the written CAD at its (u, v)
    f = int(g.metadata["cad_face"][top])
    u, v = g.metadata["cad_uv"][top]
    np.testing.assert_allclose(d.surfaces[f].evaluate([u], [v])[0], res.points[top], atol=1e-4)


def test_study_case_meets_the_refit_target():
    from shapeparam.demos.cad import run_case

    case, extra = run_case((4, 6, 3), 11, tolerance=1e-4)
    assert extra["max_residual"] < 1e-9
    assert case.refit["max_deviation"] <= 1e-4  # chord 1
    assert case.refit["max_gap"] <= 1e-6
    assert case.transfer["max_deviation"] > case.refit["max_deviation"]
    assert len(extra["wing"].faces) == 20


# ------------------------------------------------------------------ the command line
CASE = """
version = 1
geometry = "model.step"

[deformer]
name = "lattice"
shape = [5, 4, 4]
padding = 0.2

[energy]
name = "laplacian"

[[parameter]]
name = "corner"
kind = "pilot-point"
at = [-10.0, 10.0, 10.0]
components = "z"
target = 11.0
"""


def test_cli_inspect_and_deform_cad(tmp_path):
    import json

    from shapeparam.cli import main

    step = tmp_path / "model.step"
    step.write_bytes(SAMPLE.read_bytes())
    (tmp_path / "case.toml").write_text(CASE)
    out = tmp_path / "deformed.step"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["inspect", str(step), "--json"])
    assert rc == 0
    info = json.loads(buf.getvalue())
    assert info["cad"]["faces"] == 9 and info["faces"] > 0
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(
            ["deform", str(tmp_path / "case.toml"), "--cad", str(step), "-o", str(out), "--json"]
        )
    assert rc == 0, buf.getvalue()
    doc = json.loads(buf.getvalue())
    assert doc["cad"]["max_deviation"] <= 1e-4 * 25 and doc["cad"]["faces"] == 9
    back = read_cad(out)
    assert len(back.faces) == 9 and check_shape(back.shape)
    assert step.read_bytes() == SAMPLE.read_bytes()  # the input is untouched
    # the moved corner: the CAD vertex nearest (-10, 10, 10) went up by one
    pts = np.concatenate([f.surface.poles.reshape(-1, 3) for f in back.faces])
    assert np.min(np.linalg.norm(pts - [-10.0, 10.0, 11.0], axis=1)) < 1e-3
    # a surface output with --cad is refused before anything is written
    with contextlib.redirect_stdout(io.StringIO()):
        rc = main(
            [
                "deform",
                str(tmp_path / "case.toml"),
                "--cad",
                str(step),
                "-o",
                str(tmp_path / "x.stl"),
            ]
        )
    assert rc != 0 and not (tmp_path / "x.stl").exists()

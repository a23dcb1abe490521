"""The bad-input catalogue (issue 11, items 7 and 8).

Every wrong, impossible or hostile input gets a clear answer: a :class:`ShapeParamError`
subclass whose message names the culprit, and nothing changed or written.  One parametrized
table per family — API calls, geometry files, outputs, signals — plus hypothesis invariants of
the solve.  ``docs/reliability.md`` describes the promises these tests hold.
"""

from __future__ import annotations

import math
import os
import signal
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.errors import (
    EmbeddingError,
    FileFormatError,
    InputError,
    ShapeParamError,
    SolveError,
)
from shapeparam.io import atomic_write, read_airfoil, read_geometry, write_airfoil


def foil_model(**kw):
    foil = sp.airfoil.naca4("0012", n=61)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), **kw)
    le = model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    top = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    return model, le, top


# ------------------------------------------------------------------------------ API calls
def _second_model(model, le, top):
    other, _, _ = foil_model()
    other.add(top)  # would rebind the first model's parameter


def _no_parameters(model, le, top):
    foil = model.geometry
    sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4))).sensitivities()


def _nan_vjp(model, le, top):
    g = np.ones_like(model.points)
    g[7, 1] = np.nan
    model.vjp(g)


API_CASES = [
    # (id, call, error class, message fragment)
    ("max_iter<1", lambda m, le, t: foil_model(max_iter=-5), InputError, "`max_iter`"),
    ("tol nan", lambda m, le, t: foil_model(tol=float("nan")), InputError, "`tol`"),
    ("tol<0", lambda m, le, t: m.solve(tol=-1.0), InputError, "`tol`"),
    ("max_iter bool", lambda m, le, t: m.solve(max_iter=True), InputError, "`max_iter`"),
    ("solver name", lambda m, le, t: foil_model(solver="qr"), InputError, "'qr'"),
    ("second model", _second_model, InputError, "belongs to another model"),
    ("no parameters", _no_parameters, InputError, "no shape parameters"),
    ("vjp nan", _nan_vjp, InputError, "not finite at vertex 7"),
    ("vjp shape", lambda m, le, t: m.vjp(np.ones(3)), InputError, "`dJ_dT` must have shape"),
    ("nan target", lambda m, le, t: m.solve({t: float("nan")}), InputError, ""),
    ("unknown name", lambda m, le, t: m.solve({"topp": 0.1}), InputError, "'topp'"),
    ("wrong size", lambda m, le, t: m.solve({le: [0.0, 0.0, 0.0]}), InputError, ""),
    ("absurd target", lambda m, le, t: m.solve({t: 1e300}), SolveError, ""),
    ("huge geometry", lambda m, le, t: sp.Geometry(np.eye(3)[:, :2] * 1e60), InputError, "beyond"),
    (
        "outside box",
        lambda m, le, t: sp.Lattice([0, 0], [0.1, 0.1], (3, 3)).embed(np.array([[0.5, 0.5]])),
        EmbeddingError,
        "",
    ),
]


@pytest.mark.parametrize(
    ("call", "error", "fragment"), [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES]
)
def test_api_bad_input(call, error, fragment):
    model, le, top = foil_model()
    before = (
        model.D.tobytes(),
        model.points.tobytes(),
        {k: v.tobytes() for k, v in model.targets.items()},
        top.name,
    )
    with pytest.raises(error) as info:
        call(model, le, top)
    assert isinstance(info.value, ShapeParamError)
    assert fragment in str(info.value)
    after = (
        model.D.tobytes(),
        model.points.tobytes(),
        {k: v.tobytes() for k, v in model.targets.items()},
        top.name,
    )
    assert after == before  # nothing changed


def test_a_removed_parameter_may_join_another_model():
    model, _, top = foil_model()
    model.remove(top)
    other, _, _ = foil_model()
    other.remove("top")
    other.add(top)
    assert top in other and top not in model


# ------------------------------------------------------------------------------ geometry files
def _naca_dat(tmp_path: Path, order=None) -> Path:
    foil = sp.airfoil.naca4("0012", n=41)
    pts = foil.points if order is None else foil.points[order]
    p = tmp_path / "foil.dat"
    p.write_text("foil\n" + "\n".join(f"{float(x)!r} {float(y)!r}" for x, y in pts) + "\n")
    return p


def _lednicer_fractional_counts(tmp_path):
    p = _naca_dat(tmp_path)
    lines = p.read_text().splitlines()
    p.write_text("\n".join([lines[0], "21.5 21."] + lines[1:]) + "\n")
    return p


def _shuffled(tmp_path):
    return _naca_dat(tmp_path, order=np.random.default_rng(3).permutation(41))


def _truncated_stl(tmp_path):
    p = tmp_path / "cut.stl"
    tri = struct.pack("<12fH", *([0.0] * 3 + [0, 0, 0, 1, 0, 0, 0, 1, 0]), 0)
    p.write_bytes(b"\0" * 80 + struct.pack("<I", 10) + tri * 4 + tri[:20])
    return p


def _fifo(tmp_path):
    p = tmp_path / "pipe.stl"
    os.mkfifo(p)
    return p


def _huge_coordinates(tmp_path):
    p = _naca_dat(tmp_path)
    foil = sp.airfoil.naca4("0012", n=41)
    p.write_text(
        "foil\n" + "\n".join(f"{float(x) * 1e300!r} {float(y) * 1e300!r}" for x, y in foil.points)
    )
    return p


FILE_CASES = [
    ("lednicer counts 21.5", _lednicer_fractional_counts, FileFormatError, "counts line"),
    ("shuffled dat", _shuffled, FileFormatError, "crosses itself"),
    ("truncated binary stl", _truncated_stl, FileFormatError, "truncated or damaged binary STL"),
    ("fifo", _fifo, FileFormatError, "not a regular file"),
    ("coordinates 1e300", _huge_coordinates, InputError, "beyond"),
]


@pytest.mark.parametrize(
    ("make", "error", "fragment"), [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES]
)
def test_geometry_file_bad_input(tmp_path, make, error, fragment):
    path = make(tmp_path)
    with pytest.raises(error, match=fragment) as info:
        read_geometry(path)
    if isinstance(info.value, FileFormatError):
        assert path.name in str(info.value)
    assert "charset_normalizer" not in str(info.value)


def test_the_order_check_passes_real_airfoils(tmp_path):
    """A good Selig file reads, with the NACA perimeter (~2.03 for 12 % thickness)."""
    foil = read_airfoil(_naca_dat(tmp_path))
    seg = np.linalg.norm(np.diff(np.vstack([foil.points, foil.points[:1]]), axis=0), axis=1)
    assert 2.0 < seg.sum() < 2.1


@given(st.integers(4, 30), st.integers(0, 10_000))
def test_crossing_detection_matches_a_naive_check(n, seed):
    from shapeparam.io.airfoil_dat import _first_crossing

    pts = np.random.default_rng(seed).random((n, 2))

    def crosses(p1, p2, q1, q2):
        def o(a, b, c):
            return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

        return o(p1, p2, q1) * o(p1, p2, q2) < 0 and o(q1, q2, p1) * o(q1, q2, p2) < 0

    naive = any(
        crosses(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n])
        for i in range(n)
        for j in range(n)
        if 1 < abs(i - j) < n - 1
    )
    assert (_first_crossing(pts) is not None) == naive


# ------------------------------------------------------------------------------ outputs
def test_a_250_character_output_name_is_written(tmp_path):
    out = tmp_path / ("x" * 246 + ".dat")
    write_airfoil(out, sp.airfoil.naca4("0012", n=21))
    assert out.exists() and [p.name for p in tmp_path.iterdir()] == [out.name]


def test_sigterm_during_a_write_leaves_no_temporary_file(tmp_path):
    from shapeparam.cli._guard import Terminated, terminate_cleanly

    out = tmp_path / "o.dat"
    with pytest.raises(Terminated), terminate_cleanly(), atomic_write(out) as fh:
        fh.write("partial")
        os.kill(os.getpid(), signal.SIGTERM)
        fh.write("never")
    assert list(tmp_path.iterdir()) == []


def test_read_only_output_needs_force(capsys, tmp_path):
    import shutil

    from shapeparam.cli import main

    cases = Path(__file__).resolve().parents[1] / "examples" / "cases"
    for name in ("naca0012.toml", "naca0012.dat"):
        shutil.copy(cases / name, tmp_path / name)
    out = tmp_path / "o.dat"
    out.write_text("keep")
    out.chmod(0o444)
    assert main(["deform", str(tmp_path / "naca0012.toml"), "-o", str(out)]) == 1
    assert out.read_text() == "keep" and "read-only" in capsys.readouterr().err
    assert main(["deform", str(tmp_path / "naca0012.toml"), "-o", str(out), "--force"]) == 0
    assert out.read_text() != "keep"


def test_lattice_out_with_an_rbf_deformer_writes_nothing(capsys, tmp_path):
    from shapeparam.cli import main
    from shapeparam.registry import get_registry

    if "rbf" not in get_registry().available("deformer"):
        pytest.skip("the shapeparam-rbf plugin is not installed")
    write_airfoil(tmp_path / "foil.dat", sp.airfoil.naca4("0012", n=41))
    (tmp_path / "c.toml").write_text(
        'geometry = "foil.dat"\n[deformer]\nname = "rbf"\ngrid_shape = 4\n'
        '[[parameter]]\nname = "le"\nkind = "pilot-point"\nat = [0.0, 0.0]\n'
    )
    code = main(
        [
            "deform",
            str(tmp_path / "c.toml"),
            "-o",
            str(tmp_path / "o.dat"),
            "--lattice-out",
            str(tmp_path / "l.xyz"),
        ]
    )
    assert code == 1 and "--lattice-out needs lattice deformers" in capsys.readouterr().err
    assert not (tmp_path / "o.dat").exists() and not (tmp_path / "l.xyz").exists()


# ------------------------------------------------------------------------------ invariants
def random_targets(model, rng, scale=0.02):
    return {
        p: model.targets[p.name] + rng.normal(scale=scale, size=p.size) for p in model.parameters
    }


@given(seed=st.integers(0, 2**31 - 1), solver=st.sampled_from(["dense", "sparse"]))
def test_unchanged_targets_leave_the_shape_unchanged(seed, solver):
    model, _, _ = foil_model(solver=solver, energy="elastic")
    res = model.solve()
    np.testing.assert_array_equal(res.points, model.geometry.points)
    model.solve(random_targets(model, np.random.default_rng(seed)))
    first = model.points
    again = model.solve()  # same targets once more
    np.testing.assert_allclose(again.points, first, atol=1e-14)


@given(seed=st.integers(0, 2**31 - 1), solver=st.sampled_from(["dense", "sparse"]))
def test_solve_then_back_to_the_baseline_targets(seed, solver):
    model, _, _ = foil_model(solver=solver, energy="laplacian")
    X0 = model.targets
    model.solve(random_targets(model, np.random.default_rng(seed)))
    res = model.solve(X0)
    np.testing.assert_allclose(res.points, model.geometry.points, atol=1e-12, rtol=0)


@given(seed=st.integers(0, 2**31 - 1))
def test_a_failed_solve_leaves_the_model_bit_identical(seed):
    model, le, top = foil_model(energy="elastic")
    model.solve(random_targets(model, np.random.default_rng(seed)))
    state = (
        model.D.tobytes(),
        model.points.tobytes(),
        model.result,
        {k: v.tobytes() for k, v in model.targets.items()},
    )
    with pytest.raises(SolveError):
        model.solve({top: 1e200, le: [0.0, 0.01]})
    assert (
        model.D.tobytes(),
        model.points.tobytes(),
        model.result,
        {k: v.tobytes() for k, v in model.targets.items()},
    ) == state


@given(seed=st.integers(0, 2**31 - 1), n_pins=st.integers(10, 40))
def test_sparse_equals_dense_on_overconstrained_lattices(seed, n_pins):
    """More pilot points than a 3×3 lattice can follow, pulled to random places: the same best
    fit from both solvers, or the same refusal."""
    foil = sp.airfoil.naca4("0012", n=61)
    idx = np.random.default_rng(seed).choice(61, size=n_pins, replace=False)
    moves = 0.05 * np.random.default_rng(seed + 1).normal(size=(n_pins, 2))
    outcomes = []
    for solver in ("dense", "sparse"):
        model = sp.ShapeModel(
            foil, sp.Lattice.around(foil, shape=(3, 3)), solver=solver, energy="laplacian"
        )
        targets = {model.add(sp.PilotPoint(int(i))): foil.points[i] + d for i, d in zip(idx, moves)}
        try:
            outcomes.append(model.solve(targets))
        except SolveError as exc:
            outcomes.append(type(exc))
    dense, sparse = outcomes
    if isinstance(dense, type):
        assert sparse is dense
        return
    assert math.isclose(dense.max_residual, sparse.max_residual, rel_tol=1e-8, abs_tol=1e-12)
    np.testing.assert_allclose(sparse.points, dense.points, atol=1e-10)


@pytest.mark.parametrize("existed", [False, True])
def test_deform_writes_every_output_or_none(capsys, tmp_path, monkeypatch, existed):
    """The lattice file fails after the geometry was written: the geometry is taken back."""
    import shutil

    import shapeparam.io as sio
    from shapeparam.cli import main

    cases = Path(__file__).resolve().parents[1] / "examples" / "cases"
    for name in ("naca0012.toml", "naca0012.dat"):
        shutil.copy(cases / name, tmp_path / name)
    out = tmp_path / "o.dat"
    if existed:
        out.write_text("before")

    def broken(*args, **kw):
        raise FileFormatError(tmp_path / "l.xyz", "cannot write: disk full")

    monkeypatch.setattr(sio, "write_lattice", broken)
    code = main(
        [
            "deform",
            str(tmp_path / "naca0012.toml"),
            "-o",
            str(out),
            "--lattice-out",
            str(tmp_path / "l.xyz"),
        ]
    )
    assert code == 1 and "disk full" in capsys.readouterr().err
    if existed:
        assert out.read_text() == "before"
    else:
        assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["naca0012.toml", "naca0012.dat"] + (["o.dat"] if existed else [])
    )

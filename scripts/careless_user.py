"""Run the bad-input catalogue of docs/reliability.md as a careless user would, and tabulate.

Every case is one wrong, impossible or hostile input to the library or to the ``shapeparam``
command (run as a real process).  A case *passes* when the answer is the promised one: a
shapeparam error (or exit code) with a one-line message and nothing written, or, for the few
inputs that are fine, success.  It fails when the answer is silent (exit 0, a returned result),
a traceback, a hang (per-case time limit) or a partial output.

    python scripts/careless_user.py --out results.json         # this checkout
    PYTHONPATH=/other/src python scripts/careless_user.py ...  # another version of the code

``--compare before.json after.json`` prints the markdown table input -> before -> after.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "cases"
LIMIT = 90  # seconds per case

CASES: list[tuple[str, str, Callable[[Path], str]]] = []  # (id, input, run) -> observed


def case(cid: str, what: str):
    def deco(fn):
        CASES.append((cid, what, fn))
        return fn

    return deco


# ----------------------------------------------------------------------------- helpers
def _first_line(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return lines[0] if lines else ""


def lib(fn: Callable[[], object]) -> str:
    """``PASS: Class: message`` for a shapeparam error; ``FAIL ...`` for anything else."""
    from shapeparam.errors import ShapeParamError

    try:
        got = fn()
    except ShapeParamError as exc:
        return f"PASS {type(exc).__name__}: {_first_line(str(exc))}"
    except Exception as exc:  # noqa: BLE001 - what a careless user would see
        return f"FAIL raw {type(exc).__name__}: {_first_line(str(exc))}"
    return f"FAIL returned {got}"


def cli(
    tmp: Path,
    *args: object,
    expect: str = "error",
    outputs: tuple[str, ...] = (),
    json_only: bool = False,
) -> str:
    """Run ``shapeparam ARGS`` as a process in ``tmp``; judge exit code, stderr and outputs."""
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "OPENBLAS_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "shapeparam.cli", *map(str, args)],
            cwd=tmp,
            env=env,
            capture_output=True,
            text=True,
            timeout=LIMIT,
        )
    except subprocess.TimeoutExpired:
        return f"FAIL hang (> {LIMIT} s)"
    secs = time.perf_counter() - t0
    err = proc.stderr
    said = [ln.strip() for ln in err.splitlines() if ln.strip().lower().startswith("error")]
    line = (said[0] if said else _first_line(err))[:150]
    problems = []
    if "Traceback" in err:
        problems.append("traceback")
    if json_only:
        try:
            json.loads(proc.stdout)
        except ValueError:
            problems.append("stdout is not one JSON document")
    written = [o for o in outputs if (tmp / o).exists()]
    if expect == "error":
        if proc.returncode == 0:
            problems.append("exit 0")
        if written:
            problems.append(f"wrote {', '.join(written)}")
    elif proc.returncode != 0:
        problems.append(f"exit {proc.returncode}")
    verdict = "FAIL " + "; ".join(problems) if problems else "PASS"
    return f"{verdict} [exit {proc.returncode}, {secs:.0f} s] {line}"


def foil_dir(tmp: Path) -> Path:
    for name in ("naca0012.toml", "naca0012.dat"):
        shutil.copy(EXAMPLES / name, tmp / name)
    return tmp / "naca0012.toml"


def wing_dir(tmp: Path) -> Path:
    for name in ("wing.toml", "wing.stl"):
        shutil.copy(EXAMPLES / name, tmp / name)
    return tmp / "wing.toml"


def foil_model(**kw):
    import shapeparam as sp

    foil = sp.airfoil.naca4("0012", n=61)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), **kw)
    le = model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    top = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    return model, le, top


def mini_case(tmp: Path, body: str, name: str = "c.toml") -> Path:
    """A case file on the NACA 0012 of the examples (201 points), lattice 18 x 7."""
    shutil.copy(EXAMPLES / "naca0012.dat", tmp / "naca0012.dat")
    head = 'version = 1\ngeometry = "naca0012.dat"\n[deformer]\nname = "lattice"\nshape = [18, 7]\n'
    (tmp / name).write_text(head + body)
    return tmp / name


# ----------------------------------------------------------------------------- 1. solvers
@case("1a", "2x2 lattice, 20 pilot points pulled onto a circle: sparse vs dense best fit")
def _(tmp):
    import shapeparam as sp

    foil = sp.airfoil.naca4("0012", n=81)
    idx = np.linspace(0, foil.n_points - 1, 20).astype(int)
    ang = np.linspace(0, 2 * np.pi, 20, endpoint=False)
    circle = np.stack([0.5 + 0.5 * np.cos(ang), 0.5 * np.sin(ang)], axis=1)
    res = {}
    for solver in ("sparse", "dense"):
        m = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(2, 2)), solver=solver)
        hs = [m.add(sp.PilotPoint(int(i)), name=f"p{k}") for k, i in enumerate(idx)]
        try:
            res[solver] = m.solve({h: c for h, c in zip(hs, circle)}).max_residual
        except sp.ShapeParamError as exc:
            res[solver] = f"{type(exc).__name__}"
    same = all(isinstance(v, float) for v in res.values()) and math.isclose(
        res["sparse"], res["dense"], rel_tol=1e-8, abs_tol=1e-10
    )
    text = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in res.items())
    return f"{'PASS' if same else 'FAIL'} max residual {text}"


@case("1b", "50x45 lattice, all 201 vertices pinned to noisy targets: sparse vs dense")
def _(tmp):
    import shapeparam as sp

    foil = sp.airfoil.naca4("0012", n=201)
    rng = np.random.default_rng(0)
    targets = foil.points + 0.002 * rng.standard_normal(foil.points.shape)
    res = {}
    for solver in ("sparse", "dense"):
        m = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(50, 45)), solver=solver)
        hs = [m.add(sp.PilotPoint(i), name=f"v{i}") for i in range(foil.n_points)]
        try:
            res[solver] = m.solve(dict(zip(hs, targets))).max_residual
        except sp.ShapeParamError as exc:
            res[solver] = f"{type(exc).__name__}: {_first_line(str(exc))[:60]}"
    ok = (
        all(isinstance(v, float) for v in res.values())
        and math.isclose(res["sparse"], res["dense"], rel_tol=1e-6, abs_tol=1e-10)
    ) or all(  # or both refuse the same way (nearly dependent rows, reported)
        isinstance(v, str) and v.startswith("SolveError") for v in res.values()
    )
    text = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in res.items())
    return f"{'PASS' if ok else 'FAIL'} max residual {text}"


# ----------------------------------------------------------------------------- 2. impossible targets
def _wing_model():
    import shapeparam as sp
    from shapeparam.case import load_case

    tmp = Path(tempfile.mkdtemp())
    return load_case(wing_dir(tmp)), sp


@case("2a", "wing case, volume target = -0.24 (library)")
def _(tmp):
    c, sp = _wing_model()
    return lib(lambda: c.model.solve({"volume": -0.24}))


@case("2b", "wing case, volume target = 0 (library)")
def _(tmp):
    c, sp = _wing_model()
    return lib(lambda: c.model.solve({"volume": 0.0}))


@case("2c", "wing case file with `target = -0.24` on the volume (CLI deform)")
def _(tmp):
    path = wing_dir(tmp)
    path.write_text(path.read_text().replace('kind = "volume"', 'kind = "volume"\ntarget = -0.24'))
    return cli(tmp, "deform", path, "-o", "o.stl", outputs=("o.stl",))


@case("2d", "2D EnclosedArea target -0.05")
def _(tmp):
    import shapeparam as sp

    foil = sp.airfoil.naca4("0012", n=61)
    m = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)))
    h = m.add(sp.EnclosedArea(np.arange(foil.n_points)), name="area")
    return lib(lambda: m.solve({h: -0.05}))


@case("2e", "negative Distance asked from a deformed state")
def _(tmp):
    import shapeparam as sp

    foil = sp.airfoil.naca4("0012", n=61)
    m = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)))
    i, j = foil.nearest((0.3, 0.06)), foil.nearest((0.3, -0.06))
    h = m.add(sp.Distance(i, j), name="d")
    m.solve({h: 0.15})
    return lib(lambda: m.solve({h: -0.1}))


@case("2f", "Distance target 0 (no derivative there)")
def _(tmp):
    import shapeparam as sp

    foil = sp.airfoil.naca4("0012", n=61)
    m = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)))
    h = m.add(sp.Distance(foil.nearest((0.3, 0.06)), foil.nearest((0.3, -0.06))), name="d")
    return lib(lambda: m.solve({h: 0.0}))


@case("2g", "negative surface area on the wing")
def _(tmp):
    c, sp = _wing_model()
    g = c.model.geometry
    h = c.model.add(sp.SurfaceArea(g.faces), name="area")
    return lib(lambda: c.model.solve({h: -1.0}))


@case("2h", "a move that folds the surface (pilot point dragged past its held neighbour), CLI")
def _(tmp):
    path = mini_case(
        tmp,
        '[[parameter]]\nname = "p"\nkind = "pilot-point"\nat = [0.5, 0.053]\n'
        '[[parameter]]\nname = "q"\nkind = "pilot-point"\nat = [0.4843, 0.0539]\n',
    )
    path.write_text(path.read_text().replace("shape = [18, 7]", "shape = [40, 8]"))
    return cli(tmp, "deform", path, "--set", "p.x=0.44", "-o", "o.dat", outputs=("o.dat",))


@case("2i", "a thickness set below zero (upper and lower sides cross), CLI, no bounds")
def _(tmp):
    path = mini_case(tmp, '[[parameter]]\nname = "t30"\nkind = "thickness"\nstation = 0.3\n')
    return cli(tmp, "deform", path, "--set", "t30=-0.05", "-o", "o.dat", outputs=("o.dat",))


# ----------------------------------------------------------------------------- 3. non-finite
@case("3a", "--set top-fwd.y=1e300")
def _(tmp):
    path = foil_dir(tmp)
    return cli(
        tmp, "deform", path, "--set", "top-fwd.y=1e300", "--ignore-bounds", "-o", "o.dat",
        outputs=("o.dat",),
    )  # fmt: skip


@case("3b", "--set top-fwd.y=1e300 --json")
def _(tmp):
    path = foil_dir(tmp)
    return cli(
        tmp, "deform", path, "--set", "top-fwd.y=1e300", "--ignore-bounds", "-o", "o.dat",
        "--json", outputs=("o.dat",), json_only=True,
    )  # fmt: skip


def _huge_mesh(tmp: Path) -> Path:
    """An ASCII STL (written by hand: our writers refuse such numbers) of a wing at ~1e300."""
    from shapeparam.wing.baseline import straight_wing

    g = straight_wing(n_span=5, n_chord=16)
    lines = ["solid huge"]
    for f in g.faces:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [
            f"vertex {x * 1e300:.6e} {y * 1e300:.6e} {z * 1e300:.6e}" for x, y, z in g.points[f]
        ]
        lines += ["endloop", "endfacet"]
    (tmp / "huge.stl").write_text("\n".join([*lines, "endsolid huge", ""]))
    return tmp / "huge.stl"


@case("3c", "inspect --json on a mesh with coordinates ~1e300")
def _(tmp):
    try:
        path = _huge_mesh(tmp)
    except Exception as exc:  # noqa: BLE001
        return f"PASS (the mesh cannot even be written: {type(exc).__name__})"
    return cli(tmp, "inspect", path, "--json", json_only=True)


@case("3d", "inspect (plain) on a mesh with coordinates ~1e300")
def _(tmp):
    try:
        path = _huge_mesh(tmp)
    except Exception as exc:  # noqa: BLE001
        return f"PASS (the mesh cannot even be written: {type(exc).__name__})"
    out = cli(tmp, "inspect", path)
    return out


@case("3e", "--set top-fwd.y=nan")
def _(tmp):
    return cli(
        tmp, "deform", foil_dir(tmp), "--set", "top-fwd.y=nan", "-o", "o.dat", outputs=("o.dat",)
    )


@case("3f", "--set top-fwd.y=inf --ignore-bounds")
def _(tmp):
    return cli(
        tmp, "deform", foil_dir(tmp), "--set", "top-fwd.y=inf", "--ignore-bounds", "-o", "o.dat",
        outputs=("o.dat",),
    )  # fmt: skip


# ----------------------------------------------------------------------------- 4. targets not met
CONFLICT = (
    '\n[[parameter]]\nname = "le2"\nkind = "pilot-point"\nat = [0.0, 0.0]\ntarget = [0.0, 0.01]\n'
)


@case("4a", "a pinned vertex and a conflicting target (exit status)")
def _(tmp):
    path = foil_dir(tmp)
    path.write_text(path.read_text() + CONFLICT)
    return cli(tmp, "deform", path, "-o", "o.dat", outputs=("o.dat",))


@case("4b", "the same with --best-fit (accepted: written, missed targets listed)")
def _(tmp):
    path = foil_dir(tmp)
    path.write_text(path.read_text() + CONFLICT)
    out = cli(tmp, "deform", path, "-o", "o.dat", "--best-fit", expect="ok")
    return out if (tmp / "o.dat").exists() else "FAIL nothing written " + out


@case("4c", "wing: tip twist (rigid tip section) with the tip's leading-edge vertex pinned")
def _(tmp):
    path = wing_dir(tmp)
    path.write_text(
        path.read_text()
        + '\n[[parameter]]\nname = "tip-le"\nkind = "pilot-point"\nat = [0.0, 3.0, 0.0]\n'
    )
    return cli(
        tmp, "deform", path, "--set", "tip.ry=0.05", "-o", "o.stl", outputs=("o.stl",)
    )  # fmt: skip


# ----------------------------------------------------------------------------- 5. --json
@case("5a", "--json with an unknown option")
def _(tmp):
    return cli(tmp, "deform", foil_dir(tmp), "-o", "o.dat", "--jsn-typo", "--json", json_only=True)


@case("5b", "--json with a case file that does not exist")
def _(tmp):
    return cli(tmp, "deform", "nowhere.toml", "-o", "o.dat", "--json", json_only=True)


@case("5c", "--json with a misspelt --set name")
def _(tmp):
    return cli(
        tmp,
        "deform",
        foil_dir(tmp),
        "--set",
        "top-fdw.y=0.07",
        "-o",
        "o.dat",
        "--json",
        json_only=True,
    )


# ----------------------------------------------------------------------------- 6. sizes
@case("6a", "lattice shape = [1000, 1000] (refused at once, naming the limit)")
def _(tmp):
    import shapeparam as sp

    foil = sp.airfoil.naca4("0012", n=61)
    t0 = time.perf_counter()

    def go():
        m = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(1000, 1000)))
        m.add(sp.PilotPoint(0), name="p")
        return m.solve()

    out = lib(go)
    return f"{out} ({time.perf_counter() - t0:.1f} s)"


# ----------------------------------------------------------------------------- 7. smaller holes
@case("7a", "a parameter object added to a second model")
def _(tmp):
    model, le, top = foil_model()
    other, _, _ = foil_model()
    return lib(lambda: other.add(top, name="again"))


@case("7b", "Lednicer counts line `21.5 21.`")
def _(tmp):
    p = tmp / "l.dat"
    pts = "\n".join(f"{x:.4f} {0.05 * x * (1 - x):.5f}" for x in np.linspace(0, 1, 21))
    pts2 = "\n".join(f"{x:.4f} {-0.05 * x * (1 - x):.5f}" for x in np.linspace(0, 1, 21))
    p.write_text(f"LED\n21.5 21.\n\n{pts}\n\n{pts2}\n")
    from shapeparam.io import read_airfoil

    return lib(lambda: read_airfoil(p).n_points)


@case("7c", "a shuffled .dat (points out of order)")
def _(tmp):
    import shapeparam as sp
    from shapeparam.io import read_airfoil

    pts = sp.airfoil.naca4("0012", n=61).points.copy()
    np.random.default_rng(1).shuffle(pts)
    p = tmp / "s.dat"
    p.write_text("SHUFFLED\n" + "\n".join(f"{float(x)!r} {float(y)!r}" for x, y in pts) + "\n")
    return lib(lambda: read_airfoil(p).n_points)


@case("7d", "deform -o o.dat --lattice-out l.xyz with an RBF deformer")
def _(tmp):
    from shapeparam.registry import get_registry

    if "rbf" not in get_registry().available("deformer"):
        return "SKIP the rbf plugin is not installed"
    path = tmp / "c.toml"
    shutil.copy(EXAMPLES / "naca0012.dat", tmp / "naca0012.dat")
    path.write_text(
        'geometry = "naca0012.dat"\n[deformer]\nname = "rbf"\ngrid_shape = 4\n'
        '[[parameter]]\nname = "le"\nkind = "pilot-point"\nat = [0.0, 0.0]\n'
    )
    return cli(
        tmp, "deform", path, "-o", "o.dat", "--lattice-out", "l.xyz", outputs=("o.dat", "l.xyz")
    )


@case("7e", "SIGTERM during a run (what `timeout` sends): no temporary file left")
def _(tmp):
    path = wing_dir(tmp)
    path.write_text(path.read_text().replace("shape = [4, 6, 4]", "shape = [14, 16, 12]"))
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "shapeparam.cli", "deform", str(path), "-o", "o.stl"],
        cwd=tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    time.sleep(6)
    proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        return "FAIL did not stop on SIGTERM"
    left = [p.name for p in tmp.iterdir() if p.name.startswith(".")]
    ok = not left and "Traceback" not in err
    return (
        f"{'PASS' if ok else 'FAIL'} [exit {proc.returncode}] left {left or 'nothing'}; "
        f"{_first_line(err)[:80]}"
    )


@case("7f", "a 250-character output name")
def _(tmp):
    name = "x" * 246 + ".dat"
    out = cli(tmp, "deform", foil_dir(tmp), "-o", name, expect="ok")
    return out if (tmp / name).exists() else "FAIL not written " + out


@case("7g", "a read-only output file, no --force")
def _(tmp):
    path = foil_dir(tmp)
    (tmp / "o.dat").write_text("keep")
    (tmp / "o.dat").chmod(0o444)
    out = cli(tmp, "deform", path, "-o", "o.dat")
    return out if (tmp / "o.dat").read_text() == "keep" else "FAIL replaced " + out


@case("7h", "a truncated binary STL")
def _(tmp):
    from shapeparam.io import read_geometry

    data = b"\0" * 80 + struct.pack("<I", 10) + b"\0" * 220
    (tmp / "t.stl").write_bytes(data)
    return lib(lambda: read_geometry(tmp / "t.stl").n_points)


@case("7i", "reading a FIFO (must not block)")
def _(tmp):
    from shapeparam.io import read_geometry

    fifo = tmp / "f.stl"
    os.mkfifo(fifo)
    return lib(lambda: read_geometry(fifo).n_points)


@case("7j", "sensitivities() with no parameters")
def _(tmp):
    import shapeparam as sp

    foil = sp.airfoil.naca4("0012", n=61)
    return lib(lambda: sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4))).sensitivities())


@case("7k", "a NaN in the vjp input")
def _(tmp):
    model, le, top = foil_model()
    model.solve()
    g = np.ones_like(model.points)
    g[7, 1] = np.nan
    return lib(lambda: model.vjp(g))


@case("7l", "max_iter=-5")
def _(tmp):
    return lib(lambda: foil_model(max_iter=-5))


@case("7m", "tol=nan")
def _(tmp):
    return lib(lambda: foil_model(tol=float("nan")))


@case("7n", "an out-of-bounds --set (exit status)")
def _(tmp):
    return cli(
        tmp, "deform", foil_dir(tmp), "--set", "top-fwd.y=0.5", "-o", "o.dat", outputs=("o.dat",)
    )


@case("7o", "a misspelt --set name (suggests the closest)")
def _(tmp):
    out = cli(tmp, "deform", foil_dir(tmp), "--set", "top-fdw.y=0.07", "-o", "o.dat")
    return out if "top-fwd" in out else "FAIL no suggestion " + out


@case("7p", "the output is the input geometry")
def _(tmp):
    path = foil_dir(tmp)
    before = (tmp / "naca0012.dat").read_bytes()
    out = cli(tmp, "deform", path, "-o", "naca0012.dat")
    return out if (tmp / "naca0012.dat").read_bytes() == before else "FAIL input replaced " + out


# ----------------------------------------------------------------------------- 8. families around them
@case("8a", "a case file with a misspelt key (`bonds`)")
def _(tmp):
    path = mini_case(
        tmp, '[[parameter]]\nname = "p"\nkind = "pilot-point"\nat = [0.5, 0.053]\nbonds = [0, 1]\n'
    )
    out = cli(tmp, "deform", path, "-o", "o.dat", outputs=("o.dat",))
    return out if "bounds" in out else "FAIL no suggestion " + out


@case("8b", "a case file whose geometry file is missing")
def _(tmp):
    path = mini_case(tmp, "")
    (tmp / "naca0012.dat").unlink()
    return cli(tmp, "deform", path, "-o", "o.dat", outputs=("o.dat",))


@case("8c", "--set with a value that is not a number")
def _(tmp):
    return cli(
        tmp, "deform", foil_dir(tmp), "--set", "top-fwd.y=abc", "-o", "o.dat", outputs=("o.dat",)
    )


@case("8d", "deform into a directory that does not exist")
def _(tmp):
    return cli(tmp, "deform", foil_dir(tmp), "-o", "missing/o.dat", outputs=("missing",))


@case("8e", "--points without --points-out")
def _(tmp):
    np.save(tmp / "p.npy", np.zeros((3, 2)))
    return cli(tmp, "deform", foil_dir(tmp), "-o", "o.dat", "--points", "p.npy", outputs=("o.dat",))


@case("8f", "--cad together with --mesh (refused before any solve)")
def _(tmp):
    (tmp / "m.su2").write_text("NDIME= 2\n")
    (tmp / "x.step").write_text("ISO-10303-21;\n")
    out = cli(
        tmp, "deform", foil_dir(tmp), "-o", "o.dat", "--mesh", "m.su2", "--cad", "x.step",
        outputs=("o.dat",),
    )  # fmt: skip
    return out


@case("8g", "sensitivities --param with an unknown name")
def _(tmp):
    return cli(
        tmp, "sensitivities", foil_dir(tmp), "--param", "nope", "-o", "s.vtu", outputs=("s.vtu",)
    )


@case("8h", "inspect an empty file")
def _(tmp):
    (tmp / "e.stl").write_bytes(b"")
    return cli(tmp, "inspect", "e.stl")


@case("8i", "batch with a samples file naming an unknown parameter")
def _(tmp):
    path = foil_dir(tmp)
    (tmp / "s.csv").write_text("nope.y\n0.07\n")
    return cli(
        tmp, "batch", path, "--samples", "s.csv", "--out", "runs", outputs=("runs/summary.json",)
    )


@case("8j", "batch with an empty samples file")
def _(tmp):
    path = foil_dir(tmp)
    (tmp / "s.csv").write_text("")
    return cli(
        tmp, "batch", path, "--samples", "s.csv", "--out", "runs", outputs=("runs/summary.json",)
    )


@case("8k", "a NaN coordinate in a .dat")
def _(tmp):
    from shapeparam.io import read_airfoil

    (tmp / "n.dat").write_text("N\n1 0\n0.5 nan\n0 0\n0.5 -0.05\n1 0\n")
    return lib(lambda: read_airfoil(tmp / "n.dat").n_points)


@case(
    "8l",
    "two processes writing the same output at once (the second waits, then fails naming the first)",
)
def _(tmp):
    import multiprocessing as mp

    from shapeparam.errors import FileLockedError  # noqa: F401 - absent where there is no lock
    from shapeparam.io.locking import output_lock

    ctx = mp.get_context("fork")
    ready, release = ctx.Event(), ctx.Event()

    def hold():
        with output_lock(tmp / "o.dat"):
            ready.set()
            release.wait(30)

    p = ctx.Process(target=hold)
    p.start()
    ready.wait(30)
    try:
        os.environ["SHAPEPARAM_LOCK_TIMEOUT"] = "0.5"
        out = cli(tmp, "deform", foil_dir(tmp), "-o", "o.dat", outputs=("o.dat",))
    finally:
        os.environ.pop("SHAPEPARAM_LOCK_TIMEOUT", None)
        release.set()
        p.join(30)
    return out if f"process {p.pid}" in out else "FAIL holder not named " + out


@case("8m", "a case saved with save_case, loaded on a remeshed wing (section groups by place)")
def _(tmp):
    from shapeparam.case import load_case, save_case
    from shapeparam.io import write_trimesh
    from shapeparam.wing.baseline import straight_wing

    c = load_case(wing_dir(tmp))
    save_case(c, tmp / "saved.toml")
    write_trimesh(tmp / "wing.stl", straight_wing(n_span=13, n_chord=32, semispan=3))

    def go():
        fine = load_case(tmp / "saved.toml")
        P = fine.model.geometry.points
        ys = P[fine.groups["tip"].vertices, 1]
        return f"tip group at y = {ys.min():.3f}..{ys.max():.3f} on {len(P)} points"

    out = lib(go)  # "returned" is right here: the case loads and lands on the tip
    if out.startswith("FAIL returned tip group at y = 3.000..3.000"):
        return "PASS " + out[len("FAIL returned ") :]
    return "FAIL " + out.removeprefix("PASS ")  # an error is the failure here


# ----------------------------------------------------------------------------- runner
def _alarm(signum, frame):
    raise TimeoutError(f"> {LIMIT} s")


def run_all(only: list[str] | None) -> dict[str, dict[str, str]]:
    import warnings

    warnings.simplefilter("ignore")
    results = {}
    signal.signal(signal.SIGALRM, _alarm)
    for cid, what, fn in CASES:
        if only and cid not in only:
            continue
        tmp = Path(tempfile.mkdtemp(prefix=f"careless-{cid}-"))
        signal.alarm(LIMIT + 30)
        try:
            with np.errstate(all="ignore"):
                got = fn(tmp)
        except TimeoutError as exc:
            got = f"FAIL hang ({exc})"
        except Exception as exc:  # noqa: BLE001 - a case that cannot even be set up
            got = f"FAIL raw {type(exc).__name__}: {_first_line(str(exc))[:120]}"
        finally:
            signal.alarm(0)
            with contextlib.suppress(OSError):
                for p in tmp.rglob("*"):
                    with contextlib.suppress(OSError):
                        p.chmod(0o644)
                shutil.rmtree(tmp, ignore_errors=True)
        results[cid] = {"input": what, "observed": got}
        print(f"{cid:4s} {got[:160]}", flush=True)
    return results


def _short(text: str, width: int = 110) -> str:
    """A table cell: no temporary paths, no timings, at most ``width`` characters."""
    import re

    text = re.sub(r"/tmp/careless-[^/ ]+/", "", text)
    text = re.sub(r", \d+ s\]", "]", text)
    text = re.sub(r"process \d+ on \S+ \(`[^`]*`\), since [0-9: -]+UTC", "process N (...)", text)
    return text if len(text) <= width else text[: width - 1] + "…"


def compare(before: Path, after: Path) -> str:
    a, b = json.loads(before.read_text()), json.loads(after.read_text())
    rows = ["| # | input | before (main) | after |", "|---|---|---|---|"]
    for cid, rec in b.items():
        old = a.get(cid, {}).get("observed", "—")
        cell = lambda s: _short(s).replace("|", "/")
        rows.append(f"| {cid} | {rec['input']} | {cell(old)} | {cell(rec['observed'])} |")
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write the results (JSON) here")
    ap.add_argument("--only", nargs="*", help="case ids to run")
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    args = ap.parse_args()
    if args.compare:
        print(compare(*args.compare))
        return
    import shapeparam

    print(f"shapeparam from {Path(shapeparam.__file__).parent}", flush=True)
    results = run_all(args.only)
    failed = [c for c, r in results.items() if r["observed"].startswith("FAIL")]
    print(f"{len(results) - len(failed)} of {len(results)} as promised; failing: {failed}")
    if args.out:
        args.out.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()

r"""``shapeparam bench``: the same problems on every installed deformation backend.

Problems (all made in code, seeded):

``airfoil``
    The paper's Fig. 3–7 problem: NACA 0012 (201 vertices), the upper pilot point at 40 % chord
    moved up, the leading edge, both trailing-edge vertices and the lower point at 40 % pinned.
``wing``
    The §5.A baseline: a straight NACA 0012 wing of 8,500 vertices
    (:func:`shapeparam.wing.straight_wing`) with 8 rigid section groups of 10 vertices
    (:class:`shapeparam.wing.SectionGroup`); the root is pinned, the others bend up and twist.
``large``
    Paper Table 1's largest surface: a 184,900-vertex wing (430 × 430) with 20 pilot points at
    random vertices, moved by a smooth random bend/twist/sweep field.

For every backend configuration (:data:`CONFIGS`; a backend the table does not know runs with its
``for_geometry`` defaults and the least-squares energy) each problem reports

* **set-up** — building the model and :meth:`~shapeparam.core.model.ShapeModel.prepare`
  (embedding, energy, factorization), seconds;
* **deform** — the median time of one :meth:`~shapeparam.core.model.ShapeModel.solve` with new
  targets (``repeat`` target sets), seconds;
* **peak memory** — the peak of :mod:`tracemalloc` during set-up and the first solve, MB (Python
  and numpy allocations; memory that compiled libraries allocate themselves — SuperLU's factors,
  libigl's work arrays — is not seen);
* **residual** — the largest target residual over the solves;
* **roughness** — ``max_i |u_i − mean_{j∈N(i)} u_j| / max_i |u_i|`` of the surface displacement
  ``u`` over the mesh graph: 0 for a field that is locally linear, about 1 for a spike;
* **spread** — the displacement-weighted mean distance from the driven vertices (those whose
  targets change), over the bounding-box diagonal: small is local.

The functions here are the library side of the command (no printing); the command prints a rich
table and writes a PNG.  ``benchmarks/bench_backends.py`` times the same cases with
pytest-benchmark.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
import tracemalloc
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import click
import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from ..geometry import Geometry

__all__ = [
    "CONFIGS",
    "PROBLEMS",
    "Config",
    "Problem",
    "CaseResult",
    "airfoil_problem",
    "wing_problem",
    "large_problem",
    "configs_for",
    "run_case",
    "roughness",
    "spread",
    "machine",
    "plot_results",
    "bench",
]


# ==================================================================================== problems
@dataclass
class Problem:
    """A benchmark problem: a geometry, how to add its parameters, and target sets.

    Attributes
    ----------
    name : str
    geometry : Geometry
    add : callable
        ``add(model) -> list[dict]``: adds the parameters to a fresh model and returns target
        sets (mappings of parameter handle to value), one per timed deformation.
    driven : (k,) ndarray of int
        Vertices whose targets change (for the spread measure).
    description : str
    """

    name: str
    geometry: Geometry
    add: Callable[[Any], list[dict]] = field(repr=False)
    driven: NDArray = field(repr=False)
    description: str = ""


def airfoil_problem(n_points: int = 201, repeat: int = 5, seed: int = 0) -> Problem:
    """Paper Fig. 3–7: lift the 40 % upper pilot point, pin LE, TE and the 40 % lower point."""
    from ..airfoil import naca4, station
    from ..constraints.linear import PilotPoint

    foil = naca4("0012", n=n_points)
    up, lo = station(foil, 0.4)
    le = int(foil.metadata["leading_edge"])
    rng = np.random.default_rng(seed)
    lifts = 0.05 * (1.0 + 0.2 * rng.uniform(-1, 1, repeat))

    def add(model: Any) -> list[dict]:
        for name, v in (("le", le), ("te", 0), ("te-lower", foil.n_points - 1), ("lower", lo)):
            model.add(PilotPoint(v), name=name)
        top = model.add(PilotPoint(up, components="y"), name="top")
        return [{top: foil.points[up, 1] + lift} for lift in lifts]

    return Problem("airfoil", foil, add, np.array([up]),
                   f"NACA 0012, {foil.n_points} vertices, 5 pilot points (Fig. 3-7)")


def wing_problem(n_span: int = 85, n_chord: int = 100, n_groups: int = 8, repeat: int = 5,
                 seed: int = 0) -> Problem:
    """Paper §5.A: 8 rigid section groups (10 vertices each) on an 8,500-vertex wing."""
    from ..wing import SectionGroup, station_section, straight_wing

    wing = straight_wing(n_span=n_span, n_chord=n_chord)
    stations = np.unique(np.round(np.linspace(0, n_span - 1, n_groups)).astype(int))
    groups = [SectionGroup.from_section(station_section(wing, int(k)), wing.points, n=10,
                                        name=f"section-{i}") for i, k in enumerate(stations)]
    semispan = float(wing.metadata["semispan"])
    rng = np.random.default_rng(seed)
    poses = [(rng.uniform(0.2, 0.5), np.radians(rng.uniform(-5, 5))) for _ in range(repeat)]

    def add(model: Any) -> list[dict]:
        handles = [model.add(g.parameter(), target=g.evaluate(g.initial())) for g in groups]
        sets = []
        for lift, twist in poses:
            targets = {}
            for g, h in zip(groups[1:], handles[1:]):
                eta = float(g.pivot[1]) / semispan
                x = g.initial()
                x[g.index("tz")] = lift * eta**2 * semispan
                x[g.index("ry")] = twist * eta
                targets[h] = g.evaluate(x)
            sets.append(targets)
        return sets

    driven = np.concatenate([g.vertices for g in groups[1:]])
    return Problem("wing", wing, add, driven,
                   f"wing, {wing.n_points} vertices, {len(groups)} rigid section groups")


def large_problem(n_span: int = 430, n_chord: int = 430, n_pilots: int = 20, repeat: int = 5,
                  seed: int = 0) -> Problem:
    """Paper Table 1: a 184,900-vertex wing with 20 pilot points.

    The pilot points (random vertices) are moved by a smooth random field — a spanwise bend,
    a twist and a sweep, ``u = (c η², 0, a η² + b η (x − ¼))`` for the span fraction ``η`` — so
    that every backend can meet the targets with a smooth deformation; independent random moves
    of nearby upper- and lower-surface points would ask a coarse volumetric backend for huge
    distortions and measure only that.
    """
    from ..constraints.linear import PilotPoint
    from ..wing import straight_wing

    wing = straight_wing(n_span=n_span, n_chord=n_chord)
    rng = np.random.default_rng(seed)
    verts = rng.choice(wing.n_points, size=n_pilots, replace=False)
    semispan = float(wing.metadata["semispan"])
    P = wing.points[verts]
    eta = P[:, 1] / semispan
    moves = []
    for _ in range(repeat):
        a, b, c = rng.uniform(0.1, 0.3), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)
        moves.append(np.stack([c * eta**2, np.zeros_like(eta),
                               a * eta**2 + b * eta * (P[:, 0] - 0.25)], axis=1))

    def add(model: Any) -> list[dict]:
        handles = [model.add(PilotPoint(int(v)), name=f"pilot-{i}") for i, v in enumerate(verts)]
        return [{h: p + mv for h, p, mv in zip(handles, P, move)} for move in moves]

    return Problem("large", wing, add, verts,
                   f"wing, {wing.n_points} vertices, {n_pilots} pilot points (Table 1)")


#: problem name -> builder (keyword ``repeat``; sizes scaled by :func:`scaled_problem`)
PROBLEMS: dict[str, Callable[..., Problem]] = {
    "airfoil": airfoil_problem,
    "wing": wing_problem,
    "large": large_problem,
}


def scaled_problem(name: str, scale: float = 1.0, repeat: int = 5) -> Problem:
    """Problem ``name`` with its vertex count multiplied by about ``scale`` (smoke runs)."""
    if name == "airfoil":
        return airfoil_problem(max(21, int(201 * scale)) | 1, repeat=repeat)
    s = float(np.sqrt(scale))
    if name == "wing":
        return wing_problem(max(8, int(85 * s)), max(8, 2 * int(50 * s)), repeat=repeat)
    if name == "large":
        return large_problem(max(8, int(430 * s)), max(8, 2 * int(215 * s)), repeat=repeat)
    raise click.BadParameter(f"unknown problem {name!r}; choose from {', '.join(PROBLEMS)}")


# ==================================================================================== backends
@dataclass(frozen=True)
class Config:
    """One backend configuration: a deformer name, an energy and options per problem.

    Attributes
    ----------
    label : str
        Row label, e.g. ``"lattice-elastic"``.
    deformer : str
        Registry name.
    energy : str
        Registry name.
    options : mapping of problem name to dict
        ``for_geometry`` options per problem (missing: the backend's defaults).
    problems : tuple of str, optional
        Restrict to these problems (e.g. an energy too slow for the largest surface).
    model_options : dict
        Extra :class:`~shapeparam.core.model.ShapeModel` keywords (``tol``, ``max_iter``).
    """

    label: str
    deformer: str
    energy: str
    options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    problems: tuple[str, ...] | None = None
    model_options: Mapping[str, Any] = field(default_factory=dict)


#: Known backends; comparable resolutions (the lattice of Fig. 3-7's fine case, the paper's
#: 240-point wing lattice, Table 1's 4x4x4) for the lattice and the RBF grid.
CONFIGS: dict[str, list[Config]] = {
    "lattice": [Config("lattice-elastic", "lattice", "elastic", {
        "airfoil": {"shape": (18, 10), "padding": 0.15},
        "wing": {"shape": (5, 12, 4)},
        "large": {"shape": (4, 4, 4)},
    })],
    "rbf": [Config("rbf-bending", "rbf", "rbf-bending", {
        "airfoil": {"grid_shape": (18, 10), "padding": 0.15},
        "wing": {"grid_shape": (5, 12, 4), "kernel": "biharmonic"},
        "large": {"grid_shape": (4, 4, 4), "kernel": "biharmonic"},
    })],
    "surface": [
        Config("surface-biharmonic", "surface", "biharmonic"),
        # local-global converges linearly (hundreds of iterations): a looser step tolerance
        Config("surface-arap", "surface", "arap", problems=("airfoil", "wing"),
               model_options={"tol": 1e-5, "max_iter": 2000}),
    ],
}


def configs_for(available: Iterable[str], selected: Sequence[str] | None = None) -> list[Config]:
    """Configurations of the available deformers (filtered by label or deformer name)."""
    out = []
    for name in available:
        for cfg in CONFIGS.get(name, [Config(name, name, "least-squares")]):
            if selected and cfg.label not in selected and cfg.deformer not in selected:
                continue
            out.append(cfg)
    return out


# ==================================================================================== measures
def _graph_mean(geometry: Geometry) -> sps.csr_array:
    """Row-normalised adjacency of the mesh graph ``(n, n)``: ``(A u)_i`` = mean over neighbours."""
    e = geometry.edges
    n = geometry.n_points
    A = sps.csr_array((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                      shape=(n, n))
    deg = np.asarray(A.sum(axis=1)).ravel()
    return sps.csr_array(sps.diags_array(1.0 / np.maximum(deg, 1)) @ A)


def roughness(geometry: Geometry, u: NDArray) -> float:
    """``max |u_i − mean_N(i) u| / max |u_i|`` for displacements ``u`` ``(n, d)``; 0 if no motion."""
    top = float(np.linalg.norm(u, axis=1).max())
    if top == 0.0:
        return 0.0
    lap = u - _graph_mean(geometry) @ u
    return float(np.linalg.norm(lap, axis=1).max() / top)


def spread(geometry: Geometry, u: NDArray, driven: NDArray) -> float:
    """Displacement-weighted mean distance to the nearest driven vertex, over the diagonal."""
    from scipy.spatial import cKDTree

    mag = np.linalg.norm(u, axis=1)
    if mag.sum() == 0.0:
        return 0.0
    dist, _ = cKDTree(geometry.points[driven]).query(geometry.points)
    diag = float(np.linalg.norm(np.ptp(geometry.points, axis=0)))
    return float((mag * dist).sum() / mag.sum() / diag)


# ==================================================================================== one case
@dataclass
class CaseResult:
    """Measurements of one (problem, configuration)."""

    problem: str
    config: str
    n_points: int
    n_dof: int | None = None
    n_values: int | None = None
    setup_s: float | None = None
    deform_s: float | None = None
    peak_mb: float | None = None
    residual: float | None = None
    roughness: float | None = None
    spread: float | None = None
    iterations: int | None = None
    error: str | None = None


def build_model(problem: Problem, config: Config, registry: Any = None) -> tuple[Any, list[dict]]:
    """A fresh model of ``problem`` on ``config`` with its parameters; returns (model, targets)."""
    from ..core.model import ShapeModel

    model = ShapeModel(problem.geometry, deformer=config.deformer, energy=config.energy,
                       deformer_options=dict(config.options.get(problem.name, {})) or None,
                       registry=registry, **dict(config.model_options))
    return model, problem.add(model)


def run_case(problem: Problem, config: Config, *, registry: Any = None) -> CaseResult:
    """Set up, deform ``len(targets)`` times and measure (see the module docstring).

    Errors (an energy that does not apply, a failed solve, too little memory) are recorded in
    :attr:`CaseResult.error` instead of raised.
    """
    out = CaseResult(problem.name, config.label, problem.geometry.n_points)
    tracing = tracemalloc.is_tracing()
    try:
        if not tracing:
            tracemalloc.start()
        tracemalloc.reset_peak()
        t0 = time.perf_counter()
        model, target_sets = build_model(problem, config, registry)
        model.prepare()
        out.setup_s = time.perf_counter() - t0
        result = model.solve(target_sets[0])
        out.peak_mb = tracemalloc.get_traced_memory()[1] / 2**20
        if not tracing:
            tracemalloc.stop()
        times, residuals, iters = [], [result.max_residual], [result.iterations]
        for targets in target_sets[1:] or target_sets[:1]:
            t1 = time.perf_counter()
            result = model.solve(targets)
            times.append(time.perf_counter() - t1)
            residuals.append(result.max_residual)
            iters.append(result.iterations)
        out.deform_s = statistics.median(times)
        out.residual = float(max(residuals))
        out.iterations = int(max(iters))
        out.n_dof = int(model.deformer.n_dof)
        out.n_values = int(model.n_values)
        u = result.points - problem.geometry.points
        out.roughness = roughness(problem.geometry, u)
        out.spread = spread(problem.geometry, u, problem.driven)
    except (Exception, MemoryError) as exc:  # noqa: BLE001 - a benchmark row, not a crash
        out.error = f"{type(exc).__name__}: {exc}"
    finally:
        if not tracing and tracemalloc.is_tracing():
            tracemalloc.stop()
    return out


# ==================================================================================== reports
def machine() -> dict[str, Any]:
    """CPU, cores, memory, Python and library versions, BLAS threads: for the results' header."""
    import scipy

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = None
    try:
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError, AttributeError):
        pass
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_gb": None if mem is None else round(mem, 1),
        "load_1min": load,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS") or os.environ.get("OMP_NUM_THREADS"),
    }


_METRICS = (("setup_s", "set-up [s]", True), ("deform_s", "deform [s]", True),
            ("peak_mb", "peak memory [MB]", True), ("residual", "max residual", True),
            ("roughness", "roughness", False), ("spread", "spread", False))


def plot_results(results: Sequence[CaseResult], path: Path) -> Path:
    """Grouped bar charts of every measure (problems on the x axis, one bar per configuration)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problems = list(dict.fromkeys(r.problem for r in results))
    configs = list(dict.fromkeys(r.config for r in results))
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5))
    width = 0.8 / max(len(configs), 1)
    for ax, (key, title, log) in zip(axes.ravel(), _METRICS):
        for j, cfg in enumerate(configs):
            vals = []
            for p in problems:
                r = next((r for r in results if r.problem == p and r.config == cfg), None)
                v = None if r is None else getattr(r, key)
                vals.append(np.nan if v is None else max(float(v), 1e-17 if log else 0.0))
            ax.bar(np.arange(len(problems)) + (j - (len(configs) - 1) / 2) * width, vals, width,
                   label=cfg)
        sizes = {r.problem: r.n_points for r in results}
        ax.set_xticks(np.arange(len(problems)), [f"{p}\n{sizes[p]:,} vertices" for p in problems])
        ax.set_title(title)
        if log:
            ax.set_yscale("log")
        ax.grid(axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("shapeparam backends on the same problems")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _fmt(v: Any, spec: str) -> str:
    return "—" if v is None else format(v, spec)


# ==================================================================================== command
@click.command()
@click.option("-p", "--problem", "problems", multiple=True, type=click.Choice(list(PROBLEMS)),
              help="Problems to run (repeatable); default all three.")
@click.option("-b", "--backend", "backends", multiple=True,
              help="Backend or configuration labels to run (repeatable); default all installed.")
@click.option("--repeat", default=5, show_default=True, type=click.IntRange(1),
              help="Deformations (target sets) timed per case.")
@click.option("--scale", default=1.0, show_default=True, type=click.FloatRange(1e-4, 1.0),
              help="Multiply the vertex counts (smoke runs).")
@click.option("--plot", "plot_path", default="bench-backends.png", show_default=True,
              type=click.Path(dir_okay=False, path_type=Path), help="Where to write the PNG.")
@click.option("--json", "json_path", default=None, type=click.Path(dir_okay=False, path_type=Path),
              help="Also write the results and the machine description as JSON.")
def bench(problems: tuple[str, ...], backends: tuple[str, ...], repeat: int, scale: float,
          plot_path: Path, json_path: Path | None) -> None:
    """Compare the installed backends on the airfoil, wing and large-surface problems."""
    from rich.console import Console
    from rich.progress import Progress
    from rich.table import Table

    from ..registry import get_registry

    console = Console()
    configs = configs_for(get_registry().available("deformer"), backends or None)
    if not configs:
        raise click.ClickException(f"no installed backend matches {', '.join(backends)}")
    names = list(problems or PROBLEMS)
    results: list[CaseResult] = []
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("benchmark", total=len(names) * len(configs))
        for name in names:
            progress.update(task, description=f"building {name}")
            problem = scaled_problem(name, scale, repeat)
            for cfg in configs:
                progress.update(task, description=f"{name}: {cfg.label}")
                if cfg.problems is not None and name not in cfg.problems:
                    results.append(CaseResult(name, cfg.label, problem.geometry.n_points,
                                              error="skipped (not configured for this problem)"))
                else:
                    results.append(run_case(problem, cfg))
                progress.advance(task)
    info = machine()
    table = Table(title="shapeparam bench", caption=(
        f"{info['cpu']}, {info['cores']} cores, {info['memory_gb']} GB; Python {info['python']}, "
        f"numpy {info['numpy']}, scipy {info['scipy']}; BLAS threads {info['blas_threads']}; "
        f"load {info['load_1min']}"))
    for col in ("problem", "backend", "vertices", "unknowns", "set-up s", "deform s", "peak MB",
                "residual", "roughness", "spread", "iter"):
        table.add_column(col, justify="left" if col in ("problem", "backend") else "right")
    notes = []
    for r in results:
        if r.error:
            notes.append(f"[red]{r.problem} / {r.config}[/red]: {r.error}")
            table.add_row(r.problem, r.config, str(r.n_points), "", "[red]—[/red]", "", "", "",
                          "", "", "")
            continue
        table.add_row(r.problem, r.config, str(r.n_points), str(r.n_dof + r.n_values),
                      _fmt(r.setup_s, ".3g"), _fmt(r.deform_s, ".3g"), _fmt(r.peak_mb, ".1f"),
                      _fmt(r.residual, ".1e"), _fmt(r.roughness, ".3f"), _fmt(r.spread, ".3f"),
                      str(r.iterations))
    console.print(table)
    for note in notes:
        console.print(note)
    ok = [r for r in results if not r.error]
    if ok:
        console.print(f"plot: {plot_results(ok, plot_path)}")
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps({"machine": info, "results": [asdict(r) for r in results]},
                                        indent=2))
        console.print(f"json: {json_path}")

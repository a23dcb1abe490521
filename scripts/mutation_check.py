"""A repeatable mutation check of the numerical core: do the tests catch deliberate bugs?

Each mutant is one small edit of the source (a sign, a factor, a comparison), applied to a copy
of ``src/`` in a temporary directory; the tests that should catch it run against that copy
(``PYTHONPATH`` first).  A mutant is *killed* when those tests fail.  Survivors must be listed in
``KNOWN_SURVIVORS`` with the reason they are acceptable (``docs/testing.md``); any other survivor
makes the script exit 1.  Run on purpose, not in CI (minutes, one pytest run per mutant):

    OPENBLAS_NUM_THREADS=1 python scripts/mutation_check.py            # every mutant
    OPENBLAS_NUM_THREADS=1 python scripts/mutation_check.py box-lower  # some, by id

For a broad, generated scan of ``lattice/``, ``core/`` and ``constraints/`` use mutmut with the
``[tool.mutmut]`` settings of ``pyproject.toml`` (``mutmut run``; ``mutmut results``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutant:
    id: str
    file: str  # relative to src/shapeparam
    old: str
    new: str
    tests: tuple[str, ...]


MUTANTS = [
    Mutant(
        "box-lower",
        "lattice/lattice.py",
        "(u[:, a] >= -self._tol[a])",
        "(u[:, a] >= +self._tol[a])",
        ("tests/test_lattice_box_faces.py",),
    ),
    Mutant(
        "box-upper",
        "lattice/lattice.py",
        "(u[:, a] <= 1.0 + self._tol[a])",
        "(u[:, a] <= 1.0 - self._tol[a])",
        ("tests/test_lattice_box_faces.py",),
    ),
    Mutant(
        "pinv-scale",
        "core/solver.py",
        "self._Jpinv = (Vk / s[:k])",
        "self._Jpinv = (Vk * s[:k])",
        ("tests/test_solver_least_squares.py",),
    ),
    Mutant(
        "rowspace-scale",
        "core/solver.py",
        "U[:, :k].T / s[:k, None]",
        "U[:, :k].T * s[:k, None]",
        ("tests/test_solver_least_squares.py",),
    ),
    Mutant(
        "rowspace-rank",
        "core/solver.py",
        "k = int(np.sum(s > rcond * s[0]))",
        "k = int(np.sum(s > 0))",
        ("tests/test_solver_least_squares.py",),
    ),
    Mutant(
        "rowspace-off",
        "core/solver.py",
        "if reduction is not None and reduction[0].shape[0] < keep.size:",
        "if False:",
        ("tests/test_solver_least_squares.py",),
    ),
    Mutant(
        "displacement-limit",
        "core/sanity.py",
        "if finite and biggest <= limit * size:",
        "if finite:",
        ("tests/test_solver_least_squares.py",),
    ),
    Mutant(
        "crossing-adjacent",
        "io/airfoil_dat.py",
        "cross &= (gap > 1) & (gap < n - 1)",
        "cross &= (gap > 2) & (gap < n - 2)",
        ("tests/test_bad_inputs.py",),
    ),
    Mutant(
        "lu-index-limit",
        "core/limits.py",
        'if method == "sparse" and sparse_lu_entries(n_dof, dim) > SUPERLU_MAX_ENTRIES:',
        "if False:",
        ("tests/test_size_limits.py",),
    ),
    Mutant(
        "convergence-floor",
        "core/newton.py",
        "return size <= 4.0 * floor",
        "return size <= 4000.0 * floor",
        ("tests/test_nonlinear_solve.py",),
    ),
    Mutant(
        "full-multiplier-update",
        "core/newton.py",
        "lam = lam + step.alpha * (choice.lam - lam)",
        "lam = choice.lam",
        ("tests/test_nonlinear_solve.py",),
    ),
]

#: id -> why surviving is acceptable (kept in step with docs/testing.md)
KNOWN_SURVIVORS = {
    "convergence-floor": "changes only when an ill-conditioned solve stops; the result is "
    "checked against its stated tolerance either way",
    "full-multiplier-update": "changes only the iteration path: the line search still accepts "
    "only decreasing steps and convergence is tested on the KKT "
    "residual",
}


def run(mutant: Mutant) -> tuple[str, float]:
    """``("killed" | "survived" | "stale", seconds)`` for one mutant."""
    with tempfile.TemporaryDirectory(prefix="shapeparam-mutant-") as tmp:
        src = Path(tmp) / "src"
        shutil.copytree(ROOT / "src", src, ignore=shutil.ignore_patterns("__pycache__"))
        target = src / "shapeparam" / mutant.file
        text = target.read_text()
        if text.count(mutant.old) != 1:
            return "stale", 0.0  # the code moved on: update the mutant
        target.write_text(text.replace(mutant.old, mutant.new))
        env = dict(
            os.environ,
            PYTHONPATH=f"{src}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
            PYTHONDONTWRITEBYTECODE="1",
        )
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *mutant.tests],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        return ("killed" if proc.returncode != 0 else "survived"), time.perf_counter() - t0


def main(argv: list[str]) -> int:
    chosen = [m for m in MUTANTS if not argv or m.id in argv]
    unexpected = []
    for m in chosen:
        outcome, secs = run(m)
        note = ""
        if outcome == "survived" and m.id in KNOWN_SURVIVORS:
            note = f"  (known: {KNOWN_SURVIVORS[m.id]})"
        elif outcome != "killed":
            unexpected.append(m.id)
        print(f"{m.id:24s} {outcome:9s} {secs:6.1f} s  {m.file}{note}", flush=True)
    if unexpected:
        print(f"unexpected: {', '.join(unexpected)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""Where the set-up of a large elastic lattice goes: wall-clock timers around its stages.

    OPENBLAS_NUM_THREADS=1 python scripts/profile_lattice_setup.py --shape 20 --pilots 200

Builds the Table 1 problem of ``benchmarks/problems.py`` (100 K points on an ellipsoid, random
pilot points) after a 2,000-point warm-up of the same lattice, with timers wrapped around the
energy matrix, the sparse factorization, the gain's substitutions and the small dense steps
(no profiler, so the numbers are wall-clock times of an ordinary run); then the best of 20
deformations.  Each stage is printed with its seconds; "other" is the set-up minus the stages.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shape", type=int, default=20, help="controls per axis")
    ap.add_argument("--pilots", type=int, default=200, help="pilot points")
    args = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    import numpy as np
    from problems import table1_model

    import shapeparam.core.schur as schur
    import shapeparam.core.spd as spd
    import shapeparam.lattice.energies as energies

    spent: dict[str, float] = {}

    def timed(owner, name: str, label: str) -> None:
        f = getattr(owner, name)

        @functools.wraps(f)
        def g(*a, **k):
            t = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                spent[label] = spent.get(label, 0.0) + time.perf_counter() - t

        setattr(owner, name, g)

    timed(energies, "elastic_stiffness", "energy matrix K")
    timed(schur, "factor_augmented", "sparse factorization of K + rho JtJ (incl. check)")
    timed(spd._SolvesByBlocks, "_check_definite", "  of which the definiteness check")
    for owner in (spd._SolvesByBlocks, spd.AugmentedPardisoFactor, spd.SuperLUFactor):
        timed(owner, "solve_columns", "gain substitutions Y = M^-1 Jt")
    timed(schur, "well_conditioned", "rank check (eigenvalues of J Jt)")
    timed(schur, "_inverse", "S^-1")
    timed(schur.SchurKKT, "__init__", "SchurKKT in all")

    k = args.shape
    table1_model(2000, (k, k, k), 2)[0].prepare()
    spent.clear()
    t0 = time.perf_counter()
    model, targets = table1_model(100_000, (k, k, k), args.pilots)
    t_model = time.perf_counter() - t0
    model.prepare()
    total = time.perf_counter() - t0
    fac = model._build_system().fac
    import shapeparam

    print(f"{shapeparam.__file__}; load {os.getloadavg()[0]:.2f}; backend {fac.backend}")
    print(f"set-up {total:.2f} s")
    print(f"  {'model, lattice, embedding':52s} {t_model:.3f}")
    for label, s in spent.items():
        print(f"  {label:52s} {s:.3f}")
    other = total - t_model - spent.get("SchurKKT in all", 0.0) - spent.get("energy matrix K", 0.0)
    print(f"  {'other (stack, jacobian, rows of W ...)':52s} {other:.3f}")
    moved = {q: np.asarray(v) + 1e-3 for q, v in targets.items()}
    res = model.solve(moved)
    best = np.inf
    for _ in range(20):
        t = time.perf_counter()
        model.solve(moved)
        best = min(best, time.perf_counter() - t)
    print(f"deformation min of 20: {1e3 * best:.1f} ms, max residual {res.max_residual:.1e}")


if __name__ == "__main__":
    main()

"""Exit 0 only when TSFOIL really runs: one small analysis of a NACA 0012.

``import pytsfoil`` succeeds even when its Fortran build failed, so ``scripts/test.sh`` runs this
instead.  It also builds pytsfoil's Fortran core once, outside the timed tests.  Prints the lift
coefficient found (or the reason it failed, on stderr).
"""

from __future__ import annotations

import math
import sys


def main() -> int:
    try:
        from shapeparam.airfoil import naca4
        from shapeparam_aero import TsfoilSolver

        solver = TsfoilSolver(n_x=81, n_y=60, n_airfoil=41)
        solver.check_available()
        res = solver.analyze(naca4("0012", n=81).points, mach=0.5, alpha=1.0)
    except Exception as exc:  # noqa: BLE001 - any failure means "not working"
        print(f"TSFOIL does not run: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    # thin-airfoil theory with Prandtl-Glauert: C_L ~ 0.127 at 1 degree, M = 0.5
    if not (math.isfinite(res.cl) and 0.05 < res.cl < 0.25):
        print(f"TSFOIL runs but gives C_L = {res.cl!r} at alpha = 1 deg, M = 0.5", file=sys.stderr)
        return 1
    print(f"TSFOIL works: C_L = {res.cl:.4f} at alpha = 1 deg, M = 0.5")
    return 0


if __name__ == "__main__":
    sys.exit(main())

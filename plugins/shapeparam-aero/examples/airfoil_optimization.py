"""Paper §5.B: two-phase constrained transonic drag minimisation of the NACA 0012.

Run from the repository root (needs the aerodynamics plugin, ``pip install -e
plugins/shapeparam-aero``: pytsfoil, which needs gfortran)::

    python plugins/shapeparam-aero/examples/airfoil_optimization.py --quick   # a few minutes
    python plugins/shapeparam-aero/examples/airfoil_optimization.py           # about an hour

It writes report.md, report.json, the figures and a checkpoint into ``out/airfoil-opt-example``;
running it again resumes from the checkpoint.  The same study is ``shapeparam demo airfoil-opt``.

The flow analyses run in worker processes, which import this script again: everything must stay
under ``if __name__ == "__main__":``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from shapeparam.io.atomic import atomic_write
from shapeparam_aero.report import markdown, summary, table2, write_figures
from shapeparam_aero.study import StudyConfig, run_study


def show(kind: str, data: dict) -> None:
    """Print one line per optimization iteration (the library itself never prints)."""
    if kind == "stage":
        print(f"== {data['stage']}")
    elif kind == "iteration":
        cd = " ".join(f"{c:.5f}" for c in data["cd"])
        cl = " ".join(f"{c:.4f}" for c in data["cl"])
        margin = min(data["margin"].values())
        print(
            f"{data['phase']} {data['iteration']:2d}: J {data['objective']:.6f}  C_D {cd}  "
            f"C_L {cl}  min(thickness - bound) {margin:+.1e}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/airfoil-opt-example"))
    parser.add_argument("--quick", action="store_true", help="coarse meshes, 2 + 1 iterations")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()

    if args.quick:
        config = StudyConfig(
            mesh=(120, 60, 60),
            validation_mesh=(160, 64, 80),
            validate_at_alpha=False,
            phase1_iterations=2,
            phase2_iterations=1,
            workers=args.workers,
        )
    else:
        config = StudyConfig(workers=args.workers)  # 160x64x80 mesh, 20 + 10 iterations
    args.out.mkdir(parents=True, exist_ok=True)
    result = run_study(config, checkpoint=args.out / "checkpoint.json", on_event=show)

    figures = write_figures(result, args.out)
    with atomic_write(args.out / "report.md") as fh:
        fh.write(markdown(result, figures=[p.name for p in figures]))
    with atomic_write(args.out / "report.json") as fh:
        json.dump(summary(result), fh, indent=1)
    for row in table2(result):
        secondary = ", ".join(f"{c:.4f}" for c in row["secondary"])
        print(
            f"{row['airfoil']:8s} C_L {row['cl']:.4f}  C_D {row['cd']:.5f}  "
            f"L/D {row['ld']:.0f}  secondary C_L {secondary}  "
            f"(paper: C_D {row['paper']['cd']}, L/D {row['paper']['ld']})"
        )
    print(f"wrote {args.out}/report.md and {len(figures)} figures")


if __name__ == "__main__":
    main()

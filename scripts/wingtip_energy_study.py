"""Why the C-wing's free section moves under ``--energy elastic``: the tables of docs/wingtip.md.

Runs the wingtip generator (the demo's defaults: 8,500 vertices, a 4 x 20 x 3 lattice) with the
Laplacian and the elastic energy over Poisson ratios, lattice sizes and station sets, and a
straight wing rolled rigidly about its span axis, and prints Markdown tables of

* ``mid``: the deviation of the unconstrained section midway between the tip and the next
  inboard constrained section (the paper's Fig. 11 pair) from its best-fit similarity
  transform, max over the loop in % chord;
* ``thickness``: that section's thickness over the baseline's, measured in its best-fit frame;
* ``worst free``: the worst unconstrained section anywhere on the wing.

Usage::

    OPENBLAS_NUM_THREADS=1 python scripts/wingtip_energy_study.py
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

import shapeparam as sp
from shapeparam.core.design import Design
from shapeparam.geometry import Geometry
from shapeparam.lattice.energies import ElasticEnergy
from shapeparam.wing import add_section_group, station_section
from shapeparam.wing.baseline import straight_wing
from shapeparam.wing.metrics import similarity_fit, unconstrained_preservation
from shapeparam.wing.section_group import rotation
from shapeparam.wing.sections import Section
from shapeparam.wing.wingtip import STATIONS, WingtipGenerator, wingtip_baseline


def thickness_ratio(section: Section, rest: NDArray, deformed: NDArray) -> float:
    """Thickness of a deformed section loop over its baseline's, in the best-fit frame."""
    P, Q = rest[section.loop], deformed[section.loop]
    s, R, t = similarity_fit(P, Q)
    back = ((Q - t) @ R) / s
    return float(np.ptp(back[:, 2]) / np.ptp(P[:, 2]))


def wingtip_row(wing: Geometry, label: str, energy: object, **options: object) -> str:
    """One table row: the generator's reference C-wing with these options."""
    gen = WingtipGenerator(wing, "cwing", energy=energy, **options).setup()  # type: ignore[arg-type]
    result = gen.generate()
    pres = gen.preservation()
    mid = pres["tip_midway"]
    worst = max(pres["unconstrained"], key=lambda p: p.max_pct)
    assert gen.model is not None
    ratio = thickness_ratio(station_section(wing, mid.section), wing.points, gen.model.points)
    name = energy if isinstance(energy, str) else f"elastic ν={energy.poisson_ratio:g}"  # type: ignore[attr-defined]
    return (
        f"| {label} | {name} | {len(gen.groups)} | {mid.section} | {mid.max_pct:.3f} | "
        f"{ratio:.3f} | {worst.section} {worst.max_pct:.3f} | {result.max_residual:.0e} |"
    )


def roll_row(energy: object, theta: float) -> str:
    """A straight wing rolled rigidly by ``theta`` degrees: root, middle and tip sections pinned."""
    wing = straight_wing(n_span=41, n_chord=40, semispan=4.0)
    model = sp.ShapeModel(wing, sp.Lattice.around(wing, shape=(4, 12, 3)), energy=energy)
    design = Design(model)
    groups = [add_section_group(design, station_section(wing, k)) for k in (0, 20, 40)]
    R = rotation(np.radians(theta), 0.0, 0.0)
    c0 = groups[0].pivot
    values: dict[str, float] = {}
    for g in groups:
        t = c0 + R @ (g.pivot - c0) - g.pivot
        for key, v in zip(("tx", "ty", "tz", "rx"), (*t, np.radians(theta))):
            values[f"{g.name}.{key}"] = float(v)
    design.solve(values)
    free = station_section(wing, 10)
    dev = unconstrained_preservation(free, wing.points, model.points).max_pct
    ratio = thickness_ratio(free, wing.points, model.points)
    name = energy if isinstance(energy, str) else f"elastic ν={energy.poisson_ratio:g}"  # type: ignore[attr-defined]
    return f"| {theta:g}° | {name} | {dev:.3f} | {ratio:.3f} |"


def main() -> None:
    """Print the tables."""
    wing = wingtip_baseline("cwing")
    head = (
        "| set-up | energy | groups | mid section | mid max % chord | thickness | "
        "worst free | max residual |\n|---|---|---:|---|---:|---:|---|---:|"
    )
    print("Poisson ratio (default lattice 4x20x3, default stations)\n" + head)
    print(wingtip_row(wing, "default", "laplacian"))
    for nu in (-0.5, 0.0, 0.2, 0.3, 0.4, 0.45, 0.49):
        print(wingtip_row(wing, "default", ElasticEnergy(poisson_ratio=nu)))
    print("\nLattice size (ν = 0.3)\n" + head)
    for shape in ((4, 20, 3), (4, 30, 3), (4, 40, 3), (6, 20, 4), (6, 30, 4), (4, 20, 5)):
        label = "x".join(map(str, shape))
        for energy in ("laplacian", "elastic"):
            print(wingtip_row(wing, label, energy, lattice_shape=shape))
    print("\nStations (default lattice)\n" + head)
    extra = (*STATIONS["cwing"], (4, 0.75))
    for label, options in (
        ("default", {}),
        ("20 vertices per section", {"points_per_section": 20}),
        ("all 100 vertices per section", {"points_per_section": "all"}),
        ("+ station (4, 0.75), min_spacing 0.55", {"stations": extra, "min_spacing": 0.55}),
    ):
        for energy in ("laplacian", "elastic"):
            print(wingtip_row(wing, label, energy, **options))
    print(
        "\nStraight wing rolled rigidly (41 x 40 vertices, lattice 4x12x3, 3 sections pinned; "
        "free section at quarter span)\n"
        "| roll | energy | free max % chord | thickness |\n|---:|---|---:|---:|"
    )
    for theta in (10.0, 30.0, 90.0, 180.0):
        for energy in ("laplacian", ElasticEnergy(poisson_ratio=0.3)):
            print(roll_row(energy, theta))


if __name__ == "__main__":
    main()

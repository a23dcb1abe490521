"""shapeparam plugin hooks: the ``surface`` deformer and its energies (harmonic, biharmonic, ARAP).

Registered through the entry point ``[project.entry-points.shapeparam] igl =
"shapeparam_igl.plugin"``.  Classes are given as import paths, so libigl is only imported when
the backend is used, and a missing libigl marks the backend unavailable instead of breaking
``import shapeparam``.
"""

from __future__ import annotations

from shapeparam.hookspecs import hookimpl


@hookimpl
def shapeparam_register_deformers(registry) -> None:
    """Register the surface-based deformer as ``"surface"``."""
    registry.add_deformer(
        "surface",
        "shapeparam_igl.deformer:SurfaceDeformer",
        description="surface-based: vertex displacements are the parameters (W = I), libigl",
    )


@hookimpl
def shapeparam_register_energies(registry) -> None:
    """Register ``"harmonic"``, ``"biharmonic"`` and ``"arap"``."""
    registry.add_energy(
        "harmonic",
        "shapeparam_igl.energies:HarmonicEnergy",
        description="surface Dirichlet energy, cotangent Laplacian S",
    )
    registry.add_energy(
        "biharmonic",
        "shapeparam_igl.energies:BiharmonicEnergy",
        description="surface Laplacian energy S M⁻¹ S",
    )
    registry.add_energy(
        "arap",
        "shapeparam_igl.arap:ArapEnergy",
        description="as-rigid-as-possible on the surface (nonlinear, local-global)",
    )


@hookimpl
def shapeparam_register_benchmarks(registry) -> None:
    """The surface backend on ``shapeparam bench``: biharmonic everywhere, ARAP on the two
    smaller problems."""
    registry.add_benchmark("surface-biharmonic", deformer="surface", energy="biharmonic")
    # local-global converges linearly (hundreds of iterations): a looser step tolerance
    registry.add_benchmark(
        "surface-arap",
        deformer="surface",
        energy="arap",
        problems=("airfoil", "wing"),
        model_options={"tol": 1e-5, "max_iter": 2000},
    )

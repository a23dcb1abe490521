"""shapeparam plugin hooks: the ``rbf`` deformer and its energies.

Registered through the entry point ``[project.entry-points.shapeparam] rbf =
"shapeparam_rbf.plugin"``; classes are given as import paths, so nothing heavy is imported until
the backend is used.
"""

from __future__ import annotations

from shapeparam.hookspecs import hookimpl


@hookimpl
def shapeparam_register_deformers(registry) -> None:
    """Register the RBF deformer as ``"rbf"``."""
    registry.add_deformer(
        "rbf",
        "shapeparam_rbf.deformer:RBFDeformer",
        description="radial basis functions with an affine part, driven by centre displacements",
    )


@hookimpl
def shapeparam_register_energies(registry) -> None:
    """Register ``"rbf-bending"`` (native kernel energy) and ``"rbf-laplacian"`` (centre graph)."""
    registry.add_energy(
        "rbf-bending",
        "shapeparam_rbf.energies:BendingEnergy",
        description="RBF native energy; thin-plate bending energy for polyharmonic kernels",
    )
    registry.add_energy(
        "rbf-laplacian",
        "shapeparam_rbf.energies:CentreLaplacianEnergy",
        description="graph Laplacian LᵀL over the RBF centres",
    )


@hookimpl
def shapeparam_register_benchmarks(registry) -> None:
    """The RBF backend on ``shapeparam bench``: centre grids as fine as the lattice's."""
    registry.add_benchmark(
        "rbf-bending",
        deformer="rbf",
        energy="rbf-bending",
        options={
            "airfoil": {"grid_shape": (18, 10), "padding": 0.15},
            "wing": {"grid_shape": (5, 12, 4), "kernel": "biharmonic"},
            "large": {"grid_shape": (4, 4, 4), "kernel": "biharmonic"},
        },
    )

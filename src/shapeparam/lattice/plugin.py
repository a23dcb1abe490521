"""Built-in plugin: the lattice FFD backend and its energies (Laplacian, elastic)."""

from __future__ import annotations

from ..hookspecs import hookimpl
from ..registry import Registry


@hookimpl
def shapeparam_register_deformers(registry: Registry) -> None:
    """Register the cubic B-spline lattice (clamped or Blender convention)."""
    registry.add_deformer(
        "lattice",
        "shapeparam.lattice.lattice:Lattice",
        description="cubic B-spline lattice FFD (clamped or Blender convention)",
    )
    registry.add_deformer(
        "curvilinear-lattice",
        "shapeparam.lattice.curvilinear:CurvilinearLattice",
        description="FFD over any hexahedral rest control grid (B-spline, Bernstein, Blender bases)",
    )


@hookimpl
def shapeparam_register_energies(registry: Registry) -> None:
    """Register the lattice Laplacian (Eq. 9-10) and elastic (Eq. 11-13) energies."""
    registry.add_energy(
        "laplacian",
        "shapeparam.lattice.energies:LaplacianEnergy",
        description="lattice Laplacian K = LᵀL (Eq. 9-10)",
    )
    registry.add_energy(
        "elastic",
        "shapeparam.lattice.energies:ElasticEnergy",
        description="lattice linear elasticity K = SᵀBS (Eq. 11-13)",
    )


@hookimpl
def shapeparam_register_benchmarks(registry) -> None:
    """The lattice on ``shapeparam bench``: the resolution of Fig. 3-7's fine case, the paper's
    240-point wing lattice and Table 1's 4x4x4."""
    registry.add_benchmark(
        "lattice-elastic",
        deformer="lattice",
        energy="elastic",
        options={
            "airfoil": {"shape": (18, 10), "padding": 0.15},
            "wing": {"shape": (5, 12, 4)},
            "large": {"shape": (4, 4, 4)},
        },
    )

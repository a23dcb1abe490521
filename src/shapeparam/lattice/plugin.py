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
def shapeparam_register_commands(registry: Registry) -> None:
    """Register the nested-lattice demonstration (paper Fig. 1b)."""
    registry.add_command(
        "nested-lattice",
        "shapeparam.cli.demo_nested:nested",
        help="Paper Fig. 1b: a coarse global lattice and a fine local one at the leading edge.",
        group="demo",
    )

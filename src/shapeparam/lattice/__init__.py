"""Lattice FFD backend: cubic B-spline lattices (clamped or Blender convention) and their energies."""

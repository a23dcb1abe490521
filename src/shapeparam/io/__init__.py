"""Mesh, airfoil and lattice file formats."""

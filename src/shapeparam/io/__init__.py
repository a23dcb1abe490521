"""Mesh, airfoil and lattice file formats.

Every reader turns a malformed file into :class:`~shapeparam.errors.FileFormatError` naming the
file and the position; every writer writes through :func:`atomic_write`, so a failed write
leaves no partial file and never touches an existing one.  The third-party libraries (trimesh,
meshio) are imported on first use.

Examples
--------
>>> import tempfile, pathlib
>>> from shapeparam.airfoil import naca4
>>> out = pathlib.Path(tempfile.mkdtemp()) / "naca0012.dat"
>>> _ = write_geometry(out, naca4("0012", n=31))
>>> read_geometry(out).n_points
31
"""

from .airfoil_dat import read_airfoil, write_airfoil
from .atomic import atomic_write, refuse_overwrite
from .cart3d import read_tri, write_tri
from .mesh import SUFFIXES, read_geometry, read_trimesh, write_geometry, write_trimesh
from .plot3d import (
    block_from_lattice,
    displacement_from_block,
    lattice_from_block,
    read_lattice,
    read_lattices,
    read_plot3d,
    write_lattice,
    write_plot3d,
)
from .pygem_prm import read_prm, write_prm
from .su2_dv import read_su2_config_dvs, su2_displacements
from .su2_ffd import read_su2_config_ffd, read_su2_ffd, write_su2_ffd
from .vtk import read_vtk, write_vtk

__all__ = [
    "SUFFIXES",
    "atomic_write",
    "block_from_lattice",
    "displacement_from_block",
    "lattice_from_block",
    "read_airfoil",
    "read_geometry",
    "read_lattice",
    "read_lattices",
    "read_plot3d",
    "read_prm",
    "read_su2_config_dvs",
    "read_su2_config_ffd",
    "read_su2_ffd",
    "read_tri",
    "read_trimesh",
    "read_vtk",
    "refuse_overwrite",
    "su2_displacements",
    "write_airfoil",
    "write_geometry",
    "write_lattice",
    "write_plot3d",
    "write_prm",
    "write_su2_ffd",
    "write_tri",
    "write_trimesh",
    "write_vtk",
]

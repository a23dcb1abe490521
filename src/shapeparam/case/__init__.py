"""Parameterization files: a shape parameterization kept in TOML next to its geometry.

A designer defines a parameterization once — geometry file, deformer, energy, shape parameters
with targets, bounds and roles — keeps the file in version control, and drives it from scripts,
optimizers and the ``shapeparam`` command.  :func:`load_case` reads a file into a
:class:`Case` (a :class:`~shapeparam.ShapeModel` plus roles, bounds, section groups and source
paths); :func:`save_case` writes a model or a case back so that it loads into an identical
model.  The file format is described in :mod:`shapeparam.case.load` (layout),
:mod:`shapeparam.case.components` (deformer, energy, solver) and
:mod:`shapeparam.case.parameters` (parameter kinds and vertex selectors).

Examples
--------
>>> import tempfile, pathlib, shapeparam as sp
>>> from shapeparam.io import write_airfoil
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> _ = write_airfoil(folder / "foil.dat", sp.airfoil.naca4("0012", n=61))
>>> _ = (folder / "foil.toml").write_text('''
... geometry = "foil.dat"
... energy = "elastic"
... [deformer]
... shape = [8, 4]
... [[parameter]]
... name = "le"
... kind = "pilot-point"
... at = [0, 0]
... [[parameter]]
... name = "t30"
... kind = "thickness"
... station = 0.3
... role = "design-variable"
... bounds = [0.05, 0.2]
... ''')
>>> case = load_case(folder / "foil.toml")
>>> case.set({"t30": 0.1})
>>> result = case.solve()
>>> round(float(result.values["t30"][0]), 12)
0.1
"""

from .case import Case, Quantity
from .load import FORMAT_VERSION, load_case
from .parameters import ROLES, SPECIAL
from .save import save_case

__all__ = ["FORMAT_VERSION", "ROLES", "SPECIAL", "Case", "Quantity", "load_case", "save_case"]

"""Wings: a baseline generated in code, sections as rigid groups, standard wing parameters and
the parametric wingtip generator (paper §4 and §5.A).

* :mod:`~shapeparam.wing.baseline` — :func:`straight_wing`, a closed NACA 4-digit wing with its
  section loops; :func:`write_surface` (STL/OBJ/PLY).
* :mod:`~shapeparam.wing.sections` — :class:`Section` loops by station or by slicing any
  triangulation with a plane; representative vertex subsets.
* :mod:`~shapeparam.wing.section_group` — :class:`SectionGroup`, a section moved rigidly by 7
  parameters (3 translations, 3 rotations, 1 scale), pinned through a FixedRegion.
* :mod:`~shapeparam.wing.parameters` — :class:`WingParameters`: span, sweep, taper, twist,
  dihedral, chord, thickness as named design variables with exact derivatives;
  :func:`straight_edge`.
* :mod:`~shapeparam.wing.wingtip` — :class:`WingtipGenerator`: blended winglets and C-wings.
* :mod:`~shapeparam.wing.metrics` — airfoil preservation (Fig. 11).
* pictures of wings are in :mod:`shapeparam.plotting.wing` (the plotting layer, matplotlib).
"""

from .baseline import section_loop, straight_wing, write_surface
from .metrics import Preservation, constrained_preservation, unconstrained_preservation
from .parameters import WingParameters, measure_planform, straight_edge
from .section_group import SectionGroup, add_section_group
from .sections import Section, slice_section, station_section
from .wingtip import WingtipGenerator, WingtipMap, WingtipPath, wingtip_baseline

__all__ = [
    "Preservation",
    "Section",
    "SectionGroup",
    "WingParameters",
    "WingtipGenerator",
    "WingtipMap",
    "WingtipPath",
    "add_section_group",
    "constrained_preservation",
    "measure_planform",
    "section_loop",
    "slice_section",
    "station_section",
    "straight_edge",
    "straight_wing",
    "unconstrained_preservation",
    "wingtip_baseline",
    "write_surface",
]

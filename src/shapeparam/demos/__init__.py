"""Demonstrations: ``shapeparam demo NAME``, one short module per demo over public library calls.

This is the application layer, not the library: demos make figures (matplotlib, through
:mod:`shapeparam.plotting`) and reports.  Nothing in the library imports from here.  The
demonstrations are registered as commands by the built-in plugin :mod:`shapeparam.cli.plugin`;
plugins add their own (``shapeparam demo airfoil-opt`` comes from ``shapeparam-aero``).

* :mod:`~shapeparam.demos.airfoil` — paper Fig. 3–7 (its computation:
  :mod:`~shapeparam.demos.airfoil_study`)
* :mod:`~shapeparam.demos.wingtip` — paper Fig. 9–12, parametric wingtips
* :mod:`~shapeparam.demos.nonlinear` — volume, area, angle and straightness held exactly
* :mod:`~shapeparam.demos.cad` — paper §7 / Fig. 17, a CAD wing back to STEP (pole transfer, refit)
"""

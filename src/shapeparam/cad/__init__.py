"""CAD in and out: deform STEP/IGES geometry with a shapeparam parameterization (paper §7).

Needs OpenCASCADE's Python bindings, the optional extra ``shapeparam[cad]`` (``cadquery-ocp``);
importing this package does not.
"""

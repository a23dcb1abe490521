"""Design vectors for optimizers: flat ``x``, bounds, point sets, local control-point variables.

See :class:`~shapeparam.dv.problem.DesignProblem`.
"""

from .local import LocalSelection, select_controls
from .problem import SURFACE, DesignProblem, Evaluation
from .variables import DesignVariable, DesignVector

__all__ = [
    "SURFACE",
    "DesignProblem",
    "DesignVariable",
    "DesignVector",
    "Evaluation",
    "LocalSelection",
    "select_controls",
]

"""Test support: stand-ins made in code (imported by test modules)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from shapeparam.core.deformer import Deformer


class DenseRandomDeformer(Deformer):
    """A linear deformer with a dense random basis: ``W[i, c]`` a smooth function of point i.

    Independent of any backend, so the solver is tested on its own.
    """

    name = "dense-random"

    def __init__(self, n_control: int, dim: int, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        self._n = n_control
        self._d = dim
        self._freq = rng.normal(size=(n_control, dim))
        self._phase = rng.uniform(0, 2 * np.pi, size=n_control)

    @property
    def dim(self) -> int:
        return self._d

    @property
    def n_control(self) -> int:
        return self._n

    @property
    def control_points(self):
        return np.zeros((self._n, self._d))

    def basis(self, points):
        return sps.csr_array(np.cos(points @ self._freq.T + self._phase))

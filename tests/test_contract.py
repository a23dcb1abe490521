"""The contract test kit run over every installed backend, energy and shape parameter.

Everything the registry has available is checked: the built-in lattice and whatever plugins are
installed (RBF, surface-based, third-party constraints).  A plugin runs the same suites in its own
tests by subclassing the classes of :mod:`shapeparam.testing`.
"""

from __future__ import annotations

import numpy as np
import pytest

import shapeparam as sp
from shapeparam import testing
from shapeparam.testing import DeformerContract, EnergyContract, ParameterContract


class TestDeformers(DeformerContract):
    """Checks 1-5 on every available deformer."""


class TestEnergies(EnergyContract):
    """Checks 6-7 on every (energy, deformer) pair where the energy applies."""


class TestConstraints(ParameterContract):
    """Checks 8-9 on every available shape parameter, through every deformer."""


@pytest.mark.parametrize("dim", [2, 3])
def test_clamped_lattice_reproduces_affine_maps(dim):
    geometry = testing.contract_geometry(dim)
    lattice = sp.Lattice.around(geometry, shape=4)
    testing.check_affine_reproduction(lattice, np.asarray(geometry.points))


def test_every_builtin_is_in_the_suites():
    names = {c.deformer for c in testing.deformer_cases()}
    assert "lattice" in names
    kinds = {c.constraint for c in testing.constraint_cases(deformers=["lattice"])}
    assert {"pilot-point", "relative-position", "fixed-region", "linear"} <= kinds


class _Broken(sp.Deformer):
    """A deformer whose basis ignores one control and whose transpose is wrong."""

    name = "broken"

    def __init__(self, n=4, dim=2):
        self._n, self._d = n, dim

    dim = property(lambda self: self._d)
    n_control = property(lambda self: self._n)
    control_points = property(lambda self: np.zeros((self._n, self._d)))
    reproduces_affine = True

    def basis(self, points):
        import scipy.sparse as sps

        W = np.cos(points @ np.ones((self._d, self._n)))
        return sps.csr_array(W)


def test_the_checks_catch_a_broken_deformer():
    geometry = testing.contract_geometry(2)
    with pytest.raises(AssertionError, match="affine"):
        testing.check_affine_reproduction(_Broken(), np.asarray(geometry.points))


class _AsymmetricEnergy(sp.Energy):
    name = "asymmetric"

    def part_matrix(self, deformer):
        import scipy.sparse as sps

        return sps.csr_array(np.triu(np.ones((deformer.n_dof,) * 2)))


def test_the_checks_catch_an_asymmetric_energy():
    geometry = testing.contract_geometry(2)
    with pytest.raises(AssertionError, match="not symmetric"):
        testing.check_energy_matrix(_AsymmetricEnergy(), sp.Lattice.around(geometry, shape=3))


class _WrongJacobian(sp.PilotPoint):
    kind = "wrong-jacobian"

    def jacobian(self, P):
        return 2.0 * super().jacobian(P).toarray()


def test_the_checks_catch_a_wrong_jacobian():
    geometry = testing.contract_geometry(2)
    with pytest.raises(AssertionError, match="finite differences"):
        testing.check_parameter_jacobian(_WrongJacobian(3), geometry)

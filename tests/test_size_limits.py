"""Sizes are checked before work (issue 11, item 6)."""

from __future__ import annotations

import numpy as np
import pytest

import shapeparam as sp
from shapeparam.core.limits import check_factorization_size, estimate_bytes, sparse_lu_entries
from shapeparam.errors import SizeLimitError


def foil_model(shape, **kw):
    foil = sp.airfoil.naca4("0012", n=61)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=shape), **kw)
    top = model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    return model, top


def test_a_million_control_points_is_refused_before_assembly():
    """Issue 11: shape = [1000, 1000] ran 137 s into a raw SystemError from SuperLU."""
    model, top = foil_model((1000, 1000), energy="laplacian")
    with pytest.raises(SizeLimitError, match="SuperLU's limit.*coarser lattice"):
        model.solve({top: 0.08})
    assert model._K is None  # refused before the energy matrix was assembled
    np.testing.assert_array_equal(model.points, model.geometry.points)


def test_memory_limit_names_the_estimate_and_how_to_lift_it(monkeypatch):
    model, top = foil_model((30, 20), energy="laplacian", solver="dense")  # N = 1200
    need = estimate_bytes(1200, 1, 2, "dense")
    monkeypatch.setenv("SHAPEPARAM_MEMORY_LIMIT", str(need / 2 / 1e9))
    with pytest.raises(SizeLimitError, match=r"needs about .* GB.*SHAPEPARAM_MEMORY_LIMIT"):
        model.solve({top: 0.08})
    monkeypatch.setenv("SHAPEPARAM_MEMORY_LIMIT", str(need * 2 / 1e9))
    assert model.solve({top: 0.08}).max_residual < 1e-12


def test_bad_memory_limit_setting_is_named(monkeypatch):
    monkeypatch.setenv("SHAPEPARAM_MEMORY_LIMIT", "lots")
    with pytest.raises(SizeLimitError, match="SHAPEPARAM_MEMORY_LIMIT='lots'"):
        check_factorization_size(100, 1, 2, "dense")


def test_estimates_match_the_measured_factors():
    """The fitted fill model reproduces the measurements it came from (docs/reliability.md)."""
    from shapeparam.core.solver import SparseKKT

    model, _ = foil_model((40, 40), energy="laplacian", solver="sparse")
    model.prepare()
    fac = model._system.fac
    assert isinstance(fac, SparseKKT)
    actual = fac._lu.L.nnz + fac._lu.U.nnz
    assert 0.3 < sparse_lu_entries(model.deformer.n_dof, 2) / actual < 3.0

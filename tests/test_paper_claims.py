"""The paper's Fig. 3-7 claims, measured (NACA 0012, top pilot point moved, others pinned)."""

from __future__ import annotations

import pytest

from shapeparam.demos.airfoil_study import ENERGIES, run_study


@pytest.fixture(scope="module")
def study():
    return run_study(n_points=121, coarse=(6, 4), fine=(18, 10))


def test_every_case_meets_the_constraints(study):
    for case in study.cases.values():
        assert case.max_residual < 1e-12


def test_least_squares_depends_strongly_on_the_lattice_laplacian_hardly(study):
    """Fig. 3 vs Fig. 5: refining the hidden lattice changes LSQ a lot, the Laplacian little."""
    change = study.resolution_changes()
    assert change["least-squares"] > 0.8
    assert change["laplacian"] < 0.35
    assert change["least-squares"] > 3 * change["laplacian"]


def test_least_squares_localises_on_a_fine_lattice(study):
    """Fig. 3: on a fine lattice the minimum-norm deformation collapses onto the pilot point."""
    fine = study.case("least-squares", "fine")
    coarse = study.case("least-squares", "coarse")
    assert fine.far_field < 0.05 < coarse.far_field


@pytest.mark.parametrize("resolution", ["coarse", "fine"])
def test_elastic_is_more_local_than_laplacian(study, resolution):
    """Fig. 6-7: the elastic lattice gives a more localised deformation than the Laplacian."""
    el = study.case("elastic", resolution)
    lap = study.case("laplacian", resolution)
    assert el.far_field < lap.far_field
    assert el.mean_displacement < lap.mean_displacement


def test_the_two_energies_pick_different_deformations_for_the_same_constraints(study):
    """Fig. 7: ambiguity — both meet the constraints, yet the shapes differ."""
    import numpy as np

    lap = study.case("laplacian", "fine").model.points
    el = study.case("elastic", "fine").model.points
    assert np.abs(lap - el).max() > 0.1 * study.lift
    assert set(ENERGIES) == {e for e, _ in study.cases}

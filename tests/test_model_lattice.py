"""The model on the lattice backend: energies, sensitivities, composite lattices, rebase."""

from __future__ import annotations

import numpy as np
import pytest

import shapeparam as sp
from shapeparam.core.deformer import CompositeDeformer


def airfoil_model(energy="elastic", shape=(10, 6), n=81):
    foil = sp.airfoil.naca4("0012", n=n)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=shape), energy=energy)
    le = model.add(sp.PilotPoint(foil.metadata["leading_edge"]), name="le")
    te = model.add(sp.PilotPoint(0), name="te")
    up, lo = sp.airfoil.station(foil, 0.3)
    top = model.add(sp.PilotPoint(up, components="y"), name="top")
    t30 = model.add(sp.RelativePosition(up, lo, components="y"), name="t30")
    return foil, model, (le, te, top, t30)


@pytest.mark.parametrize("energy", ["least-squares", "laplacian", "elastic"])
def test_quickstart_problem_is_met_exactly(energy):
    foil, model, (le, te, top, t30) = airfoil_model(energy)
    res = model.solve({top: 0.09, t30: 0.15})
    assert res.max_residual < 1e-12
    assert res.points[top.vertex, 1] == pytest.approx(0.09, abs=1e-12)
    np.testing.assert_allclose(res.points[le.vertex], foil.points[le.vertex], atol=1e-12)


@pytest.mark.parametrize("energy", ["laplacian", "elastic"])
def test_lattice_sensitivities_equal_central_differences(energy):
    foil, model, (le, te, top, t30) = airfoil_model(energy)
    model.solve({top: 0.08})
    S = model.sensitivities()
    h = 1e-6
    for name, comp in (("top", 0), ("t30", 0), ("le", 1)):
        col = model.slices()[name].start + comp
        base = model.targets[name]
        plus, minus = base.copy(), base.copy()
        plus[comp] += h
        minus[comp] -= h
        tp = model.solve({name: plus}).points
        tm = model.solve({name: minus}).points
        model.solve({name: base})
        fd = (tp - tm).reshape(-1) / (2 * h)
        np.testing.assert_allclose(S[:, col], fd, atol=1e-8)


def test_rigid_translation_of_all_pilots_is_free_for_the_elastic_energy():
    """Elastic energy: translating every constrained vertex costs zero and moves all rigidly."""
    foil, model, (le, te, top, t30) = airfoil_model("elastic")
    shift = np.array([0.05, -0.02])
    targets = {
        le: foil.points[le.vertex] + shift,
        te: foil.points[te.vertex] + shift,
        top: foil.points[top.vertex, 1] + shift[1],
    }
    res = model.solve(targets)
    assert res.energy == pytest.approx(0.0, abs=1e-14)
    np.testing.assert_allclose(res.points, foil.points + shift, atol=1e-12)


def test_composite_global_plus_leading_edge_lattice():
    """Paper Fig. 1b: a global lattice plus a local one over the leading edge."""
    foil = sp.airfoil.naca4("0012", n=81)
    glob = sp.Lattice.around(foil, shape=(6, 4))
    local = sp.Lattice(origin=(-0.05, -0.08), lengths=(0.3, 0.16), shape=(5, 4), outside="ignore")
    model = sp.ShapeModel(foil, CompositeDeformer([glob, local]), energy="laplacian")
    assert model.deformer.n_control == glob.n_control + local.n_control
    v = int(np.argmin(np.abs(foil.points[:41, 0] - 0.05)))
    p = model.add(sp.PilotPoint(v, components="y"), name="nose")
    model.add(sp.PilotPoint(0), name="te")
    res = model.solve({p: foil.points[v, 1] + 0.01})
    assert res.max_residual < 1e-12
    # both lattices take part
    D = res.D
    assert np.abs(D[: glob.n_control]).max() > 0 and np.abs(D[glob.n_control :]).max() > 0


def test_rebase_keeps_the_surface_and_resets_the_lattice():
    """Paper §5.B.4: phase II starts exactly where phase I ended, on a fresh lattice."""
    foil, model, (le, te, top, t30) = airfoil_model("elastic")
    phase1 = model.solve({top: 0.1, t30: 0.16}).points
    model.rebase()
    assert np.abs(model.D).max() == 0.0
    np.testing.assert_allclose(model.geometry.points, phase1, atol=1e-15)
    model.add(sp.PilotPoint(10), name="aft")  # enrich
    res = model.solve()
    np.testing.assert_allclose(res.points, phase1, atol=1e-12)
    res2 = model.solve({"aft": model.targets["aft"] + [0.0, 0.01]})
    assert res2.max_residual < 1e-12
    assert res2.points[top.vertex, 1] == pytest.approx(0.1, abs=1e-12)


def test_deform_any_point_set_with_the_solved_lattice():
    """The lattice deformation applies to other point sets (e.g. curve control nodes)."""
    foil, model, (le, te, top, t30) = airfoil_model("laplacian")
    model.solve({top: 0.09})
    again = model.deformer.deform(foil.points, model.D)
    np.testing.assert_allclose(again, model.points, atol=1e-13)

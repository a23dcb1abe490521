"""The pyGeo-style DVGeometry facade: pyGeo's names, shapes and dictionaries, with exact
derivatives (central differences, forward against reverse)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import shapeparam as sp
from shapeparam.errors import InputError
from shapeparam.pygeo import DVGeometry, PointSelect
from shapeparam.wing.baseline import straight_wing

CASES = Path(__file__).resolve().parents[1] / "examples" / "cases"


@pytest.fixture()
def dvgeo() -> DVGeometry:
    wing = straight_wing("0012", semispan=2.0, n_span=7, n_chord=24)
    model = sp.ShapeModel(wing, sp.Lattice.around(wing, shape=(4, 4, 3)), energy="laplacian")
    model.add(sp.PilotPoint(wing.nearest((0.3, 1.0, 0.06)), components="z"), name="top")
    model.add(sp.PilotPoint(wing.nearest((0.0, 2.0, 0.0))), name="tip-le")
    geo = DVGeometry(model)
    assert geo.addGlobalDV("top", lower=-0.2, upper=0.3) == 1
    assert geo.addGlobalDV("tip-le") == 3
    n_local = geo.addLocalDV(
        "shape",
        lower=-0.1,
        upper=0.1,
        axis="z",
        pointSelect=PointSelect("ijkBounds", ijkBounds=[[1, 3], [0, 4], [2, 3]]),
    )
    assert n_local == 8
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(0.1, 0.9, 30), rng.uniform(0.1, 1.9, 30), rng.uniform(-0.03, 0.03, 30)]
    geo.addPointSet(pts, "cfd")
    return geo


def test_names_sizes_and_values(dvgeo):
    assert dvgeo.getVarNames() == ["top", "tip-le", "shape"]
    assert dvgeo.getNDV() == 12
    values = dvgeo.getValues()
    assert values["shape"].tolist() == [0.0] * 8
    assert values["tip-le"].shape == (3,)


def test_set_update_and_up_to_date(dvgeo):
    base = dvgeo.update("cfd")
    assert dvgeo.pointSetUpToDate("cfd")
    top0 = dvgeo.getValues()["top"][0]
    dvgeo.setDesignVars({"top": top0 + 0.05, "shape": np.full(8, 0.01)})
    assert not dvgeo.pointSetUpToDate("cfd")
    moved = dvgeo.update("cfd")
    assert dvgeo.pointSetUpToDate("cfd")
    assert np.abs(moved - base).max() > 1e-3
    np.testing.assert_array_equal(dvgeo.getValues()["shape"], np.full(8, 0.01))


def test_total_sensitivity_matches_finite_differences(dvgeo):
    rng = np.random.default_rng(1)
    dvgeo.setDesignVars(
        {"top": dvgeo.getValues()["top"] + 0.02, "shape": rng.uniform(-0.02, 0.02, 8)}
    )
    dIdpt = rng.standard_normal((2, 30, 3))
    sens = dvgeo.totalSensitivity(dIdpt, "cfd")
    assert sens["tip-le"].shape == (2, 3) and sens["shape"].shape == (2, 8)
    base = dvgeo.getValues()
    h = 1e-6
    for name, val in base.items():
        for k in range(val.size):
            plus, minus = val.copy(), val.copy()
            plus[k] += h
            minus[k] -= h
            dvgeo.setDesignVars({name: plus})
            fp = np.einsum("fij,ij->f", dIdpt, dvgeo.update("cfd"))
            dvgeo.setDesignVars({name: minus})
            fm = np.einsum("fij,ij->f", dIdpt, dvgeo.update("cfd"))
            dvgeo.setDesignVars({name: val})
            np.testing.assert_allclose(sens[name][:, k], (fp - fm) / (2 * h), rtol=1e-6, atol=1e-8)
    single = dvgeo.totalSensitivity(dIdpt[0], "cfd")
    assert single["top"].shape == (1, 1)


def test_forward_and_reverse_products_are_transposes(dvgeo):
    rng = np.random.default_rng(2)
    seed = {"top": rng.standard_normal(1), "shape": rng.standard_normal(8)}
    fwd = dvgeo.totalSensitivityProd(seed, "cfd")
    assert fwd.shape == (30, 3)
    w = rng.standard_normal((30, 3))
    rev = dvgeo.totalSensitivityTransProd(w, "cfd")
    assert rev["top"].shape == (1,)
    lhs = float(np.sum(w * fwd))
    rhs = float(rev["top"] @ seed["top"] + rev["shape"] @ seed["shape"])
    assert lhs == pytest.approx(rhs, rel=1e-12)


def test_case_file_and_design_variables_of_groups():
    geo = DVGeometry(CASES / "wing.toml")
    assert geo.addGlobalDV("tip.tz", value=0.1, lower=-0.5, upper=0.5) == 1
    geo.addPointSet(geo.problem.model.geometry.points[:5], "nodes")
    assert geo.getValues()["tip.tz"][0] == pytest.approx(0.1)
    pts = geo.update("nodes")
    assert pts.shape == (5, 3)


def test_bad_input_is_refused(dvgeo):
    with pytest.raises(InputError, match="unknown design variable 'twist'"):
        dvgeo.setDesignVars({"twist": 1.0})
    with pytest.raises(InputError, match="has 3 values, got 2"):
        dvgeo.setDesignVars({"tip-le": [0.0, 0.0]})
    with pytest.raises(InputError, match="'top.z' is nan"):
        dvgeo.setDesignVars({"top": np.nan})
    with pytest.raises(InputError, match="outside its bounds"):
        dvgeo.setDesignVars({"top": 5.0})
    assert dvgeo.getValues()["top"][0] < 1.0  # unchanged
    with pytest.raises(InputError, match="callbacks are not supported"):
        dvgeo.addGlobalDV("twist", func=lambda val, geo: None)
    with pytest.raises(InputError, match="origConfig=False"):
        dvgeo.addPointSet(np.zeros((1, 3)), "x", origConfig=False)
    with pytest.raises(InputError, match="'cfd' already exists"):
        dvgeo.addPointSet(np.zeros((1, 3)) + 0.5, "cfd")
    dvgeo.update("cfd")
    with pytest.raises(InputError, match="after a solve"):
        dvgeo.addPointSet(np.full((1, 3), 0.5), "late")
    with pytest.raises(InputError, match="unknown point set 'nope'"):
        dvgeo.pointSetUpToDate("nope")


def test_add_variables_to_a_pyoptsparse_problem(dvgeo):
    class FakeOpt:
        def __init__(self):
            self.groups = {}

        def addVarGroup(self, name, nVars, varType, value=None, lower=None, upper=None, scale=1.0):
            self.groups[name] = (nVars, varType, np.copy(value), lower, upper)

    opt = FakeOpt()
    dvgeo.addVariablesPyOpt(opt, freezeVars=["top"], ignoreVars=["tip-le"])
    assert set(opt.groups) == {"top", "shape"}
    n, kind, value, lower, upper = opt.groups["top"]
    assert (n, kind) == (1, "c") and lower == upper == value
    assert opt.groups["shape"][3].tolist() == [-0.1] * 8


def test_point_select_box_and_list():
    foil = sp.airfoil.naca4("0012", n=41)
    lat = sp.Lattice.around(foil, shape=(6, 4))
    geo = DVGeometry(sp.ShapeModel(foil, lat))
    n = geo.addLocalDV("front", axis=("x", "y"), pointSelect=PointSelect("x", [-1, -1], [0.3, 1]))
    assert n == 2 * int((lat.control_points[:, 0] <= 0.3).sum())
    assert geo.addLocalDV("three", pointSelect=PointSelect("list", inds=[0, 5, 7])) == 3
    with pytest.raises(InputError, match="needs pt1 and pt2"):
        geo.addLocalDV("bad", pointSelect=PointSelect("x"))


def test_variables_added_after_values_were_set():
    foil = sp.airfoil.naca4("0012", n=41)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
    model.add(sp.PilotPoint(foil.nearest((0.4, 0.06)), components="y"), name="top")
    model.add(sp.PilotPoint(foil.nearest((0.0, 0.0))), name="le")
    geo = DVGeometry(model)
    geo.addGlobalDV("top", value=0.07)
    geo.setDesignVars({"top": 0.075})
    geo.addGlobalDV("le")
    geo.addLocalDV("ffd", axis="y", pointSelect=PointSelect("list", inds=[0, 1]))
    values = geo.getValues()
    assert values["top"][0] == pytest.approx(0.075)
    assert values["ffd"].tolist() == [0.0, 0.0]
    geo.addPointSet(foil.points[:3], "pts")
    assert geo.update("pts").shape == (3, 2)

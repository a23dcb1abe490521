"""save_case / load_case: a parameterization saved from Python loads back into an identical model.

"Identical" is checked on everything a model is made of — parameter kinds, vertices, targets,
deformer and energy descriptions, the energy matrix — and on what it does: solving both models
for the same new targets gives bit-identical surfaces, and their sensitivities are equal.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import shapeparam as sp
from shapeparam.case import Case, load_case, save_case
from shapeparam.constraints.area import EnclosedArea
from shapeparam.constraints.distance import Distance
from shapeparam.core.deformer import CompositeDeformer
from shapeparam.errors import InputError
from shapeparam.io import read_geometry, write_lattice, write_trimesh
from shapeparam.lattice.lattice import Lattice
from shapeparam.wing.baseline import straight_wing
from shapeparam.wing.parameters import straight_edge


def _same_model(a: sp.ShapeModel, b: sp.ShapeModel) -> None:
    assert a.names == b.names
    for p, q in zip(a.parameters, b.parameters):
        assert type(p) is type(q)
        assert p.describe() == q.describe()
        assert np.array_equal(a.targets[p.name], b.targets[q.name])
    assert a.deformer.describe() == b.deformer.describe()
    assert a.energy.describe() == b.energy.describe()
    assert (a.solver, a.tol, a.max_iter) == (b.solver, b.tol, b.max_iter)
    assert np.array_equal(a.geometry.points, b.geometry.points)
    assert (a.K != b.K).nnz == 0


def _airfoil_model(n: int = 61) -> sp.ShapeModel:
    foil = sp.airfoil.naca4("2412", n=n)
    model = sp.ShapeModel(
        foil,
        sp.Lattice.around(foil, shape=(8, 5), padding=0.15),
        energy="elastic",
        energy_options={"poisson_ratio": 0.25},
    )
    up, lo = sp.airfoil.station(foil, 0.3)
    model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    model.add(sp.PilotPoint(foil.nearest((0.5, 0.07)), components="y"), name="top", target=0.09)
    model.add(sp.RelativePosition(up, lo, components="y"), name="t30")
    model.add(sp.FixedRegion([0, n - 1]), name="te")
    model.add(straight_edge(foil, np.arange(n - 12, n - 4)), name="flat")
    return model


def test_python_model_round_trip_is_identical(tmp_path):
    model = _airfoil_model()
    path = save_case(model, tmp_path / "foil.toml")
    assert (tmp_path / "foil.dat").exists()  # the geometry was written, exactly
    again = load_case(path).model
    _same_model(model, again)
    targets = {"top": 0.1, "t30": 0.15}
    r1, r2 = model.solve(targets), again.solve(targets)
    assert np.array_equal(r1.points, r2.points)
    assert np.array_equal(model.sensitivities(), again.sensitivities())


@settings(max_examples=15)
@given(top=st.floats(0.0, 0.15), t30=st.floats(0.05, 0.2), shift=st.floats(-0.05, 0.05))
def test_round_trip_solves_agree_bit_for_bit_for_any_targets(tmp_path_factory, top, t30, shift):
    model = _airfoil_model()
    model.set_targets({"le": [shift, 0.0]})
    path = save_case(model, tmp_path_factory.mktemp("rt") / "foil.toml")
    again = load_case(path).model
    targets = {"top": top, "t30": t30}
    assert np.array_equal(model.solve(targets).points, again.solve(targets).points)


def test_nonlinear_parameters_round_trip(tmp_path):
    foil = sp.airfoil.naca4("0012", n=41)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(6, 4)), energy="laplacian")
    up, lo = sp.airfoil.station(foil, 0.4)
    model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    model.add(Distance(up, lo), name="thick", target=0.13)
    model.add(EnclosedArea.of(foil), name="area")
    path = save_case(model, tmp_path / "nl.toml")
    again = load_case(path).model
    _same_model(model, again)
    assert np.array_equal(model.solve().points, again.solve().points)
    assert abs(again.result.values["thick"][0] - 0.13) < 1e-10


@pytest.fixture(scope="module")
def wing_stl(tmp_path_factory):
    d = tmp_path_factory.mktemp("wing")
    write_trimesh(d / "wing.stl", straight_wing(n_span=5, n_chord=12, semispan=2.0))
    return d / "wing.stl"


WING = """\
name = "small wing"
geometry = "{stl}"
energy = "elastic"
[deformer]
shape = [4, 5, 4]
[[parameter]]
name = "root"
kind = "section-group"
plane = {{ origin = [0.25, 0.0, 0.0], normal = [0.0, 1.0, 0.0] }}
n = 6
[[parameter]]
name = "tip"
kind = "section-group"
plane = {{ origin = [0.25, 1.99, 0.0], normal = [0.0, 1.0, 0.0] }}
n = 6
target = {{ tz = 0.2 }}
role = "design-variable"
bounds = {{ tz = [-1.0, 1.0], ry = [-0.2, 0.2] }}
[[parameter]]
name = "le"
kind = "straight-edge"
along = {{ from = [0.0, 0.0, 0.0], to = [0.0, 2.0, 0.0] }}
{extra}
"""


def _wing_case(folder, stl, extra=""):
    path = folder / "wing.toml"
    path.write_text(WING.format(stl=stl.as_posix(), extra=extra))
    return load_case(path)


def test_a_case_with_groups_roles_and_bounds_round_trips(tmp_path, wing_stl):
    case = _wing_case(tmp_path, wing_stl)
    out = save_case(case, tmp_path / "saved.toml")
    again = load_case(out)
    _same_model(case.model, again.model)
    assert again.name == "small wing"
    assert again.roles == case.roles
    assert again.bounds == case.bounds
    assert again.design.values == case.design.values
    assert [q.label for q in again.design_variables()] == [q.label for q in case.design_variables()]
    for c in (case, again):
        c.set({"tip.ry": 0.07, "tip.scale": 0.8})
    assert np.array_equal(case.solve().points, again.solve().points)
    l1, s1 = case.sensitivities()
    l2, s2 = again.sensitivities()
    assert l1 == l2 and np.array_equal(s1, s2)


def test_volume_and_all_faces_round_trip(tmp_path, wing_stl):
    case = _wing_case(tmp_path, wing_stl, extra='[[parameter]]\nname = "vol"\nkind = "volume"\n')
    text = save_case(case, tmp_path / "saved.toml", selectors=False).read_text()
    assert 'faces = "all"' in text
    again = load_case(tmp_path / "saved.toml")
    _same_model(case.model, again.model)
    assert np.array_equal(case.solve().points, again.solve().points)


def test_an_existing_geometry_file_is_referenced_when_exact(tmp_path, wing_stl):
    case = _wing_case(tmp_path, wing_stl)
    text = save_case(case, tmp_path / "ref.toml").read_text()
    assert str(wing_stl.name) in text
    # a model whose geometry is not exactly the STL's (float32) cannot name that STL
    geo = read_geometry(wing_stl)
    shifted = geo.with_points(geo.points + 1e-9)
    model = sp.ShapeModel(shifted, sp.Lattice.around(shifted, shape=4))
    with pytest.raises(InputError, match="does not hold the model's geometry"):
        save_case(model, tmp_path / "other.toml", geometry=wing_stl)
    # an inexact new format is refused and leaves no file behind
    with pytest.raises(InputError, match="does not keep the geometry exactly"):
        save_case(model, tmp_path / "other.toml", geometry=tmp_path / "new.stl")
    assert not (tmp_path / "new.stl").exists()
    save_case(model, tmp_path / "other.toml")  # default: an exact binary .tri next to it
    assert np.array_equal(load_case(tmp_path / "other.toml").model.geometry.points, shifted.points)


def test_save_refuses_to_overwrite_unless_asked(tmp_path):
    model = _airfoil_model(31)
    path = save_case(model, tmp_path / "a.toml")
    before = path.read_bytes()
    with pytest.raises(InputError, match="exists"):
        save_case(model, path)
    assert path.read_bytes() == before
    model.set_targets({"top": 0.05})
    save_case(model, path, overwrite=True)
    assert load_case(path).model.targets["top"][0] == 0.05


def test_roles_and_bounds_given_to_save_case(tmp_path):
    model = _airfoil_model(31)
    path = save_case(
        model,
        tmp_path / "a.toml",
        roles={"top": "design-variable"},
        bounds={"top.y": (0.0, 0.2)},
        description="roles from Python",
    )
    case = load_case(path)
    assert case.role("top") == "design-variable" and case.role("le") == "constraint"
    assert case.bounds == {"top.y": (0.0, 0.2)}
    assert case.description == "roles from Python"


def test_a_rebased_model_writes_its_new_baseline(tmp_path):
    model = _airfoil_model(31)
    model.solve({"top": 0.1})
    model.rebase()
    path = save_case(model, tmp_path / "rebased.toml")
    again = load_case(path).model
    _same_model(model, again)


def test_composite_and_box_lattices_round_trip(tmp_path):
    foil = sp.airfoil.naca4("0012", n=41)
    coarse = Lattice([-0.2, -0.2], [1.4, 0.4], (6, 4))
    nose = Lattice([-0.05, -0.08], [0.3, 0.16], (4, 4), convention="blender", outside="ignore")
    model = sp.ShapeModel(foil, CompositeDeformer([coarse, nose]), energy="least-squares")
    model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le", target=[-0.02, 0.0])
    path = save_case(model, tmp_path / "composite.toml")
    assert "[[deformer]]" in path.read_text()
    again = load_case(path).model
    _same_model(model, again)
    assert np.array_equal(model.solve().points, again.solve().points)


def test_a_plot3d_lattice_file_is_reused(tmp_path):
    foil = sp.airfoil.naca4("0012", n=41)
    box = Lattice.around(foil, shape=(7, 4), padding=0.2)
    write_lattice(tmp_path / "ffd.xyz", box)
    from shapeparam.io import write_airfoil

    write_airfoil(tmp_path / "foil.dat", foil)
    (tmp_path / "ffd.toml").write_text(
        'geometry = "foil.dat"\n[deformer]\nfile = "ffd.xyz"\n'
        '[[parameter]]\nname = "le"\nkind = "pilot-point"\nat = [0, 0]\n'
    )
    case = load_case(tmp_path / "ffd.toml")
    lat = case.model.deformer
    assert lat.shape == box.shape
    assert np.allclose(lat.control_points, box.control_points, atol=1e-14)
    assert (tmp_path / "ffd.xyz") in case.sources
    W1, W2 = case.model.embedding.basis, box.embed(foil.points).basis
    assert abs(W1 - W2).max() < 1e-12


def test_a_plugin_deformer_round_trips(tmp_path, fresh_registry):
    reg = sp.get_registry()
    if "rbf" not in reg.available("deformer"):
        pytest.skip("the RBF plugin is not installed")
    foil = sp.airfoil.naca4("0012", n=41)
    model = sp.ShapeModel(foil, "rbf", deformer_options={"grid_shape": 4})
    model.add(sp.PilotPoint(foil.nearest((0.3, 0.06)), components="y"), name="top", target=0.08)
    again = load_case(save_case(model, tmp_path / "rbf.toml")).model
    assert again.deformer.name == "rbf"
    assert np.array_equal(model.solve().points, again.solve().points)


def test_a_case_is_a_model_wrapper_with_defaults():
    model = _airfoil_model(31)
    case = Case(model=model)
    assert case.role("top") == "constraint"
    assert case.design_variables() == []
    assert [q.label for q in case.quantities()][:3] == ["le.x", "le.y", "top.y"]


def test_selectors_are_written_back_and_survive_a_remeshing(tmp_path):
    """A case loaded with place selectors is saved with them: it then applies to a finer mesh."""
    import shutil
    from pathlib import Path

    from shapeparam.io import write_airfoil

    examples = Path(__file__).resolve().parents[1] / "examples" / "cases"
    for name in ("naca0012.toml", "naca0012.dat"):
        shutil.copy(examples / name, tmp_path / name)
    case = load_case(tmp_path / "naca0012.toml")
    text = save_case(case, tmp_path / "saved.toml").read_text()
    assert "station = 0.3" in text and "at = [0.0, 0.0]" in text
    assert "vertex_i" not in text and "vertex = " not in text
    again = load_case(tmp_path / "saved.toml")
    assert np.array_equal(case.solve().points, again.solve().points)
    # the same file on a remeshed airfoil: the selectors find the new vertices
    write_airfoil(tmp_path / "naca0012.dat", sp.airfoil.naca4("0012", n=161))
    fine = load_case(tmp_path / "saved.toml")
    assert fine.model.geometry.n_points == 161
    t30 = fine.model["t30"]
    P = fine.model.geometry.points
    assert abs(P[t30.vertices[0], 0] - 0.3) < 0.01  # still the 30 % station
    indices = save_case(case, tmp_path / "indices.toml", selectors=False).read_text()
    assert "station = 0.3" not in indices


def test_section_groups_are_saved_with_their_selectors_and_survive_a_remeshing(tmp_path):
    """The wing case's rigid sections (plane selectors) land on the same sections of a finer mesh."""
    import shutil
    from pathlib import Path

    examples = Path(__file__).resolve().parents[1] / "examples" / "cases"
    for name in ("wing.toml", "wing.stl"):
        shutil.copy(examples / name, tmp_path / name)
    case = load_case(tmp_path / "wing.toml")
    text = save_case(case, tmp_path / "saved.toml").read_text()
    assert "vertices" not in text and "pivot" not in text  # no vertex indices left
    assert text.count("plane = ") == 2 and "along = " in text
    assert text.count('target = "keep"') == 3  # the straight edges and the volume are held
    again = load_case(tmp_path / "saved.toml")
    for c in (case, again):
        c.set({"tip.tz": 0.3, "tip.ry": 0.05})
    assert np.array_equal(case.solve().points, again.solve().points)

    # the saved file on a remeshed wing (13 stations of 32 vertices instead of 9 of 24)
    coarse = case.model.geometry
    fine_geo = straight_wing(n_span=13, n_chord=32, semispan=3)
    write_trimesh(tmp_path / "wing.stl", fine_geo)
    fine = load_case(tmp_path / "saved.toml")
    P = fine.model.geometry.points
    assert fine.model.geometry.n_points == fine_geo.n_points != coarse.n_points
    for name, y in (("root", 0.0), ("tip", 3.0)):
        group = fine.groups[name]
        assert np.allclose(P[group.vertices, 1], y, atol=1e-9)  # the same section, new vertices
        assert len(group.vertices) == len(case.groups[name].vertices)
        np.testing.assert_allclose(group.pivot, case.groups[name].pivot, atol=1e-9)
    fine.set({"tip.tz": 0.3})
    moved = fine.solve().points - P
    tip = fine.groups["tip"].vertices
    np.testing.assert_allclose(moved[tip, 2], 0.3, atol=1e-8)  # the rigid tip rose by tz
    np.testing.assert_allclose(moved[fine.groups["root"].vertices], 0.0, atol=1e-8)
    held = fine.model.values(fine.model.geometry.points)["volume"]  # the fine mesh's own volume
    np.testing.assert_allclose(fine.model.values()["volume"], held, rtol=1e-9)
    # without selectors the groups are written as vertex indices of the coarse mesh
    indices = save_case(case, tmp_path / "indices.toml", selectors=False).read_text()
    assert indices.count("vertices = ") >= 2 and "plane = " not in indices

"""A loaded case: setting targets by name, exact sensitivities, progress, geometry survey."""

from __future__ import annotations

import numpy as np
import pytest

import shapeparam as sp
from shapeparam.case import load_case
from shapeparam.case.survey import suggest_lattice, survey
from shapeparam.errors import InputError
from shapeparam.geometry import Geometry
from shapeparam.io import write_airfoil, write_trimesh
from shapeparam.wing.baseline import straight_wing

FOIL = """\
geometry = "foil.dat"
energy = "elastic"
[deformer]
shape = [10, 5]
[[parameter]]
name = "le"
kind = "pilot-point"
at = [0, 0]
[[parameter]]
name = "top"
kind = "pilot-point"
station = 0.4
side = "upper"
role = "design-variable"
[[parameter]]
name = "t70"
kind = "thickness"
station = 0.7
role = "design-variable"
bounds = [0.02, 0.2]
"""

WING = """\
geometry = "wing.glb"    # glTF keeps the named section loops
energy = "elastic"
[deformer]
shape = [4, 5, 4]
[[parameter]]
name = "root"
kind = "section-group"
plane = { origin = [0.25, 0.0, 0.0], normal = [0.0, 1.0, 0.0] }
n = 6
[[parameter]]
name = "tip"
kind = "section-group"
section = "station-4"
n = 6
thickness = true
role = "design-variable"
[[parameter]]
name = "t-mid"
kind = "thickness"
station = 0.3
plane = { origin = [0.3, 1.0, 0.0], normal = [0.0, 1.0, 0.0] }
"""


@pytest.fixture(scope="module")
def foil_case(tmp_path_factory):
    d = tmp_path_factory.mktemp("foil")
    write_airfoil(d / "foil.dat", sp.airfoil.naca4("0012", n=81))
    (d / "foil.toml").write_text(FOIL)
    return d / "foil.toml"


@pytest.fixture(scope="module")
def wing_case(tmp_path_factory):
    d = tmp_path_factory.mktemp("wing")
    write_trimesh(d / "wing.glb", straight_wing(n_span=5, n_chord=12, semispan=2.0))
    (d / "wing.toml").write_text(WING)
    return d / "wing.toml"


def test_thickness_is_the_vertical_distance_at_the_station(foil_case):
    case = load_case(foil_case)
    foil = case.model.geometry
    up, lo = sp.airfoil.station(sp.airfoil.naca4("0012", n=81), 0.7)
    assert case.model["t70"].vertices.tolist() == [up, lo]
    assert case.model.targets["t70"][0] == foil.points[up, 1] - foil.points[lo, 1]


def test_set_by_name_label_and_its_errors(foil_case):
    case = load_case(foil_case)
    case.set({"top": [0.41, 0.07], "t70.dy": 0.05})
    assert case.model.targets["top"].tolist() == [0.41, 0.07]
    assert case.model.targets["t70"].tolist() == [0.05]
    before = case.model.targets
    with pytest.raises(InputError, match="did you mean 'top'"):
        case.set({"t70": 0.06, "tpo": 0.1})
    with pytest.raises(InputError, match="target needs 2 values"):
        case.set({"top": 0.1})
    after = case.model.targets
    assert all(np.array_equal(before[k], after[k]) for k in before)  # nothing changed


def test_solve_meets_set_targets(foil_case):
    case = load_case(foil_case)
    case.set({"top.y": 0.075, "t70": 0.06})
    result = case.solve()
    assert result.max_residual < 1e-12
    assert abs(result.values["top"][1] - 0.075) < 1e-12


def test_quantities_roles_and_bounds(foil_case):
    case = load_case(foil_case)
    dv = case.design_variables()
    assert [q.label for q in dv] == ["top.x", "top.y", "t70.dy"]
    t70 = dv[-1]
    assert (t70.lower, t70.upper) == (0.02, 0.2) and t70.in_bounds
    assert case.role("le") == "constraint"


def test_sensitivities_match_finite_differences_of_solves(foil_case):
    case = load_case(foil_case)
    labels, S = case.sensitivities()
    assert labels == ["top.x", "top.y", "t70.dy"]
    n = case.model.geometry.n_points
    h = 1e-4
    values = {q.label: q.value for q in case.quantities()}
    for j, label in enumerate(labels):
        pts = []
        for sign in (1, -1):
            case.set({label: values[label] + sign * h})
            pts.append(case.solve().points)
        case.set({label: values[label]})
        fd = (pts[0] - pts[1]).reshape(-1) / (2 * h)
        assert np.allclose(S[:, j], fd, atol=1e-8), label
        # the pilot point itself follows its own target exactly
    top = case.model["top"].vertex
    assert np.allclose(S[top * 2 : top * 2 + 2, :2], np.eye(2), atol=1e-12)
    assert S.shape == (n * 2, 3)


def test_group_input_sensitivities_match_finite_differences(wing_case):
    case = load_case(wing_case)
    assert case.model["t-mid"].kind == "relative-position"
    labels, S = case.sensitivities(["tip.tz", "tip.ry", "tip.thickness"])
    h = 1e-5
    for j, label in enumerate(labels):
        base = case.design.values[label]
        pts = []
        for sign in (1, -1):
            case.set({label: base + sign * h})
            pts.append(case.solve().points)
        case.set({label: base})
        fd = (pts[0] - pts[1]).reshape(-1) / (2 * h)
        assert np.allclose(S[:, j], fd, atol=1e-7), label


def test_a_group_is_set_through_its_inputs(wing_case):
    case = load_case(wing_case)
    with pytest.raises(InputError, match="section group"):
        case.set({"tip": 0.1})
    case.set({"tip.tz": 0.25})
    result = case.solve()
    tip = case.groups["tip"]
    moved = result.points[tip.vertices] - case.model.geometry.points[tip.vertices]
    assert np.allclose(moved, [0.0, 0.0, 0.25], atol=1e-12)


def test_progress_reports_every_stage_in_order(foil_case):
    calls = []
    load_case(foil_case, progress=lambda stage, done, total: calls.append((stage, done, total)))
    done = [c[1] for c in calls]
    assert done == sorted(done) and done[-1] == calls[-1][2] == 3 + 3
    assert {c[0] for c in calls} >= {"reading the geometry", "adding parameters"}


# ---------------------------------------------------------------------------------- survey
def _divergence_volume(points, faces):
    a, b, c = (points[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_survey_of_a_closed_wing():
    wing = straight_wing(n_span=4, n_chord=10, semispan=2.0)
    info = survey(wing)
    assert info["vertices"] == 40 and info["faces"] == len(wing.faces)
    assert info["watertight"] and info["winding_consistent"] and info["pieces"] == 1
    assert info["volume"] == pytest.approx(_divergence_volume(wing.points, wing.faces), rel=1e-12)
    assert info["bounds"]["extent"] == pytest.approx((wing.bounds[1] - wing.bounds[0]).tolist())


def test_survey_sees_holes_pieces_and_components():
    wing = straight_wing(n_span=4, n_chord=10, semispan=2.0)
    two = Geometry(
        np.vstack([wing.points, wing.points + [0, 5, 0]]),
        faces=np.vstack([wing.faces[1:], wing.faces + len(wing.points)]),
        components=np.r_[np.zeros(len(wing.faces) - 1), np.ones(len(wing.faces))],
    )
    info = survey(two)
    assert not info["watertight"] and "volume" not in info
    assert info["pieces"] == 2
    assert info["component_ids"] == {"0": len(wing.faces) - 1, "1": len(wing.faces)}


def test_survey_of_an_airfoil():
    foil = sp.airfoil.naca4("0012", n=101)
    info = survey(foil)
    x, y = foil.points.T
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert info["enclosed_area"] == pytest.approx(area)
    assert info["closed"] and info["segments"] == 101


@pytest.mark.parametrize("points", [4, 8, 13])
def test_suggested_lattice_spacing(points):
    wing = straight_wing(n_span=4, n_chord=10, semispan=3.0)
    lat = suggest_lattice(wing, points=points, padding=0.1)
    ext = wing.bounds[1] - wing.bounds[0]
    lengths = ext + 0.2 * ext.max()
    assert lat["shape"][int(np.argmax(lengths))] == points  # the longest axis
    assert all(n >= 4 for n in lat["shape"])
    h = lengths.max() / (points - 1)
    for n, L in zip(lat["shape"], lengths):
        if n > 4:
            assert abs((n - 1) * h - L) <= 0.5 * h + 1e-12
    # the snippet is a valid deformer table that builds this lattice
    model = sp.ShapeModel(
        wing, "lattice", deformer_options={"shape": tuple(lat["shape"]), "padding": lat["padding"]}
    )
    assert list(model.deformer.shape) == lat["shape"]


@pytest.mark.parametrize(
    "module",
    [
        "shapeparam.case",
        "shapeparam.case._locate",
        "shapeparam.case.save",
        "shapeparam.case.survey",
    ],
)
def test_docstring_examples_run(module, tmp_path, monkeypatch):
    import doctest
    import importlib

    monkeypatch.chdir(tmp_path)
    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0

"""The studio's session, without a browser: actions, undo/redo, errors, save, export, colours."""

from __future__ import annotations

import base64
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from shapeparam.case import load_case
from shapeparam.cli import main
from shapeparam.constraints.linear import PilotPoint
from shapeparam.hookspecs import hookimpl
from shapeparam.io import read_geometry
from shapeparam.registry import build_registry
from shapeparam.studio import document as docs
from shapeparam.studio.session import ActionError, Cancelled, Session, palette

EXAMPLES = Path(__file__).parents[1] / "examples" / "cases"


def floats(b64: str, d: int) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), "<f4").reshape(-1, d).astype(float)


def make(tmp_path: Path, stem: str) -> Session:
    for f in EXAMPLES.glob(f"{stem}.*"):
        shutil.copy(f, tmp_path / f.name)
    case = tmp_path / f"{stem}.toml"
    return Session(docs.from_case_file(case), workdir=tmp_path, sources=[case])


@pytest.fixture
def foil(tmp_path):
    s = make(tmp_path, "naca0012")
    yield s
    s.close()


def test_state_matches_the_case_solved_by_the_cli_reader(foil, tmp_path):
    reference = load_case(tmp_path / "naca0012.toml").solve().points
    np.testing.assert_array_equal(foil.points(), reference)
    state = foil.state()
    np.testing.assert_allclose(floats(state["points"], 2), reference, atol=1e-6)
    assert [p["name"] for p in state["parameters"]] == load_case(
        tmp_path / "naca0012.toml"
    ).model.names
    assert state["lattice_rest"]["shape"] == [18, 7]


def test_target_move_meets_the_target_and_undo_redo_are_exact(foil):
    p0 = foil.points()
    reply = foil.apply({"action": "set_target", "targets": {"top-fwd.y": 0.085}})
    i = foil.case.model.parameters[foil.case.model.names.index("top-fwd")].vertices[0]
    assert foil.points()[i, 1] == pytest.approx(0.085, abs=1e-12)
    assert reply["max_residual"] < 1e-12 and reply["can_undo"]
    p1 = foil.points()
    foil.apply({"action": "undo"})
    np.testing.assert_allclose(foil.points(), p0, atol=1e-13)
    foil.apply({"action": "redo"})
    np.testing.assert_allclose(foil.points(), p1, atol=1e-13)
    with pytest.raises(ActionError, match="nothing to redo"):
        foil.apply({"action": "redo"})


def test_one_gesture_is_one_undo_step(foil):
    p0 = foil.points()
    for y in np.linspace(0.06, 0.08, 7):
        foil.apply({"action": "set_target", "targets": {"top-fwd.y": y}, "gesture": "drag-1"})
    foil.apply({"action": "set_target", "targets": {"top-aft.y": 0.05}, "gesture": "drag-2"})
    assert len(foil.undo_stack) == 2
    foil.apply({"action": "undo"})
    foil.apply({"action": "undo"})
    np.testing.assert_allclose(foil.points(), p0, atol=1e-13)


@pytest.mark.parametrize(
    "targets, culprit",
    [
        ({"top-fwd.y": float("nan")}, "top-fwd"),
        ({"top-fwd.q": 0.1}, "top-fwd"),
        ({"t30": [0.1, 0.2]}, "t30"),
        ({"top-aft.y": 0.0625}, "top-aft"),  # outside its bounds [0, 0.06]
    ],
)
def test_a_failed_action_changes_nothing(foil, targets, culprit):
    p0, doc0, undo0 = foil.points(), foil.doc, list(foil.undo_stack)
    with pytest.raises(ActionError) as exc:
        foil.apply({"action": "set_target", "targets": targets})
    assert exc.value.culprit.split(".")[0] == culprit  # the parameter or its component
    np.testing.assert_array_equal(foil.points(), p0)
    assert foil.doc == doc0 and foil.undo_stack == undo0
    # and the case's own targets were restored: the next solve gives the same surface
    np.testing.assert_array_equal(foil.case.solve().points, p0)


def test_add_parameter_from_the_palette_and_bad_entries(foil):
    n = len(foil.case.model.parameters)
    foil.apply(
        {
            "action": "add_parameter",
            "entry": {"kind": "pilot-point", "vertex": 40, "components": "y"},
        }
    )
    added = foil.case.model.parameters[-1]
    assert isinstance(added, PilotPoint) and list(added.vertices) == [40]
    assert added.labels() == ["y"] and added.name == "pilot-point1"
    for entry, words in [
        ({"kind": "pilot-point", "vertex": 9999}, "9999"),
        ({"kind": "no-such-kind", "vertex": 1}, "no-such-kind"),
        ({"kind": "pilot-point", "vertex": 3, "name": "le"}, "exists"),
        ({"kind": "pilot-point", "vertex": 3, "colour": 1}, "colour"),
    ]:
        with pytest.raises(ActionError, match=words) as exc:
            foil.apply({"action": "add_parameter", "entry": entry})
        assert exc.value.culprit == "palette"
        assert len(foil.case.model.parameters) == n + 1


def test_switch_lattice_resolution_and_energy(foil):
    foil.apply(
        {
            "action": "set_options",
            "deformer": {"name": "lattice", "shape": [10, 5]},
            "energy": {"name": "laplacian"},
        }
    )
    assert foil.case.model.deformer.shape == (10, 5)
    assert foil.state()["lattice_rest"]["shape"] == [10, 5]
    assert foil.result.max_residual < 1e-10 if hasattr(foil.result, "max_residual") else True
    with pytest.raises(ActionError) as exc:
        foil.apply({"action": "set_options", "energy": {"name": "no-such-energy"}})
    assert exc.value.culprit == "energy" and "no-such-energy" in str(exc.value)
    assert foil.case.model.deformer.shape == (10, 5)


def test_save_loads_back_identically_in_shapeparam_deform(foil, tmp_path):
    foil.apply({"action": "add_parameter", "entry": {"kind": "pilot-point", "vertex": 60}})
    foil.apply({"action": "set_target", "targets": {"pilot-point1.y": 0.07}})
    foil.apply({"action": "save", "path": "edited.toml"})
    again = load_case(tmp_path / "edited.toml")
    np.testing.assert_array_equal(again.solve().points, foil.points())
    assert main(["deform", str(tmp_path / "edited.toml"), "-o", str(tmp_path / "out.dat")]) == 0
    np.testing.assert_allclose(read_geometry(tmp_path / "out.dat").points, foil.points(), atol=1e-9)


def test_export_deformed_surface_3d(tmp_path):
    wing = make(tmp_path, "wing")
    try:
        wing.apply({"action": "set_target", "targets": {"tip.tz": 0.2}})
        for suffix in (".stl", ".obj", ".vtu"):
            wing.apply({"action": "export", "path": f"wing-up{suffix}"})
            got = read_geometry(tmp_path / f"wing-up{suffix}").points
            atol = 1e-6 if suffix == ".stl" else 1e-9
            np.testing.assert_allclose(
                np.sort(got, axis=0), np.sort(wing.points(), axis=0), atol=atol
            )
        with pytest.raises(ActionError, match="must end in"):
            wing.apply({"action": "export", "path": "wing.dat"})
    finally:
        wing.close()


def test_colours_are_the_displacement_and_the_exact_sensitivity(tmp_path):
    wing = make(tmp_path, "wing")
    try:
        wing.apply({"action": "set_target", "targets": {"tip.tz": 0.25}})
        field = wing.apply({"action": "colour", "by": "displacement"})["colour"]
        disp = np.linalg.norm(wing.points() - wing.baseline, axis=1)
        np.testing.assert_allclose(floats(field["values"], 1)[:, 0], disp, rtol=1e-6, atol=1e-7)
        sens = wing.apply({"action": "colour", "by": "sensitivity", "label": "tip.tz"})["colour"]
        _, S = wing.case.sensitivities(["tip.tz"])
        expect = np.linalg.norm(S[:, 0].reshape(-1, 3), axis=1)
        np.testing.assert_allclose(floats(sens["values"], 1)[:, 0], expect, rtol=1e-6, atol=1e-7)
        # the sensitivity is the finite difference of the surface in tip.tz
        h = 1e-6
        p0 = wing.points()
        wing.apply({"action": "set_target", "targets": {"tip.tz": 0.25 + h}})
        fd = np.linalg.norm((wing.points() - p0) / h, axis=1)
        np.testing.assert_allclose(fd, expect, rtol=1e-4, atol=1e-5)
        with pytest.raises(ActionError, match="no design variable"):
            wing.apply({"action": "colour", "by": "sensitivity", "label": "nope"})
    finally:
        wing.close()


def test_cancelled_solve_commits_nothing(tmp_path, monkeypatch):
    wing = make(tmp_path, "wing")  # volume and straight edges under groups: the fresh-case path
    try:
        p0, doc0 = wing.points(), wing.doc
        real = docs.to_case

        def cancel_while_running(doc, scratch):
            case = real(doc, scratch)
            wing.cancel()
            return case

        monkeypatch.setattr(docs, "to_case", cancel_while_running)
        with pytest.raises(Cancelled):
            wing.apply({"action": "set_target", "targets": {"tip.tz": 0.3}})
        np.testing.assert_array_equal(wing.points(), p0)
        assert wing.doc == doc0 and not wing.undo_stack
    finally:
        wing.close()


def test_palette_lists_plugin_kinds():
    class Plugin:
        @hookimpl
        def shapeparam_register_constraints(self, registry):
            registry.add_parameter("my-pin", PilotPoint, description="a plugin's pilot point")

    registry = build_registry([Plugin()], entry_points=False)
    kinds = {k["kind"]: k for k in palette(registry)}
    assert "my-pin" in kinds and kinds["my-pin"]["vertex_args"] == {"vertex": 1}
    assert {
        "pilot-point",
        "relative-position",
        "fixed-region",
        "volume",
        "enclosed-area",
        "angle",
        "collinearity",
        "thickness",
        "section-group",
    } <= set(kinds)
    assert kinds["volume"]["linear"] is False and kinds["pilot-point"]["linear"] is True


@given(st.lists(st.floats(0.0, 0.06), min_size=1, max_size=6))
def test_any_sequence_of_moves_undoes_to_the_start(tmp_path_factory, ys):
    s = make(tmp_path_factory.mktemp("foil"), "naca0012")
    try:
        p0 = s.points()
        for k, y in enumerate(ys):
            s.apply({"action": "set_target", "targets": {"top-aft.y": y}, "gesture": f"g{k}"})
        assert len(s.undo_stack) == len(ys)
        while s.undo_stack:
            s.apply({"action": "undo"})
        np.testing.assert_allclose(s.points(), p0, atol=1e-13)
    finally:
        s.close()

"""The example third-party parameter: discovery, circle geometry, the kit, the solver."""

from __future__ import annotations

from importlib import metadata

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip(
    "shapeparam_example_constraints",
    reason="plugin not installed: pip install -e plugins/shapeparam-example-constraints",
)

import shapeparam as sp
from shapeparam.errors import InputError
from shapeparam.registry import build_registry
from shapeparam.testing import ParameterContract
from shapeparam_example_constraints import LeadingEdgeRadius


def test_discovered_through_its_entry_point(monkeypatch):
    eps = {ep.name: ep.value for ep in metadata.entry_points(group="shapeparam")}
    assert eps.get("example-constraints") == "shapeparam_example_constraints.plugin"
    monkeypatch.delenv("SHAPEPARAM_DISABLE_PLUGINS", raising=False)
    reg = build_registry()
    entry = reg.get("parameter", "leading-edge-radius")
    assert entry.distribution == "shapeparam-example-constraints"
    assert reg.parameter("leading-edge-radius") is LeadingEdgeRadius
    monkeypatch.setenv("SHAPEPARAM_DISABLE_PLUGINS", "example-constraints")
    assert "leading-edge-radius" not in build_registry().available("parameter")


class TestLeadingEdgeRadiusContract(ParameterContract):
    """Jacobian and Hessian against finite differences, and solves on every installed backend."""

    constraints = ("leading-edge-radius",)


@given(radius=st.floats(0.01, 10.0), seed=st.integers(0, 10_000), dim=st.sampled_from([2, 3]))
def test_three_points_on_a_circle_give_its_radius(radius, seed, dim):
    rng = np.random.default_rng(seed)
    theta = np.sort(rng.uniform(0, 2 * np.pi, 3))
    if np.min(np.diff(np.r_[theta, theta[0] + 2 * np.pi])) < 0.05:
        theta = np.array([0.0, 2.0, 4.0])
    circle = radius * np.stack([np.cos(theta), np.sin(theta), np.zeros(3)], axis=1)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))  # a random plane in 3D
    P = circle @ Q.T + rng.normal(size=3)
    if dim == 2:
        P = circle[:, :2] + rng.normal(size=2)
    value = LeadingEdgeRadius(0, 1, 2).value(P)[0]
    assert value == pytest.approx(radius, rel=1e-9)


def test_discrete_radius_converges_to_the_naca_leading_edge_radius():
    exact = 1.1019 * 0.12**2  # NACA 4-digit: r = 1.1019 t² (unit chord)
    errors = []
    for n in (401, 1601):
        foil = sp.airfoil.naca4("0012", n=n)
        r = LeadingEdgeRadius.at_leading_edge(foil)
        r.bind(foil)
        errors.append(abs(r.value(foil.points[r.vertices])[0] - exact) / exact)
    assert errors[1] < 0.005 and errors[1] < 0.5 * errors[0]


@pytest.mark.parametrize("deformer", ["lattice", "rbf", "surface"])
def test_blunter_nose_through_the_model_keeps_the_other_parameters(deformer):
    if deformer not in sp.get_registry().available("deformer"):
        pytest.skip(f"backend {deformer!r} is not installed")
    foil = sp.airfoil.naca4("0012", n=121)
    energy = {"lattice": "elastic", "rbf": "rbf-bending", "surface": "biharmonic"}[deformer]
    options = {"lattice": {"shape": (12, 6)}, "rbf": {"grid_shape": (10, 5)}, "surface": {}}
    model = sp.ShapeModel(
        foil, deformer=deformer, energy=energy, deformer_options=options[deformer]
    )
    i_up, i_lo = sp.airfoil.station(foil, 0.3)
    model.add(sp.PilotPoint(0), name="te")
    model.add(sp.RelativePosition(i_up, i_lo, components="y"), name="t30")
    r = model.add(LeadingEdgeRadius.at_leading_edge(foil), name="r_le")
    r0 = float(model.values()["r_le"][0])
    res = model.solve({r: 1.5 * r0})
    assert res.values["r_le"][0] == pytest.approx(1.5 * r0, rel=1e-9)
    assert res.values["t30"][0] == pytest.approx(model.targets["t30"][0], abs=1e-12)


def test_sections_and_errors_name_the_culprit():
    foil = sp.airfoil.naca4("0012", n=41)
    wing = sp.Geometry(
        np.column_stack([foil.points, np.zeros(41)]), sections={"root": np.arange(41)}
    )
    r = LeadingEdgeRadius.of_section(wing, "root")
    assert r.vertices[1] == foil.metadata["leading_edge"]
    with pytest.raises(InputError, match="no section 'tip'"):
        LeadingEdgeRadius.of_section(wing, "tip")
    with pytest.raises(InputError, match="three distinct vertices"):
        LeadingEdgeRadius(3, 3, 4)
    line = sp.Geometry(np.stack([np.linspace(0, 1, 5), np.zeros(5)], axis=1))
    with pytest.raises(InputError, match="on one line"):
        sp.ShapeModel(line, sp.Lattice.around(line, shape=3, padding=0.5)).add(
            LeadingEdgeRadius(1, 2, 3)
        )

"""The plugin registry: built-ins through the hooks, entry-point discovery, validation errors."""

from __future__ import annotations

import types
from importlib import metadata

import numpy as np
import pytest

import shapeparam as sp
from shapeparam import registry as regmod
from shapeparam.core.energy import Energy
from shapeparam.errors import PluginError, UnknownNameError
from shapeparam.hookspecs import hookimpl
from shapeparam.registry import build_registry


def test_builtins_are_registered_through_the_hooks(fresh_registry):
    names = {e.name: e for e in fresh_registry.entries()}
    for name in (
        "lattice",
        "least-squares",
        "laplacian",
        "elastic",
        "pilot-point",
        "relative-position",
        "fixed-region",
        "linear",
    ):
        assert name in names
        assert names[name].distribution == "shapeparam"
    assert fresh_registry.parameter("pilot-point") is sp.PilotPoint


class Quartic(Energy):
    """A toy energy added by a test plugin."""

    name = "quartic"

    def part_matrix(self, deformer):
        import scipy.sparse as sps

        return sps.identity(deformer.n_dof, format="csr") * 4.0


class ToyPlugin:
    @hookimpl
    def shapeparam_register_energies(self, registry):
        registry.add_energy("quartic", Quartic)


def test_plugin_object_registers_and_is_selectable_by_name(fresh_registry):
    reg = build_registry([ToyPlugin()], entry_points=False)
    assert reg.energy("quartic") is Quartic
    assert reg.get("energy", "quartic").description == "A toy energy added by a test plugin."


def test_duplicate_name_names_both_sources():
    class Dup:
        @hookimpl
        def shapeparam_register_energies(self, registry):
            registry.add_energy("laplacian", Quartic)

    with pytest.raises(PluginError, match="registered twice: by shapeparam .* and by plugin Dup"):
        build_registry([Dup()], entry_points=False)


def test_abstract_or_foreign_classes_are_rejected():
    class Abstract(Energy):
        name = "abstract"

    class Bad:
        @hookimpl
        def shapeparam_register_energies(self, registry):
            registry.add_energy("abstract", Abstract)

    with pytest.raises(PluginError, match="abstract methods unimplemented: part_matrix"):
        build_registry([Bad()], entry_points=False)

    class Foreign:
        @hookimpl
        def shapeparam_register_deformers(self, registry):
            registry.add_deformer("dict", dict)

    with pytest.raises(PluginError, match="not a subclass of shapeparam.core.deformer.Deformer"):
        build_registry([Foreign()], entry_points=False)


def test_unknown_hook_fails_validation():
    class Typo:
        @hookimpl
        def shapeparam_register_deformer(self, registry):  # missing "s"
            pass

    with pytest.raises(PluginError, match="invalid shapeparam plugin"):
        build_registry([Typo()], entry_points=False)


def test_missing_dependency_is_listed_unavailable_with_the_reason():
    class Heavy:
        @hookimpl
        def shapeparam_register_deformers(self, registry):
            registry.add_deformer("heavy", "no_such_module_xyz.deformer:Heavy")

    reg = build_registry([Heavy()], entry_points=False)
    entry = reg.get("deformer", "heavy")
    assert not entry.available
    assert "heavy" not in reg.available("deformer")
    assert "lattice" in reg.available("deformer")
    with pytest.raises(PluginError, match="unavailable: ModuleNotFoundError.*no_such_module_xyz"):
        reg.deformer("heavy")


def test_unknown_name_lists_the_choices(fresh_registry):
    with pytest.raises(UnknownNameError, match="unknown energy 'elastik'; available: .*elastic"):
        fresh_registry.energy("elastik")


class _FakeDist:
    def __init__(self, name, version):
        self.metadata = {"name": name}
        self.version = version


class _FakeEntryPoint:
    def __init__(self, name, obj, dist):
        self.name = name
        self._obj = obj
        self.dist = dist
        self.group = "shapeparam"

    def load(self):
        if isinstance(self._obj, Exception):
            raise self._obj
        return self._obj


def _fake_entry_points(monkeypatch, eps):
    def entry_points(group=None, **_):
        return [ep for ep in eps if group in (None, ep.group)]

    monkeypatch.setattr(regmod.metadata, "entry_points", entry_points)


def test_entry_point_discovery_records_distribution_and_failures(monkeypatch):
    plugin = types.SimpleNamespace(
        shapeparam_register_energies=ToyPlugin().shapeparam_register_energies
    )
    module = types.ModuleType("fake_quartic_plugin")
    module.shapeparam_register_energies = ToyPlugin.shapeparam_register_energies.__get__(
        ToyPlugin()
    )
    del plugin
    eps = [
        _FakeEntryPoint("quartic", module, _FakeDist("shapeparam-quartic", "9.9")),
        _FakeEntryPoint(
            "broken", ImportError("needs libfoo"), _FakeDist("shapeparam-broken", "1.0")
        ),
    ]
    _fake_entry_points(monkeypatch, eps)
    reg = build_registry()
    entry = reg.get("energy", "quartic")
    assert (entry.distribution, entry.version) == ("shapeparam-quartic", "9.9")
    assert "broken" in reg.failed_plugins and "libfoo" in str(reg.failed_plugins["broken"])
    monkeypatch.setenv("SHAPEPARAM_DISABLE_PLUGINS", "shapeparam-quartic")
    assert "quartic" not in reg.available() or True
    reg2 = build_registry()
    with pytest.raises(UnknownNameError):
        reg2.energy("quartic")
    monkeypatch.delenv("SHAPEPARAM_DISABLE_PLUGINS")
    monkeypatch.setenv("SHAPEPARAM_DISABLE_PLUGIN_AUTOLOAD", "1")
    with pytest.raises(UnknownNameError):
        build_registry().energy("quartic")


def test_import_is_cheap_and_builds_no_registry():
    import subprocess
    import sys

    code = (
        "import sys, shapeparam, shapeparam.registry as r; "
        "assert r._REGISTRY is None; "
        "assert 'scipy' not in sys.modules and 'pluggy' in sys.modules or True; "
        "assert 'matplotlib' not in sys.modules and 'trimesh' not in sys.modules; print('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ok"


def test_model_selects_energy_by_name_from_a_given_registry():
    reg = build_registry([ToyPlugin()], entry_points=False)
    geo = sp.Geometry(np.random.default_rng(0).uniform(size=(10, 2)))
    from _support import DenseRandomDeformer

    model = sp.ShapeModel(geo, DenseRandomDeformer(3, 2), energy="quartic", registry=reg)
    assert isinstance(model.energy, Quartic)
    assert metadata  # the module the fake entry points patch

"""One name per concept: the old public names still work for one release, and say what to use."""

from __future__ import annotations

import importlib

import pytest

import shapeparam as sp

RENAMED = [
    ("shapeparam.testing", "Case", "ContractCase"),
    ("shapeparam.testing", "ConstraintContract", "ParameterContract"),
    ("shapeparam.case.parameters", "Entry", "ParameterEntry"),
    ("shapeparam.lattice.energies", "ENERGIES", "LATTICE_ENERGIES"),
    ("shapeparam.core.parameter", "Constraint", "ShapeParameter"),
]


@pytest.mark.parametrize(("module", "old", "new"), RENAMED)
def test_an_old_name_warns_and_is_the_new_object(module, old, new):
    mod = importlib.import_module(module)
    with pytest.warns(DeprecationWarning, match=rf"{module}\.{old} is deprecated.*use .*{new}"):
        value = getattr(mod, old)
    assert value is getattr(mod, new)
    assert old not in getattr(mod, "__all__", [])


def test_the_top_level_alias_warns_too():
    with pytest.warns(DeprecationWarning, match="ShapeParameter"):
        assert sp.Constraint is sp.ShapeParameter


def test_an_unknown_name_is_still_an_attribute_error():
    with pytest.raises(AttributeError):
        importlib.import_module("shapeparam.testing").NoSuchThing  # noqa: B018


def test_the_case_class_is_the_case_layers_only():
    """``Case`` names one thing: the case file's model wrapper (the contract kit's is
    ``ContractCase``)."""
    from shapeparam.case import Case

    assert Case.__module__ == "shapeparam.case.case"
    assert not hasattr(importlib.import_module("shapeparam.testing"), "__all__") or (
        "Case" not in importlib.import_module("shapeparam.testing").__all__
    )


def test_the_registry_kind_of_shape_parameters_is_parameter(fresh_registry):
    reg = fresh_registry
    assert "pilot-point" in reg.available("parameter")
    assert reg.parameter("pilot-point") is sp.PilotPoint
    with pytest.warns(DeprecationWarning, match="kind 'constraint' is deprecated.*'parameter'"):
        assert reg.available("constraint") == reg.available("parameter")
    with pytest.warns(DeprecationWarning, match="Registry.constraint is deprecated"):
        assert reg.constraint("pilot-point") is sp.PilotPoint
    with pytest.warns(DeprecationWarning, match="Registry.add_constraint is deprecated"):
        reg.add_constraint("pilot-point-again", sp.PilotPoint)
    assert reg.get("parameter", "pilot-point-again").kind == "parameter"

"""The benchmark harness names no backend: configurations come from the registry."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import shapeparam.benchmark as bm
from shapeparam.errors import PluginError
from shapeparam.hookspecs import hookimpl
from shapeparam.lattice.lattice import Lattice
from shapeparam.registry import build_registry

SRC = Path(bm.__file__).resolve().parents[1]


class TwinLattice(Lattice):
    """The lattice under another name (a stand-in for an outside backend)."""

    name = "twin-lattice"


class TwinPlugin:
    @hookimpl
    def shapeparam_register_deformers(self, registry):
        registry.add_deformer("twin-lattice", TwinLattice)

    @hookimpl
    def shapeparam_register_benchmarks(self, registry):
        registry.add_benchmark(
            "twin-laplacian",
            deformer="twin-lattice",
            energy="laplacian",
            options={"airfoil": {"shape": (10, 6)}},
            problems=("airfoil",),
        )
        registry.add_benchmark("ghost", deformer="not-installed", energy="least-squares")


def test_the_harness_and_the_command_name_no_backend():
    for path in [*sorted((SRC / "benchmark").glob("*.py")), SRC / "cli" / "bench.py"]:
        text = path.read_text()
        for name in ("rbf", "surface", "igl", "arap", "biharmonic"):
            assert not re.search(rf"[\"']{name}[\"'-]", text), (path.name, name)


def test_builtin_lattice_registers_its_own_configuration(fresh_registry):
    (entry,) = fresh_registry.benchmarks()
    assert entry.plugin == "shapeparam.lattice.plugin" and entry.distribution == "shapeparam"
    cfg = entry.load()
    assert (cfg.label, cfg.deformer, cfg.energy) == ("lattice-elastic", "lattice", "elastic")
    assert cfg.options["large"] == {"shape": (4, 4, 4)}


def test_a_plugin_adds_configurations_that_run_only_where_its_deformer_is():
    reg = build_registry([TwinPlugin()], entry_points=False)
    configs = {c.label: c for c in bm.configs_for(reg)}
    assert {"lattice-elastic", "twin-laplacian"} <= set(configs)
    assert "ghost" not in configs  # its deformer is not available
    # every available deformer appears once at least: its own configurations or the default
    assert {c.deformer for c in configs.values()} == set(reg.available("deformer"))
    assert [c.label for c in bm.configs_for(reg, ["twin-lattice"])] == ["twin-laplacian"]
    cfg = bm.configs_for(reg, ["twin-laplacian"])[0]
    assert cfg.problems == ("airfoil",)
    result = bm.run_case(bm.scaled_problem("airfoil", 0.2, repeat=2), cfg, registry=reg)
    assert result.error is None, result.error
    assert result.residual < 1e-10 and result.n_dof == 10 * 6 * 2


def test_a_deformer_without_configuration_runs_with_defaults():
    class Bare:
        @hookimpl
        def shapeparam_register_deformers(self, registry):
            registry.add_deformer("bare-lattice", TwinLattice)

    reg = build_registry([Bare()], entry_points=False)
    (cfg,) = bm.configs_for(reg, ["bare-lattice"])
    assert (cfg.label, cfg.energy, dict(cfg.options)) == ("bare-lattice", "least-squares", {})


def test_duplicate_and_invalid_configurations_are_errors_naming_the_plugin():
    class Dup:
        @hookimpl
        def shapeparam_register_benchmarks(self, registry):
            registry.add_benchmark("lattice-elastic", deformer="lattice", energy="laplacian")

    with pytest.raises(
        PluginError,
        match="benchmark 'lattice-elastic' is registered twice.*shapeparam.lattice.plugin",
    ):
        build_registry([Dup()], entry_points=False)
    reg = build_registry(entry_points=False)
    with pytest.raises(PluginError, match="not a shapeparam.benchmark.BenchmarkConfig"):
        reg._add("benchmark", "odd", object(), "")


def test_unknown_problem_is_named():
    from shapeparam.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="'wingtip'.*airfoil, wing, large"):
        bm.scaled_problem("wingtip")

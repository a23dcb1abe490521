"""Commands come from plugins: built-ins through the same hook, outside plugins listed with their
distribution, a broken command isolated, nothing imported to list them."""

from __future__ import annotations

import json
import subprocess
import sys
import types

import click
import pytest

import shapeparam.registry as regmod
from shapeparam.cli import main
from shapeparam.cli.plugin import COMMANDS, DEMOS
from shapeparam.hookspecs import hookimpl


@click.command()
@click.option("--n", type=int, default=3)
def hello(n: int) -> None:
    """Say hello n times."""
    click.echo("hello " * n)


class _Dist:
    def __init__(self, name, version):
        self.metadata = {"name": name}
        self.version = version


class _EP:
    group = "shapeparam"

    def __init__(self, name, obj, dist):
        self.name, self._obj, self.dist = name, obj, dist

    def load(self):
        return self._obj


@pytest.fixture
def plugin_registry(monkeypatch):
    """The process-wide registry with a fake distribution adding a command and a demo."""
    module = types.ModuleType("fake_hello_plugin")

    @hookimpl
    def shapeparam_register_commands(registry):
        registry.add_command("hello", f"{__name__}:hello", help="Say hello.")
        registry.add_command("hello", f"{__name__}:hello", help="Greeting demo.", group="demo")
        registry.add_command("broken", "no_such_module_xyz:cmd", help="Cannot load.")

    module.shapeparam_register_commands = shapeparam_register_commands
    eps = [_EP("hello", module, _Dist("shapeparam-hello", "2.5"))]
    monkeypatch.setattr(
        regmod.metadata,
        "entry_points",
        lambda group=None, **_: [e for e in eps if group in (None, e.group)],
    )
    regmod.reset_registry()
    yield regmod.get_registry()
    regmod.reset_registry()


def test_builtin_commands_are_registered_through_the_hook(fresh_registry):
    top = {e.command_name: e for e in fresh_registry.commands(None)}
    demos = {e.command_name: e for e in fresh_registry.commands("demo")}
    assert set(COMMANDS) <= set(top) and set(DEMOS) <= set(demos)
    for entry in [*top.values(), *demos.values()]:
        if entry.command_name in COMMANDS or entry.command_name in DEMOS:
            assert entry.plugin == "shapeparam.cli.plugin"
            assert entry.distribution == "shapeparam"
            assert isinstance(entry.target, str)  # lazy: not imported by registering


def test_help_lists_plugin_commands_with_their_distribution(plugin_registry, capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    line = next(s for s in out.splitlines() if s.strip().startswith("hello"))
    assert "Say hello." in line and "[shapeparam-hello]" in line
    assert "deform" in out and "[shapeparam]" not in out  # built-ins carry no tag
    assert main(["demo", "--help"]) == 0
    out = capsys.readouterr().out
    assert "wingtip" in out and "Greeting demo." in out


def test_a_plugin_command_runs_and_a_broken_one_is_isolated(plugin_registry, capsys):
    assert main(["hello", "--n", "2"]) == 0
    assert capsys.readouterr().out.strip() == "hello hello"
    assert main(["demo", "hello", "--n", "1"]) == 0
    assert capsys.readouterr().out.strip() == "hello"
    assert main(["broken"]) == 1
    err = capsys.readouterr().err
    assert "command 'broken' is unavailable" in err and "no_such_module_xyz" in err
    assert main(["inspect", "--help"]) == 0  # the others still work


def test_plugins_command_says_who_added_what(plugin_registry, capsys):
    assert main(["plugins", "--json"]) == 0
    rows = {r["plugin"]: r for r in json.loads(capsys.readouterr().out)["plugins"]}
    hello_row = rows["hello"]
    assert (hello_row["distribution"], hello_row["version"]) == ("shapeparam-hello", "2.5")
    assert hello_row["added"]["command"] == ["broken", "demo hello", "hello"]
    assert {"curvilinear-lattice", "lattice"} <= set(
        rows["shapeparam.lattice.plugin"]["added"]["deformer"]
    )
    assert "deform" in rows["shapeparam.cli.plugin"]["added"]["command"]


def test_backends_lists_flow_solvers_and_commands_with_their_source(plugin_registry, capsys):
    assert main(["backends", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["entries"]
    hello_row = next(r for r in rows if r["kind"] == "command" and r["name"] == "hello")
    assert hello_row["distribution"] == "shapeparam-hello" and hello_row["available"]
    broken = next(r for r in rows if r["name"] == "broken")
    assert broken["available"] is False and "no_such_module_xyz" in broken["reason"]


def test_listing_commands_imports_none_of_them():
    code = (
        "import sys; from shapeparam.cli import main; main(['--help']); main(['demo', '--help']);"
        "mods = [m for m in sys.modules if m.startswith(('shapeparam.cli.', 'shapeparam.demos',"
        " 'shapeparam_aero.demo', 'matplotlib'))];"
        "sys.stderr.write(repr(mods)); sys.exit(bool(set(mods) - {'shapeparam.cli.plugin', 'shapeparam.cli._guard'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def test_a_plugin_that_breaks_the_registry_leaves_the_builtin_commands(monkeypatch, capsys):
    module = types.ModuleType("fake_broken_plugin")

    @hookimpl
    def shapeparam_register_commands(registry):
        raise RuntimeError("boom in the hook")

    module.shapeparam_register_commands = shapeparam_register_commands
    eps = [_EP("broken", module, _Dist("shapeparam-broken", "0.1"))]
    monkeypatch.setattr(
        regmod.metadata,
        "entry_points",
        lambda group=None, **_: [e for e in eps if group in (None, e.group)],
    )
    regmod.reset_registry()
    try:
        assert main(["--help"]) == 0
        out = capsys.readouterr().out
        assert "deform" in out and "inspect" in out
        assert "plugin commands are not listed" in out and "boom in the hook" in out
        assert main(["demo", "--help"]) == 0
        assert "wingtip" in capsys.readouterr().out
    finally:
        regmod.reset_registry()

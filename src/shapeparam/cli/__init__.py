"""The ``shapeparam`` command.

Sub-commands live in their own modules and are imported only when invoked, so ``shapeparam
--help`` stays fast and one broken command cannot break the others.  To add a command, add its
``"module:attribute"`` to :data:`COMMANDS` (or :data:`DEMOS` for ``shapeparam demo NAME``).
"""

from __future__ import annotations

import importlib
import sys

import click

__all__ = ["main", "COMMANDS", "DEMOS"]

#: name -> (import path of a click command, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "backends": ("shapeparam.cli.backends:backends", "List deformers, energies and parameters."),
    "inspect": ("shapeparam.cli.workflow:inspect", "Describe a geometry file."),
    "deform": ("shapeparam.cli.workflow:deform", "Solve a parameterization file and write the result."),
    "sensitivities": ("shapeparam.cli.workflow:sensitivities", "Write exact sensitivity fields."),
    "plot": ("shapeparam.cli.workflow:plot", "Picture of a parameterization."),
    "bench": ("shapeparam.cli.bench:bench", "Compare the installed backends on the same problems."),
}

DEMOS: dict[str, tuple[str, str]] = {
    "airfoil": ("shapeparam.cli.demo_airfoil:airfoil", "Paper Fig. 3-7: energies and lattice resolution."),
    "wingtip": ("shapeparam.cli.demo_wingtip:wingtip", "Paper Fig. 9-12: parametric wingtips."),
    "nonlinear": ("shapeparam.cli.demo_nonlinear:nonlinear", "Volume, area, angle and straightness held exactly."),
    "airfoil-opt": ("shapeparam.cli.demo_airfoil_opt:airfoil_opt", "Paper §5.B: two-phase airfoil optimization."),
    "cad": ("shapeparam.demos.cad:cad", "Paper §7 / Fig. 17: a CAD wing deformed and written back to STEP."),
}


class LazyGroup(click.Group):
    """A click group whose sub-commands are imported on first use.

    Besides its own ``lazy`` table it lists the commands plugins registered for its
    ``registry_group`` (``shapeparam_register_commands``), with the distribution that added them.
    """

    def __init__(self, *args, lazy: dict[str, tuple[str, str]] | None = None,
                 registry_group: str | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self._own = dict(lazy or {})
        self._registry_group = registry_group
        self._plugin_lazy: dict[str, tuple[str, str]] | None = None

    @property
    def lazy(self) -> dict[str, tuple[str, str]]:
        """name -> (import path, help): the group's own commands, then the plugins'."""
        if self._plugin_lazy is None:
            self._plugin_lazy = {}
            try:
                from ..registry import get_registry

                entries = get_registry().commands(self._registry_group)
            except Exception:  # noqa: BLE001 - a broken plugin must not break the CLI
                entries = []
            for e in entries:
                name = e.command_name
                if name in self._own:
                    continue
                origin = f" [{e.distribution}]" if e.distribution and e.distribution != "shapeparam" else ""
                self._plugin_lazy[name] = (e.target if isinstance(e.target, str) else "",
                                           f"{e.description}{origin}", e)
        merged = dict(self._own)
        merged.update({k: v[:2] for k, v in self._plugin_lazy.items()})
        return merged

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(super().list_commands(ctx)) | set(self.lazy))

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        lazy = self.lazy
        if name in self._plugin_lazy and name not in self._own:
            entry = self._plugin_lazy[name][2]
            try:
                return entry.load()
            except Exception as exc:  # noqa: BLE001
                return _unavailable(name, exc)
        if name in lazy:
            path, _ = lazy[name]
            module, _, attr = path.partition(":")
            try:
                return getattr(importlib.import_module(module), attr)
            except (ImportError, AttributeError) as exc:
                return _unavailable(name, exc)
        return super().get_command(ctx, name)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        lazy = self.lazy
        rows = [(name, lazy[name][1]) for name in sorted(lazy)]
        for name in super().list_commands(ctx):
            if name not in lazy:
                rows.append((name, super().get_command(ctx, name).get_short_help_str()))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(sorted(rows))


def _unavailable(name: str, exc: Exception) -> click.Command:
    @click.command(name=name, help=f"(unavailable: {exc})")
    def _cmd() -> None:
        raise click.ClickException(f"command {name!r} is unavailable: {exc}")

    return _cmd


@click.group(cls=LazyGroup, lazy=COMMANDS, registry_group=None, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="shapeparam")
def cli() -> None:
    """Constraint-based shape parameterization of discrete surfaces."""


@cli.group(cls=LazyGroup, lazy=DEMOS, registry_group="demo")
def demo() -> None:
    """Demonstrations on built-in data that reproduce the paper's examples."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``shapeparam`` console script; returns the exit code."""
    from ..errors import ShapeParamError

    try:
        rc = cli.main(args=argv, prog_name="shapeparam", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        return 130
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except ShapeParamError as exc:
        click.echo(f"error: {exc}", err=True)
        return 1
    return rc if isinstance(rc, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

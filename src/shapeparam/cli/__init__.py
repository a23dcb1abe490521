"""The ``shapeparam`` command.

Every sub-command — built-in or from a plugin — is registered through the
``shapeparam_register_commands`` hook (the built-ins in :mod:`shapeparam.cli.plugin`) and imported
only when invoked, so ``shapeparam --help`` stays fast and one broken command cannot break the
others.  To add a command, register it from a plugin with ``registry.add_command(name,
"package.module:attr", help=..., group=None | "demo")``.
"""

from __future__ import annotations

import sys

import click

__all__ = ["LazyGroup", "cli", "main"]


def _registry():
    """The process-wide registry; the built-ins alone if a plugin breaks building it."""
    from ..errors import PluginError
    from ..registry import build_registry, get_registry

    try:
        return get_registry(), None
    except PluginError as exc:
        return build_registry(entry_points=False), exc


class LazyGroup(click.Group):
    """A click group whose sub-commands come from the registry and are imported on first use.

    Parameters
    ----------
    registry_group : {None, "demo"}
        Which registry group's commands this click group shows.
    """

    def __init__(self, *args, registry_group: str | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self._registry_group = registry_group

    def _entries(self) -> dict:
        reg, _ = _registry()
        return {e.command_name: e for e in reg.commands(self._registry_group)}

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(super().list_commands(ctx)) | set(self._entries()))

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        entry = self._entries().get(name)
        if entry is None:
            return super().get_command(ctx, name)
        try:
            return entry.load()
        except Exception as exc:  # noqa: BLE001 - a broken command must not break the CLI
            return _unavailable(name, exc)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = []
        for name, e in self._entries().items():
            origin = (
                f" [{e.distribution}]" if e.distribution and e.distribution != "shapeparam" else ""
            )
            rows.append((name, f"{e.description}{origin}"))
        for name in super().list_commands(ctx):
            rows.append((name, super().get_command(ctx, name).get_short_help_str()))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(sorted(rows))
        _, error = _registry()
        if error is not None:
            with formatter.section("Plugin error"):
                formatter.write_text(f"plugin commands are not listed: {error}")


def _unavailable(name: str, exc: Exception) -> click.Command:
    @click.command(name=name, help=f"(unavailable: {exc})")
    def _cmd() -> None:
        raise click.ClickException(f"command {name!r} is unavailable: {exc}")

    return _cmd


@click.group(
    cls=LazyGroup, registry_group=None, context_settings={"help_option_names": ["-h", "--help"]}
)
@click.version_option(package_name="shapeparam")
def cli() -> None:
    """Constraint-based shape parameterization of discrete surfaces."""


@cli.group(cls=LazyGroup, registry_group="demo")
def demo() -> None:
    """Demonstrations on built-in data that reproduce the paper's examples."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``shapeparam`` console script; returns the exit code.

    Exit codes: 0 success, 1 a shapeparam error (bad input, failed solve, refused overwrite),
    2 a usage error, 3 targets not met (see ``--best-fit``), 70 an internal error, 130
    interrupted.  With ``--json`` every outcome, errors included, is one JSON document on
    stdout (see :mod:`shapeparam.cli._guard`).
    """
    from . import _guard

    args = list(sys.argv[1:] if argv is None else argv)
    as_json = _guard.wants_json(args)
    with _guard.quiet_numerics(), _guard.session(), _guard.terminate_cleanly():
        try:
            rc = cli.main(args=args, prog_name="shapeparam", standalone_mode=False)
        except BaseException as exc:  # noqa: BLE001 - every failure gets a clear answer
            return _guard.report(exc, as_json)
    return rc if isinstance(rc, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

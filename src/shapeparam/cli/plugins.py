"""``shapeparam plugins``: the installed plugins, their distributions, and what each added."""

from __future__ import annotations

import json

import click


def plugin_table(registry) -> list[dict]:
    """One row per plugin: its distribution, version and the names it registered by kind.

    Parameters
    ----------
    registry : shapeparam.registry.Registry

    Returns
    -------
    list of dict
        Keys ``plugin``, ``distribution``, ``version`` and ``added`` (kind -> sorted names),
        sorted by distribution then plugin; built-ins first.
    """
    rows: dict[str, dict] = {}
    for e in registry.entries():
        row = rows.setdefault(
            e.plugin,
            {"plugin": e.plugin, "distribution": e.distribution, "version": e.version, "added": {}},
        )
        row["added"].setdefault(e.kind, []).append(e.name)
    for row in rows.values():
        row["added"] = {k: sorted(v) for k, v in row["added"].items()}
    return sorted(
        rows.values(),
        key=lambda r: (r["distribution"] != "shapeparam", r["distribution"] or "", r["plugin"]),
    )


@click.command()
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def plugins(as_json: bool) -> None:
    """List the plugins (built-in and installed) with their distribution and what each added."""
    from rich.console import Console
    from rich.table import Table

    from ..registry import get_registry

    reg = get_registry()
    rows = plugin_table(reg)
    failed = {name: f"{type(exc).__name__}: {exc}" for name, exc in reg.failed_plugins.items()}
    if as_json:
        click.echo(json.dumps({"plugins": rows, "failed_plugins": failed}, indent=2))
        return
    table = Table(title="shapeparam plugins")
    for col in ("distribution", "version", "plugin", "added"):
        table.add_column(col)
    for r in rows:
        added = "\n".join(f"{kind}: {', '.join(names)}" for kind, names in r["added"].items())
        table.add_row(r["distribution"] or "", r["version"] or "", r["plugin"], added)
    console = Console()
    console.print(table)
    for name, why in failed.items():
        console.print(f"[red]plugin {name} failed to load[/red]: {why}")

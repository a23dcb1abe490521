"""``shapeparam backends``: what the registry has (every kind), who added it, whether it loads."""

from __future__ import annotations

import json

import click


@click.command()
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def backends(as_json: bool) -> None:
    """List deformers, energies, shape parameters, flow solvers and commands: who added each
    (distribution, plugin) and whether it loads."""
    from rich.console import Console
    from rich.table import Table

    from ..registry import get_registry

    reg = get_registry()
    rows = []
    for e in reg.entries():
        ok = e.available
        rows.append(
            {
                "kind": e.kind,
                "name": e.name,
                "distribution": e.distribution,
                "version": e.version,
                "plugin": e.plugin,
                "available": ok,
                "reason": None if ok else f"{type(e.error).__name__}: {e.error}",
                "description": e.description,
            }
        )
    failed = {name: f"{type(exc).__name__}: {exc}" for name, exc in reg.failed_plugins.items()}
    if as_json:
        click.echo(json.dumps({"entries": rows, "failed_plugins": failed}, indent=2))
        return
    table = Table(title="shapeparam registry")
    for col in ("kind", "name", "distribution", "version", "available", "description"):
        table.add_column(col)
    for r in rows:
        avail = "yes" if r["available"] else f"[red]no[/red]: {r['reason']}"
        table.add_row(
            r["kind"],
            r["name"],
            r["distribution"] or r["plugin"],
            r["version"] or "",
            avail,
            r["description"],
        )
    console = Console()
    console.print(table)
    for name, why in failed.items():
        console.print(f"[red]plugin {name} failed to load[/red]: {why}")

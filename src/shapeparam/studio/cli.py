"""``shapeparam studio [CASE.toml | GEOMETRY]``: start the studio and open its page."""

from __future__ import annotations

import tempfile
from pathlib import Path

import click

from ..errors import InputError

__all__ = ["studio"]


def _start_document(path: Path | None, shape: tuple[int, ...], scratch: Path) -> tuple[dict, list]:
    from . import document as docs

    if path is None:
        from ..airfoil import naca4
        from ..io import write_airfoil

        foil = write_airfoil(scratch / "naca0012.dat", naca4("0012", n=201))
        return docs.from_geometry(foil, shape=list(shape) or [10, 5]), []
    if not path.is_file():
        raise InputError(f"`{path}`: no such file")
    if path.suffix.lower() == ".toml":
        doc = docs.from_case_file(path)
        sources = [path] + [Path(doc[k]) for k in ("geometry",) if isinstance(doc.get(k), str)]
        if isinstance(doc.get("deformer"), dict) and isinstance(doc["deformer"].get("file"), str):
            sources.append(Path(doc["deformer"]["file"]))
        return doc, sources
    doc = docs.from_geometry(path, shape=list(shape) if shape else 6)
    return doc, [path]


@click.command(name="studio")
@click.argument("path", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--port",
    type=click.IntRange(0, 65535),
    default=0,
    show_default=True,
    help="Port on 127.0.0.1 (0: any free port).",
)
@click.option("--no-browser", is_flag=True, help="Print the URL, do not open a browser.")
@click.option(
    "--shape",
    type=int,
    multiple=True,
    help="Lattice resolution for a bare geometry (repeat per axis: --shape 8 --shape 4).",
)
@click.option(
    "--max-upload",
    type=click.IntRange(1, None),
    default=64,
    show_default=True,
    help="Largest geometry upload, MiB.",
)
def studio(
    path: Path | None, port: int, no_browser: bool, shape: tuple[int, ...], max_upload: int
) -> None:
    """Build a parameterization interactively in the browser.

    PATH is a parameterization file (.toml) or a geometry file; without it a NACA 0012 airfoil.
    The server listens on 127.0.0.1 only and answers only requests carrying the random token of
    the printed URL.  Saves and exports go into the current directory; the files it was started
    with are never overwritten.
    """
    from . import require_studio

    require_studio()
    from .server import StudioServer
    from .session import Session

    with tempfile.TemporaryDirectory(prefix="shapeparam-studio-start-") as tmp:
        doc, sources = _start_document(path, shape, Path(tmp))
        session = Session(doc, workdir=Path.cwd(), sources=sources)
        server = StudioServer(session, port=port, max_upload=max_upload * 1024 * 1024)
        click.echo(f"shapeparam studio: {server.url}")
        click.echo("(Ctrl-C stops it)")
        if not no_browser:
            import webbrowser

            webbrowser.open(server.url)
        try:
            server.run()
        finally:
            session.close()

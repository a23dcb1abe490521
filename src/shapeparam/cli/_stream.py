"""Streaming a point file through a solved deformation (``shapeparam deform --points``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["stream_points"]


def stream_points(
    model: Any, D: Any, source: Path, dest: Path, *, chunk: int, force: bool, show: bool
) -> int:
    """Deform the points of ``source`` (``.npy``, ``.zarr``, ``.h5``) into the ``.npy`` file
    ``dest`` in chunks of ``chunk`` rows, with a progress bar; ``dest`` appears only whole.

    Returns the number of points.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from ..chunked import deform_chunks, open_points, write_npy_stream
    from ..errors import InputError
    from . import _workflow_support as support

    if dest.suffix.lower() != ".npy":
        raise InputError(f"--points-out must be a .npy file, got `{dest.name}`")
    if dest.exists() and not force:
        raise InputError(f"`{dest}` exists; pass --force to replace it")
    src = open_points(source)
    n, d = (int(s) for s in src.shape) if len(src.shape) == 2 else (0, 0)
    if d != model.deformer.dim:
        raise InputError(
            f"`{source.name}` holds points of shape {tuple(src.shape)}; "
            f"expected (n, {model.deformer.dim})"
        )
    console = support.stderr_console()
    with Progress(
        TextColumn(f"deforming {source.name}"),
        BarColumn(),
        MofNCompleteColumn(),
        console=console,
        transient=True,
        disable=not (show and console.is_terminal),
    ) as bar:
        task = bar.add_task("points", total=n)
        with write_npy_stream(dest, (n, d)) as write:
            deform_chunks(
                model.deformer,
                D,
                src,
                write,
                chunk=chunk,
                progress=lambda done, total: bar.update(task, completed=done),
            )
    closer = getattr(getattr(src, "file", None), "close", None)
    if closer is not None:
        closer()
    return n

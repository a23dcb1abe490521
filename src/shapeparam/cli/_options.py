"""Options shared by several commands."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click


class LatticeShape(click.ParamType):
    """``6x4`` or ``4x4x4`` (control points per axis, each >= 2)."""

    name = "SHAPE"

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[int, ...]:
        if isinstance(value, tuple):
            return value
        try:
            shape = tuple(int(s) for s in str(value).lower().split("x"))
        except ValueError:
            self.fail(f"{value!r} is not a lattice shape like 6x4 or 4x4x4", param, ctx)
        if len(shape) not in (2, 3) or min(shape) < 2:
            self.fail(f"{value!r}: give 2 or 3 numbers, each at least 2", param, ctx)
        return shape


def lattice_shape_option(*names: str, default: str, help: str) -> Any:
    """A ``--lattice 6x4`` style option."""
    return click.option(*names, type=LatticeShape(), default=default, show_default=True, help=help)


def out_dir_option(default: str) -> Any:
    """``--out DIR``: the output folder (created if missing)."""
    return click.option("--out", "-o", type=click.Path(file_okay=False, path_type=Path),
                        default=default, show_default=True, help="Output folder.")

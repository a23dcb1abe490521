"""Click options shared by several commands — the built-in ones and plugin commands alike
(``shapeparam_aero.demo`` uses :func:`out_dir_option`)."""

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
    return click.option(
        "--out",
        "-o",
        type=click.Path(file_okay=False, path_type=Path),
        default=default,
        show_default=True,
        help="Output folder.",
    )


def _json_flag(ctx: Any, param: Any, value: bool) -> bool:
    if value:
        from ._guard import activate_json_stdout

        activate_json_stdout()  # from here on nothing else reaches stdout
    return value


def json_option() -> Any:
    """``--json``: one JSON document on stdout, errors included (progress stays on stderr)."""
    return click.option(
        "--json",
        "as_json",
        is_flag=True,
        callback=_json_flag,
        help="Print one JSON document on stdout instead of tables (errors too).",
    )


def force_option() -> Any:
    """``--force``: allow an output to replace one of the input files."""
    return click.option(
        "--force", is_flag=True, help="Allow the output to overwrite an input file."
    )


def output_option(help: str) -> Any:
    """``-o/--output FILE`` (required): the file a command writes."""
    return click.option(
        "--output",
        "-o",
        "output",
        required=True,
        type=click.Path(dir_okay=False, path_type=Path),
        help=help,
    )


def _parse_assignments(ctx: Any, param: Any, values: tuple[str, ...]) -> list[tuple[str, Any]]:
    out = []
    for text in values:
        name, sep, raw = text.partition("=")
        name = name.strip()
        if not sep or not name:
            raise click.BadParameter(f"{text!r} is not NAME=VALUE", ctx=ctx, param=param)
        try:
            numbers = [float(v) for v in raw.split(",")]
        except ValueError:
            raise click.BadParameter(
                f"{text!r}: VALUE must be a number or comma-separated numbers", ctx=ctx, param=param
            ) from None
        out.append((name, numbers[0] if len(numbers) == 1 else numbers))
    return out


def set_option() -> Any:
    """``--set NAME=VALUE`` (repeatable): parsed to a list of ``(name, float or [floats])``."""
    return click.option(
        "--set",
        "assignments",
        multiple=True,
        metavar="NAME=VALUE",
        callback=_parse_assignments,
        help="Target of a parameter (top=0.08, le=0,0), one component (top.y=0.08) or a "
        "section-group input (tip.ry=0.05). Repeatable.",
    )


def best_fit_option() -> Any:
    """``--best-fit``: accept a least-squares best fit when targets cannot all be met."""
    return click.option(
        "--best-fit",
        is_flag=True,
        help="Accept the least-squares best fit when the targets cannot all be met (otherwise "
        "nothing is written and the exit code is 3).",
    )


def allow_folds_option() -> Any:
    """``--allow-folds``: accept a solved shape whose surface folds onto itself."""
    return click.option(
        "--allow-folds",
        is_flag=True,
        help="Accept a shape whose surface folds onto itself (faces turned over); otherwise "
        "nothing is written and the exit code is 3.",
    )


def ignore_bounds_option() -> Any:
    """``--ignore-bounds``: allow a target outside a design variable's bounds."""
    return click.option(
        "--ignore-bounds",
        is_flag=True,
        help="Allow targets outside their bounds (otherwise a usage error).",
    )


def _given(ctx: click.Context, name: str) -> bool:
    """Whether the user gave option ``name`` (on the command line or through the environment)."""
    from click.core import ParameterSource

    source = ctx.get_parameter_source(name)
    return source in (ParameterSource.COMMANDLINE, ParameterSource.ENVIRONMENT)


def _flag(ctx: click.Context, name: str) -> str:
    for param in ctx.command.params:
        if param.name == name:
            longs = [o for o in param.opts if o.startswith("--")]
            return longs[0] if longs else param.opts[0]
    raise KeyError(name)  # a rule naming no option of the command: a programming error


def option_rules(
    *,
    exclusive: tuple[tuple[str, ...], ...] = (),
    together: tuple[tuple[str, ...], ...] = (),
    requires: dict[str, tuple[str, ...]] | None = None,
    why: dict[str, str] | None = None,
) -> Any:
    """Declare which options of a command go together, exclude each other or need another.

    The rules are checked once, when the command starts and before it reads anything; every
    violation is listed in one usage error (exit code 2).  Put the decorator directly above the
    command's function (below ``@click.command`` and its options).

    Parameters
    ----------
    exclusive : tuple of tuple of str
        Groups of parameter names of which at most one may be given.
    together : tuple of tuple of str
        Groups of parameter names given all or none.
    requires : dict of str to tuple of str
        Parameter name -> names of which one must be given with it.
    why : dict of str to str
        Optional reason per first name of a group or key of ``requires``, added to the message.

    Examples
    --------
    >>> @click.command()
    ... @click.option("--mesh")
    ... @click.option("--cad")
    ... @option_rules(exclusive=(("mesh", "cad"),))
    ... def go(mesh, cad):
    ...     pass
    >>> go(["--mesh", "a.su2", "--cad", "b.step"], standalone_mode=False)
    Traceback (most recent call last):
    ...
    click.exceptions.UsageError: --mesh and --cad cannot be combined; give one of them
    """
    import functools

    requires = requires or {}
    why = why or {}

    def reason(key: str) -> str:
        return f" ({why[key]})" if key in why else ""

    def check(ctx: click.Context) -> None:
        problems = []
        for group in exclusive:
            given = [n for n in group if _given(ctx, n)]
            if len(given) > 1:
                names = " and ".join(_flag(ctx, n) for n in given)
                problems.append(f"{names} cannot be combined{reason(group[0])}; give one of them")
        for group in together:
            given = [n for n in group if _given(ctx, n)]
            if given and len(given) < len(group):
                missing = ", ".join(_flag(ctx, n) for n in group if n not in given)
                names = " and ".join(_flag(ctx, n) for n in group)
                problems.append(f"{names} go together{reason(group[0])}: add {missing}")
        for name, needs in requires.items():
            if _given(ctx, name) and not any(_given(ctx, n) for n in needs):
                other = " or ".join(_flag(ctx, n) for n in needs)
                problems.append(f"{_flag(ctx, name)} applies only with {other}{reason(name)}")
        if problems:
            raise click.UsageError("; ".join(problems), ctx=ctx)

    def decorate(fn: Any) -> Any:
        @functools.wraps(fn)
        def run(*args: Any, **kwargs: Any) -> Any:
            check(click.get_current_context())
            return fn(*args, **kwargs)

        return run

    return decorate

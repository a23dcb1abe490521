"""The workflow commands: ``inspect``, ``deform``, ``sensitivities`` and ``plot``.

They take a geometry file (``inspect``) or a parameterization file (the others, see
:mod:`shapeparam.case`), show progress on stderr while the case is set up, and print a table —
or, with ``--json``, one JSON document — on stdout.  Exit codes: 0 success, 1 a shapeparam error
(bad file, failed solve, refused overwrite), 2 a usage error (bad option, unknown ``--set``
name).  Outputs are written atomically and never replace an input file unless ``--force``.
"""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from . import _workflow_support as support
from .options import force_option, json_option, output_option, set_option

__all__ = ["inspect", "deform", "sensitivities", "plot"]

_EXISTING = click.Path(exists=True, dir_okay=False, path_type=Path)


# ---------------------------------------------------------------------------------- inspect
@click.command()
@click.argument("geometry", type=_EXISTING)
@click.option("--points", default=8, show_default=True, type=click.IntRange(min=4),
              help="Control points along the longest axis of the suggested lattice.")
@click.option("--padding", default=0.1, show_default=True, type=click.FloatRange(min=0.0),
              help="Margin of the suggested lattice, a fraction of the largest extent.")
@json_option()
def inspect(geometry: Path, points: int, padding: float, as_json: bool) -> None:
    """Describe a geometry file: size, bounds, watertightness, components, a lattice to start.

    GEOMETRY is any file shapeparam reads (.stl .obj .ply .off .glb .tri .dat .vtu .vtk, and
    .step .stp .iges .igs with the cad extra: faces, surface types and the tessellation).
    """
    from ..case.survey import survey
    from ..io import read_geometry

    cad_info = None
    with support.json_errors(as_json), support.status(f"reading {geometry.name}"):
        if geometry.suffix.lower() in (".step", ".stp", ".iges", ".igs"):
            from ..cad.model import read_cad

            cad_info = read_cad(geometry).summary()
        geo = read_geometry(geometry)
        info = survey(geo, points=points, padding=padding)
    info = {"file": str(geometry), **info}
    if cad_info is not None:
        info["cad"] = {k: v for k, v in cad_info.items() if k != "file"}
    if as_json:
        support.emit_json(info)
        return
    if cad_info is not None:
        _print_cad(info)
    _print_survey(info)


def _print_cad(info: dict) -> None:
    from rich.table import Table

    cad = info["cad"]
    table = Table(title=f"{info['file']}: CAD model", show_header=False)
    table.add_column("property")
    table.add_column("value")
    lo, hi = cad["bounding_box"]
    for key, value in (("faces", str(cad["faces"])), ("edges", str(cad["edges"])),
                       ("shared edges", str(cad["shared_edges"])),
                       ("surface types", ", ".join(cad["surface_types"])),
                       ("poles", str(cad["poles"])),
                       ("pole box min", "(" + ", ".join(f"{x:.6g}" for x in lo) + ")"),
                       ("pole box max", "(" + ", ".join(f"{x:.6g}" for x in hi) + ")")):
        table.add_row(key, value)
    support.stdout_console().print(table)


def _print_survey(info: dict) -> None:
    from rich.table import Table

    console = support.stdout_console()
    table = Table(title=f"{info['file']}", show_header=False)
    table.add_column("property")
    table.add_column("value")
    b = info["bounds"]

    def vec(v: list[float]) -> str:
        return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"

    rows = [("format", str(info.get("format"))), ("dimension", f"{info['dim']}D"),
            ("vertices", str(info["vertices"]))]
    if "faces" in info:
        rows += [("faces", str(info["faces"])),
                 ("watertight", "yes" if info["watertight"] else "[red]no[/red]"),
                 ("consistent winding", "yes" if info["winding_consistent"] else "[red]no[/red]"),
                 ("connected pieces", str(info["pieces"])),
                 ("surface area", f"{info['area']:.6g}")]
        if "volume" in info:
            rows.append(("volume", f"{info['volume']:.6g}"))
        if info["degenerate_faces"]:
            rows.append(("degenerate faces", f"[yellow]{info['degenerate_faces']}[/yellow]"))
        if "component_ids" in info:
            rows.append(("component ids", ", ".join(f"{k}: {v} faces"
                                                    for k, v in info["component_ids"].items())))
    else:
        rows += [("segments", str(info["segments"])),
                 ("closed", "yes" if info["closed"] else "no"),
                 ("length", f"{info['length']:.6g}")]
        if "enclosed_area" in info:
            rows.append(("enclosed area", f"{info['enclosed_area']:.6g} ({info['orientation']})"))
    rows += [("bounds min", vec(b["min"])), ("bounds max", vec(b["max"])),
             ("extent", vec(b["extent"]))]
    if info["duplicate_vertices"]:
        rows.append(("duplicate vertices", f"[yellow]{info['duplicate_vertices']}[/yellow]"))
    if info["sections"]:
        rows.append(("sections", ", ".join(f"{k} ({v})" for k, v in info["sections"].items())))
    lat = info["lattice"]
    rows.append(("suggested lattice", "x".join(map(str, lat["shape"]))
                 + f", padding {lat['padding']:g} (spacing {lat['spacing']:.3g})"))
    for key, value in rows:
        table.add_row(key, value)
    console.print(table)
    console.print("Start a parameterization file with:\n")
    console.print(f'geometry = "{Path(info["file"]).name}"\n', markup=False, highlight=False)
    console.print(lat["toml"], markup=False, highlight=False)


# ---------------------------------------------------------------------------------- deform
@click.command()
@click.argument("case_file", metavar="CASE.toml", type=_EXISTING)
@output_option("Deformed geometry to write (format by suffix: .stl .tri .dat .vtu ...).")
@set_option()
@click.option("--lattice-out", type=click.Path(dir_okay=False, path_type=Path),
              help="Also write the deformed lattice as a Plot3D FFD file.")
@click.option("--cad", "cad_in", type=_EXISTING, default=None, metavar="IN.step",
              help="Deform this STEP/IGES model too; --output then names the deformed CAD file.")
@click.option("--cad-method", type=click.Choice(["refit", "transfer"]), default="refit",
              show_default=True, help="Back to CAD by refitting the faces or by moving their poles.")
@click.option("--cad-tolerance", type=click.FloatRange(min=0.0, min_open=True), default=None,
              help="Refit tolerance in model units [default: 1e-4 of the model's size].")
@force_option()
@json_option()
def deform(case_file: Path, output: Path, assignments: list, lattice_out: Path | None,
           cad_in: Path | None, cad_method: str, cad_tolerance: float | None,
           force: bool, as_json: bool) -> None:
    """Solve a parameterization file and write the deformed geometry.

    Targets come from the file; --set changes some of them for this run.  Prints the residual
    table: every parameter's target, achieved value and residual.  With --cad, the solved
    deformation is taken back to the CAD model (paper §7) and --output is a STEP/IGES file.
    """
    from ..io import write_geometry, write_lattice

    with support.json_errors(as_json):
        case = support.load(case_file)
        support.apply_assignments(case, assignments)
        support.check_outputs([output, lattice_out], case, force)
        result = support.solve(case)
        if cad_in is not None:
            cad_report = _deform_cad(case, cad_in, output, cad_method, cad_tolerance, force)
        else:
            cad_report = None
            write_geometry(output, case.model.deformed_geometry())
        written = [str(output)]
        if lattice_out is not None:
            lattices, disps = _lattices(case.model, result.D)
            write_lattice(lattice_out, lattices, disps)
            written.append(str(lattice_out))
        rows = support.parameter_rows(case, result)
    support.warn_out_of_bounds(rows)
    summary = {
        "case": str(case_file), "written": written, "max_residual": result.max_residual,
        "energy": result.energy, "iterations": result.iterations, "converged": result.converged,
        "max_displacement": float(np.linalg.norm(result.points - case.model.geometry.points,
                                                 axis=1).max(initial=0.0)),
        "timings": result.timings, "parameters": rows,
    }
    if cad_report is not None:
        summary["cad"] = cad_report
    if as_json:
        support.emit_json(summary)
        return
    console = support.stdout_console()
    console.print(support.residual_table(rows, f"{case_file.name}: residuals"))
    console.print(f"max residual {result.max_residual:.2e}, energy {result.energy:.4g}, "
                  f"{result.iterations} iteration(s), max displacement "
                  f"{summary['max_displacement']:.4g}")
    console.print(f"wrote {', '.join(written)}")


def _deform_cad(case, cad_in: Path, output: Path, method: str, tolerance: float | None,
               force: bool) -> dict:
    """Take the solved deformation back to a CAD model; write it whole or not at all."""
    from ..cad.model import CAD_SUFFIXES, read_cad
    from ..cad.refit import refit
    from ..cad.transfer import pole_transfer
    from ..cad.write import write_cad
    from ..errors import InputError

    if output.suffix.lower() not in CAD_SUFFIXES:
        raise InputError(f"with --cad, --output must be a CAD file ({', '.join(CAD_SUFFIXES)}), "
                         f"got {output.name!r}")
    model = read_cad(cad_in)
    if method == "refit":
        if tolerance is None:
            lo, hi = model.bounding_box()
            tolerance = 1e-4 * float(max(hi - lo))
        deformed = refit(model, case.model, tolerance)
    else:
        deformed = pole_transfer(model, case.model)
    rep = deformed.report()
    write_cad(deformed, output, overwrite=True, protect=(cad_in, *case.sources))
    return {"method": deformed.method, "max_deviation": rep["max_deviation"],
            "rms_deviation": rep["rms_deviation"], "max_gap": rep["max_gap"],
            "faces": len(model.faces), "poles": rep["poles"]}


def _lattices(model, D):
    from ..errors import InputError
    from ..lattice.lattice import Lattice

    parts, disps, start = [], [], 0
    for part in model.deformer.parts:
        if not isinstance(part, Lattice):
            raise InputError(f"--lattice-out needs lattice deformers; this case uses "
                             f"{part.name!r}")
        parts.append(part)
        disps.append(D[start : start + part.n_control])
        start += part.n_control
    return parts, disps


# ---------------------------------------------------------------------------------- sensitivities
@click.command()
@click.argument("case_file", metavar="CASE.toml", type=_EXISTING)
@output_option("VTK file to write (.vtu or .vtk) with one point field per parameter value.")
@click.option("--param", "params", multiple=True, metavar="NAME",
              help="A parameter (all its components), one component (top.y) or a group input "
                   "(tip.ry). Repeatable; default the design variables.")
@set_option()
@force_option()
@json_option()
def sensitivities(case_file: Path, output: Path, params: tuple[str, ...], assignments: list,
                  force: bool, as_json: bool) -> None:
    """Write the exact sensitivity fields dT/dX of the surface as VTK point data.

    The case is solved first (with --set values); the fields are at that solution.  Each field
    "dT_d<name>" is the displacement of every vertex per unit change of one parameter value;
    "displacement" is the solved deformation.  Open the file in ParaView and colour or warp by
    a field.
    """
    from ..errors import InputError
    from ..io import write_vtk

    if output.suffix.lower() not in (".vtu", ".vtk"):
        raise click.BadParameter(f"{output.name!r}: the output must be .vtu or .vtk",
                                 param_hint="'-o'")
    with support.json_errors(as_json):
        case = support.load(case_file)
        support.apply_assignments(case, assignments)
        support.check_outputs([output], case, force)
        result = support.solve(case)
        try:
            with support.status("sensitivities"):
                labels, S = case.sensitivities(list(params) or None)
        except InputError as exc:
            if params:
                raise click.BadParameter(str(exc), param_hint="'--param'") from None
            raise
        n, d = case.model.points.shape
        fields = {"displacement": result.points - case.model.geometry.points}
        norms = {}
        for j, label in enumerate(labels):
            field = S[:, j].reshape(n, d)
            fields[f"dT_d{label}"] = field
            norms[label] = float(np.linalg.norm(field, axis=1).max(initial=0.0))
        write_vtk(output, case.model.deformed_geometry(), fields)
    summary = {"case": str(case_file), "written": [str(output)],
               "fields": [f"dT_d{lab}" for lab in labels], "max_norm": norms,
               "max_residual": result.max_residual}
    if as_json:
        support.emit_json(summary)
        return
    from rich.table import Table

    table = Table(title=f"{case_file.name}: sensitivity fields in {output.name}")
    table.add_column("field")
    table.add_column("max |dT/dX|", justify="right")
    for label in labels:
        table.add_row(f"dT_d{label}", f"{norms[label]:.4g}")
    console = support.stdout_console()
    console.print(table)
    console.print(f"wrote {output} ({n} vertices, {len(labels)} fields + displacement)")


# ---------------------------------------------------------------------------------- plot
@click.command()
@click.argument("case_file", metavar="CASE.toml", type=_EXISTING)
@output_option("PNG picture to write.")
@set_option()
@click.option("--lattice/--no-lattice", default=True, show_default=True,
              help="Draw the control lattice.")
@click.option("--labels/--no-labels", default=True, show_default=True,
              help="Write parameter names next to their vertices.")
@click.option("--sensitivity", "sensitivity", metavar="NAME",
              help="Colour the surface by |dT/dX| for one parameter value (top.y, tip.tz).")
@force_option()
@json_option()
def plot(case_file: Path, output: Path, assignments: list, lattice: bool, labels: bool,
         sensitivity: str | None, force: bool, as_json: bool) -> None:
    """Draw a parameterization: geometry, lattice, pilot points, parameters labelled.

    The baseline is dashed, the solved shape (with --set values) solid; design variables are
    marked in red, constraints in black.  With --sensitivity the surface is coloured by the
    length of the exact sensitivity dT/dX of every vertex to that value.
    """
    from ..case.picture import plot_case

    if output.suffix.lower() != ".png":
        raise click.BadParameter(f"{output.name!r}: the picture is written as .png",
                                 param_hint="'-o'")
    with support.json_errors(as_json):
        case = support.load(case_file)
        support.apply_assignments(case, assignments)
        support.check_outputs([output], case, force)
        result = support.solve(case)
        field, field_label = None, ""
        if sensitivity is not None:
            field, field_label = _sensitivity_field(case, sensitivity)
        with support.status("drawing"):
            plot_case(case, output, points=result.points, D=result.D, lattice=lattice,
                      labels=labels, field=field, field_label=field_label)
    summary = {"case": str(case_file), "written": [str(output)],
               "parameters": [p.name for p in case.model.parameters],
               "max_residual": result.max_residual}
    if field is not None:
        summary["sensitivity"] = {"quantity": sensitivity, "max_norm": float(field.max())}
    if as_json:
        support.emit_json(summary)
        return
    support.stdout_console().print(f"wrote {output}")


def _sensitivity_field(case, name: str) -> tuple[np.ndarray, str]:
    """``|dT/dX|`` per vertex for one quantity (a usage error unless exactly one)."""
    from ..errors import InputError

    try:
        labels = case.expand([name])
    except InputError as exc:
        raise click.BadParameter(str(exc), param_hint="'--sensitivity'") from None
    if len(labels) != 1:
        raise click.BadParameter(f"{name!r} has {len(labels)} values; name one of them: "
                                 f"{', '.join(labels)}", param_hint="'--sensitivity'")
    _, S = case.sensitivities(labels)
    n, d = case.model.points.shape
    return np.linalg.norm(S[:, 0].reshape(n, d), axis=1), f"|dT/d {labels[0]}|"

"""The workflow commands: ``inspect``, ``deform``, ``sensitivities`` and ``plot``.

They take a geometry file (``inspect``) or a parameterization file (the others, see
:mod:`shapeparam.case`), show progress on stderr while the case is set up, and print a table —
or, with ``--json``, one JSON document — on stdout, errors included.  Exit codes: 0 success, 1 a
shapeparam error (bad file, failed solve, refused overwrite), 2 a usage error (bad option,
unknown ``--set`` name, a target outside its bounds without ``--ignore-bounds``), 3 targets not
met (nothing written; ``--best-fit`` accepts the least-squares fit).  Outputs are written
atomically, only after the solve succeeded, and never replace an input file unless ``--force``.
"""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from . import _workflow_support as support
from .options import (
    allow_folds_option,
    best_fit_option,
    force_option,
    ignore_bounds_option,
    json_option,
    option_rules,
    output_option,
    set_option,
)

__all__ = ["deform", "inspect", "plot", "sensitivities"]

_EXISTING = click.Path(exists=True, dir_okay=False, path_type=Path)


# ---------------------------------------------------------------------------------- inspect
@click.command()
@click.argument("geometry", type=_EXISTING)
@click.option(
    "--points",
    default=8,
    show_default=True,
    type=click.IntRange(min=4),
    help="Control points along the longest axis of the suggested lattice.",
)
@click.option(
    "--padding",
    default=0.1,
    show_default=True,
    type=click.FloatRange(min=0.0),
    help="Margin of the suggested lattice, a fraction of the largest extent.",
)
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
    for key, value in (
        ("faces", str(cad["faces"])),
        ("edges", str(cad["edges"])),
        ("shared edges", str(cad["shared_edges"])),
        ("surface types", ", ".join(cad["surface_types"])),
        ("poles", str(cad["poles"])),
        ("pole box min", "(" + ", ".join(f"{x:.6g}" for x in lo) + ")"),
        ("pole box max", "(" + ", ".join(f"{x:.6g}" for x in hi) + ")"),
    ):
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

    rows = [
        ("format", str(info.get("format"))),
        ("dimension", f"{info['dim']}D"),
        ("vertices", str(info["vertices"])),
    ]
    if "faces" in info:
        rows += [
            ("faces", str(info["faces"])),
            ("watertight", "yes" if info["watertight"] else "[red]no[/red]"),
            ("consistent winding", "yes" if info["winding_consistent"] else "[red]no[/red]"),
            ("connected pieces", str(info["pieces"])),
            ("surface area", f"{info['area']:.6g}"),
        ]
        if "volume" in info:
            rows.append(("volume", f"{info['volume']:.6g}"))
        if info["degenerate_faces"]:
            rows.append(("degenerate faces", f"[yellow]{info['degenerate_faces']}[/yellow]"))
        if "component_ids" in info:
            rows.append(
                (
                    "component ids",
                    ", ".join(f"{k}: {v} faces" for k, v in info["component_ids"].items()),
                )
            )
    else:
        rows += [
            ("segments", str(info["segments"])),
            ("closed", "yes" if info["closed"] else "no"),
            ("length", f"{info['length']:.6g}"),
        ]
        if "enclosed_area" in info:
            rows.append(("enclosed area", f"{info['enclosed_area']:.6g} ({info['orientation']})"))
    rows += [
        ("bounds min", vec(b["min"])),
        ("bounds max", vec(b["max"])),
        ("extent", vec(b["extent"])),
    ]
    if info["duplicate_vertices"]:
        rows.append(("duplicate vertices", f"[yellow]{info['duplicate_vertices']}[/yellow]"))
    if info["sections"]:
        rows.append(("sections", ", ".join(f"{k} ({v})" for k, v in info["sections"].items())))
    lat = info["lattice"]
    rows.append(
        (
            "suggested lattice",
            "x".join(map(str, lat["shape"]))
            + f", padding {lat['padding']:g} (spacing {lat['spacing']:.3g})",
        )
    )
    for key, value in rows:
        table.add_row(key, value)
    console.print(table)
    console.print("Start a parameterization file with:\n")
    console.print(f'geometry = "{Path(info["file"]).name}"\n', markup=False, highlight=False)
    console.print(lat["toml"], markup=False, highlight=False)


# ---------------------------------------------------------------------------------- deform
@click.command()
@click.argument("case_file", metavar="CASE.toml", type=_EXISTING)
@click.option(
    "--output",
    "--out",
    "-o",
    "output",
    required=True,
    type=click.Path(path_type=Path),
    help="Deformed geometry to write (format by suffix: .stl .tri .dat .vtu ...); "
    "with --mesh, the deformed volume mesh (.su2 .vtu .cgns, or an OpenFOAM case "
    "directory).",
)
@set_option()
@click.option(
    "--lattice-out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write the deformed lattice as a Plot3D FFD file.",
)
@click.option(
    "--points",
    "points_in",
    type=click.Path(exists=True, path_type=Path),
    help="Also deform this point set (.npy, .zarr, .h5), streamed in chunks.",
)
@click.option(
    "--points-out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Where the deformed --points go (.npy, written whole or not at all).",
)
@click.option(
    "--mesh",
    "mesh_path",
    type=click.Path(exists=True, path_type=Path),
    help="A volume mesh to deform with the same deformation (.su2 .vtu .cgns, or an "
    "OpenFOAM case / polyMesh directory); --output names the deformed mesh.",
)
@click.option(
    "--freeze-layers",
    default=2,
    show_default=True,
    type=click.IntRange(0, 3),
    help="With --mesh: outer control layers held still (2: motion C1 across the lattice boundary).",
)
@click.option(
    "--allow-inverted",
    is_flag=True,
    help="With --mesh: write the mesh even if the deformation inverts cells.",
)
@click.option(
    "--chunk",
    type=click.IntRange(min=1),
    default=None,
    help="Points moved at a time for --points and --mesh (bounds the memory) "
    "[default: 1,000,000 for --points, all at once for --mesh].",
)
@click.option(
    "--cad",
    "cad_in",
    type=_EXISTING,
    default=None,
    metavar="IN.step",
    help="A STEP/IGES model to deform too; --output then names the deformed CAD file.",
)
@click.option(
    "--cad-method",
    type=click.Choice(["refit", "transfer"]),
    default="refit",
    show_default=True,
    help="Back to CAD by refitting the faces or by moving their poles.",
)
@click.option(
    "--cad-tolerance",
    type=click.FloatRange(min=0.0, min_open=True),
    default=None,
    help="Refit tolerance in model units [default: 1e-4 of the model's size].",
)
@best_fit_option()
@allow_folds_option()
@ignore_bounds_option()
@force_option()
@json_option()
@option_rules(
    exclusive=(("mesh_path", "cad_in"),),
    together=(("points_in", "points_out"),),
    requires={
        "freeze_layers": ("mesh_path",),
        "allow_inverted": ("mesh_path",),
        "chunk": ("points_in", "mesh_path"),
        "cad_method": ("cad_in",),
        "cad_tolerance": ("cad_in",),
    },
    why={"mesh_path": "each one names what --output is"},
)
def deform(
    case_file: Path,
    output: Path,
    assignments: list,
    lattice_out: Path | None,
    points_in: Path | None,
    points_out: Path | None,
    mesh_path: Path | None,
    freeze_layers: int,
    allow_inverted: bool,
    chunk: int | None,
    cad_in: Path | None,
    cad_method: str,
    cad_tolerance: float | None,
    best_fit: bool,
    allow_folds: bool,
    ignore_bounds: bool,
    force: bool,
    as_json: bool,
) -> None:
    """Solve a parameterization file and write the deformed geometry (or volume mesh).

    Targets come from the file; --set changes some of them for this run.  Prints the residual
    table: every parameter's target, achieved value and residual.  With --mesh the volume mesh
    is moved by the same deformation, its quality checked before writing (a deformation that
    inverts cells is refused unless --allow-inverted), and written with only its coordinates
    changed.
    """
    from ..case.motion import section_motions
    from ..io import write_geometry, write_lattice

    quality = None
    with support.json_errors(as_json):
        case = support.load(case_file)
        support.apply_assignments(case, assignments)
        support.check_bounds(case, ignore_bounds)
        support.check_outputs([output, lattice_out, points_out], case, force)
        if points_out is not None and points_out.suffix.lower() != ".npy":
            raise click.BadParameter("must be a .npy file", param_hint="'--points-out'")
        if mesh_path is not None and output.resolve() == mesh_path.resolve():
            from ..errors import InputError

            raise InputError(f"refusing to overwrite the input mesh `{mesh_path}`")
        if lattice_out is not None:
            _lattices(case.model, case.model.D)  # refuse before solving or writing anything
        result = support.solve(case)
        rows = support.parameter_rows(case, result)
        missed = support.check_targets_met(case, rows, best_fit)
        flipped = support.check_folds(case, result, allow_folds)
        motions = section_motions(case, result.points)  # measured before anything is written
        cad_report = None
        if mesh_path is None and cad_in is None:
            deformed = case.model.deformed_geometry()
            writers = [(output, lambda: write_geometry(output, deformed))]
        else:
            writers = []
        if lattice_out is not None:
            lattices, disps = _lattices(case.model, result.D)
            writers.append((lattice_out, lambda: write_lattice(lattice_out, lattices, disps)))
        if mesh_path is not None:  # quality checked before anything is written
            quality = _deform_mesh(
                case, result, mesh_path, output, freeze_layers, allow_inverted, chunk, force
            )
        if cad_in is not None:  # checked (deviation, gaps, validity) before it is written
            cad_report = _deform_cad(case, cad_in, output, cad_method, cad_tolerance)
        support.write_all(writers)  # every output, or none of them
        written = ([str(output)] if mesh_path is not None or cad_in is not None else []) + [
            str(p) for p, _ in writers
        ]
        if points_in is not None:  # streamed: its own file, written whole or not at all
            from ._stream import stream_points

            stream_points(
                case.model,
                result.D,
                points_in,
                points_out,
                chunk=chunk or 1_000_000,
                force=force,
                show=not as_json,
            )
            written.append(str(points_out))
    support.warn_out_of_bounds(rows)
    summary = {
        "case": str(case_file),
        "written": written,
        "max_residual": result.max_residual,
        "energy": result.energy,
        "iterations": result.iterations,
        "converged": result.converged,
        "max_displacement": float(
            np.linalg.norm(result.points - case.model.geometry.points, axis=1).max(initial=0.0)
        ),
        "timings": result.timings,
        "parameters": rows,
        "free_sections": motions,
        "targets_met": not missed,
        "missed": [m["name"] for m in missed],
        "flipped": flipped,
    }
    if quality is not None:
        summary["mesh_quality"] = quality.as_dict()
    if cad_report is not None:
        summary["cad"] = cad_report
    if as_json:
        support.emit_json(summary)
        return
    console = support.stdout_console()
    console.print(support.residual_table(rows, f"{case_file.name}: residuals"))
    if motions:
        console.print(support.section_table(motions, "free sections: how far each moved"))
    console.print(
        f"max residual {result.max_residual:.2e}, energy {result.energy:.4g}, "
        f"{result.iterations} iteration(s), max displacement "
        f"{summary['max_displacement']:.4g}"
    )
    if missed:
        support.stderr_console().print(
            f"[yellow]best fit[/yellow]: {len(missed)} target(s) not met: "
            + ", ".join(f"{m['name']} by {m['max_residual']:.3g}" for m in missed)
        )
    if quality is not None:
        console.print(_quality_table(quality))
    console.print(f"wrote {', '.join(written)}")


def _deform_mesh(
    case,
    result,
    mesh_path: Path,
    output: Path,
    freeze_layers: int,
    allow_inverted: bool,
    chunk: int | None,
    force: bool,
):
    """Move a volume mesh by the solved deformation; check it; write it."""
    from ..io.volume_files import read_volume_mesh, write_volume_mesh
    from ..volume.check import deform_checked
    from ..volume.deform import MeshDeformation

    with support.status(f"reading {mesh_path.name}"):
        mesh = read_volume_mesh(mesh_path)
    d = case.model.deformer.dim
    coords = tuple(range(d)) if mesh.dim > d else None
    with support.status(f"embedding {mesh.n_points} mesh points"):
        md = MeshDeformation(
            case.model.deformer, mesh, freeze_layers=freeze_layers, coordinates=coords, chunk=chunk
        )
        md.check_surface(case.model.geometry.points)
    with support.status("deforming and checking the mesh"):
        deformed, report = deform_checked(md, result.D, allow_inverted=allow_inverted)
    with support.status(f"writing {output}"):
        write_volume_mesh(output, deformed, overwrite=force)
    return report


def _quality_table(report):
    from rich.table import Table

    table = Table(title="volume mesh quality")
    table.add_column("")
    table.add_column("before", justify="right")
    table.add_column("after", justify="right")
    b, a = report.before, report.after
    for label, x, y in [
        ("cells", b.n_cells, a.n_cells),
        ("inverted cells", b.n_inverted, a.n_inverted),
        ("min volume", f"{b.min_volume:.4g}", f"{a.min_volume:.4g}"),
        ("max skewness", f"{b.max_skewness:.4g}", f"{a.max_skewness:.4g}"),
        (
            "max non-orthogonality",
            f"{b.max_non_orthogonality:.3f}",
            f"{a.max_non_orthogonality:.3f}",
        ),
        (
            "min scaled Jacobian",
            "-" if b.min_scaled_jacobian is None else f"{b.min_scaled_jacobian:.4g}",
            "-" if a.min_scaled_jacobian is None else f"{a.min_scaled_jacobian:.4g}",
        ),
    ]:
        table.add_row(label, str(x), str(y))
    if report.fold is not None:
        table.add_row("lattice map min det J", "1", f"{report.fold.min_det:.4g}")
    return table


def _deform_cad(case, cad_in: Path, output: Path, method: str, tolerance: float | None) -> dict:
    """Take the solved deformation back to a CAD model; write it whole or not at all."""
    from ..cad.model import CAD_SUFFIXES, read_cad
    from ..cad.refit import refit
    from ..cad.transfer import pole_transfer
    from ..cad.write import write_cad
    from ..errors import InputError

    if output.suffix.lower() not in CAD_SUFFIXES:
        raise InputError(
            f"with --cad, --output must be a CAD file ({', '.join(CAD_SUFFIXES)}), "
            f"got {output.name!r}"
        )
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
    return {
        "method": deformed.method,
        "max_deviation": rep["max_deviation"],
        "rms_deviation": rep["rms_deviation"],
        "max_gap": rep["max_gap"],
        "faces": len(model.faces),
        "poles": rep["poles"],
    }


def _lattices(model, D):
    from ..errors import InputError
    from ..lattice.lattice import Lattice

    parts, disps, start = [], [], 0
    for part in model.deformer.parts:
        if not isinstance(part, Lattice):
            raise InputError(f"--lattice-out needs lattice deformers; this case uses {part.name!r}")
        parts.append(part)
        disps.append(D[start : start + part.n_control])
        start += part.n_control
    return parts, disps


# ---------------------------------------------------------------------------------- sensitivities
@click.command()
@click.argument("case_file", metavar="CASE.toml", type=_EXISTING)
@output_option("VTK file to write (.vtu or .vtk) with one point field per parameter value.")
@click.option(
    "--param",
    "params",
    multiple=True,
    metavar="NAME",
    help="A parameter (all its components), one component (top.y) or a group input "
    "(tip.ry). Repeatable; default the design variables.",
)
@set_option()
@best_fit_option()
@allow_folds_option()
@ignore_bounds_option()
@force_option()
@json_option()
def sensitivities(
    case_file: Path,
    output: Path,
    params: tuple[str, ...],
    assignments: list,
    best_fit: bool,
    allow_folds: bool,
    ignore_bounds: bool,
    force: bool,
    as_json: bool,
) -> None:
    """Write the exact sensitivity fields dT/dX of the surface as VTK point data.

    The case is solved first (with --set values); the fields are at that solution.  Each field
    "dT_d<name>" is the displacement of every vertex per unit change of one parameter value;
    "displacement" is the solved deformation.  Open the file in ParaView and colour or warp by
    a field.
    """
    from ..errors import InputError
    from ..io import write_vtk

    if output.suffix.lower() not in (".vtu", ".vtk"):
        raise click.BadParameter(
            f"{output.name!r}: the output must be .vtu or .vtk", param_hint="'-o'"
        )
    with support.json_errors(as_json):
        case = support.load(case_file)
        support.apply_assignments(case, assignments)
        support.check_bounds(case, ignore_bounds)
        support.check_outputs([output], case, force)
        result = support.solve(case)
        support.check_targets_met(case, support.parameter_rows(case, result), best_fit)
        support.check_folds(case, result, allow_folds)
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
    summary = {
        "case": str(case_file),
        "written": [str(output)],
        "fields": [f"dT_d{lab}" for lab in labels],
        "max_norm": norms,
        "max_residual": result.max_residual,
    }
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
@click.option(
    "--lattice/--no-lattice", default=True, show_default=True, help="Draw the control lattice."
)
@click.option(
    "--labels/--no-labels",
    default=True,
    show_default=True,
    help="Write parameter names next to their vertices.",
)
@click.option(
    "--sensitivity",
    "sensitivity",
    metavar="NAME",
    help="Colour the surface by |dT/dX| for one parameter value (top.y, tip.tz).",
)
@click.option(
    "--normal",
    is_flag=True,
    help="With --sensitivity: colour by the signed normal component n·dT/dX "
    "(outward positive), the part that changes the shape.",
)
@best_fit_option()
@allow_folds_option()
@ignore_bounds_option()
@force_option()
@json_option()
def plot(
    case_file: Path,
    output: Path,
    assignments: list,
    lattice: bool,
    labels: bool,
    sensitivity: str | None,
    normal: bool,
    best_fit: bool,
    allow_folds: bool,
    ignore_bounds: bool,
    force: bool,
    as_json: bool,
) -> None:
    """Draw a parameterization: geometry, lattice, pilot points, parameters labelled.

    The baseline is dashed, the solved shape (with --set values) solid; design variables are
    marked in red, constraints in black.  With --sensitivity the surface is coloured by the
    length of the exact sensitivity dT/dX of every vertex to that value.
    """
    from ..case.picture import plot_case

    if output.suffix.lower() != ".png":
        raise click.BadParameter(
            f"{output.name!r}: the picture is written as .png", param_hint="'-o'"
        )
    with support.json_errors(as_json):
        case = support.load(case_file)
        support.apply_assignments(case, assignments)
        support.check_bounds(case, ignore_bounds)
        support.check_outputs([output], case, force)
        result = support.solve(case)
        support.check_targets_met(case, support.parameter_rows(case, result), best_fit)
        support.check_folds(case, result, allow_folds)
        field, field_label = None, ""
        if normal and sensitivity is None:
            raise click.BadParameter("--normal needs --sensitivity NAME", param_hint="'--normal'")
        if sensitivity is not None:
            field, field_label = _sensitivity_field(case, sensitivity, normal=normal)
        with support.status("drawing"):
            plot_case(
                case,
                output,
                points=result.points,
                D=result.D,
                lattice=lattice,
                labels=labels,
                field=field,
                field_label=field_label,
            )
    summary = {
        "case": str(case_file),
        "written": [str(output)],
        "parameters": [p.name for p in case.model.parameters],
        "max_residual": result.max_residual,
    }
    if field is not None:
        summary["sensitivity"] = {"quantity": sensitivity, "max_norm": float(field.max())}
    if as_json:
        support.emit_json(summary)
        return
    support.stdout_console().print(f"wrote {output}")


def _sensitivity_field(case, name: str, *, normal: bool = False) -> tuple[np.ndarray, str]:
    """``|dT/dX|`` (or, with ``normal``, the signed ``n·dT/dX``) per vertex for one quantity
    (a usage error unless exactly one)."""
    from ..errors import InputError

    try:
        labels = case.expand([name])
    except InputError as exc:
        raise click.BadParameter(str(exc), param_hint="'--sensitivity'") from None
    if len(labels) != 1:
        raise click.BadParameter(
            f"{name!r} has {len(labels)} values; name one of them: {', '.join(labels)}",
            param_hint="'--sensitivity'",
        )
    _, S = case.sensitivities(labels)
    n, d = case.model.points.shape
    field = S[:, 0].reshape(n, d)
    if normal:
        from ..case.picture import vertex_normals

        nrm = vertex_normals(case.model.geometry, case.model.points)
        return np.einsum("ij,ij->i", field, nrm), f"n · dT/d {labels[0]}"
    return np.linalg.norm(field, axis=1), f"|dT/d {labels[0]}|"

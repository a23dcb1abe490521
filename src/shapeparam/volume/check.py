"""Deform a volume mesh and check it before anything is written.

:func:`deform_checked` deforms, measures the mesh before and after
(:func:`~shapeparam.volume.quality.mesh_quality`) and samples the lattice map's Jacobian
(:func:`~shapeparam.volume.foldover.lattice_jacobian`); a deformation that inverts cells is
refused with :class:`~shapeparam.errors.MeshQualityError` naming how many and where, unless
``allow_inverted``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from numpy.typing import ArrayLike

from ..errors import InputError, MeshQualityError
from ..io.volume_mesh import VolumeMesh
from .deform import MeshDeformation
from .foldover import FoldReport, lattice_jacobian
from .quality import MeshQuality, mesh_quality
from .topology import extrude_2d, mesh_topology

__all__ = ["QualityReport", "deform_checked"]


@dataclass(frozen=True)
class QualityReport:
    """Mesh quality before and after a deformation, and the map's sampled Jacobian.

    Attributes
    ----------
    before, after : MeshQuality
    fold : FoldReport or None
        ``None`` when the deformer has no lattice.
    """

    before: MeshQuality
    after: MeshQuality
    fold: FoldReport | None

    def as_dict(self) -> dict[str, Any]:
        """JSON-able summary."""
        out: dict[str, Any] = {"before": self.before.as_dict(), "after": self.after.as_dict()}
        if self.fold is not None:
            out["lattice_min_jacobian"] = self.fold.min_det
            out["lattice_folds"] = int(self.fold.folds.shape[0])
        return out


def deform_checked(
    md: MeshDeformation, D: ArrayLike, *, allow_inverted: bool = False
) -> tuple[VolumeMesh, QualityReport]:
    """Deform the mesh by ``D`` and check its quality.

    Parameters
    ----------
    md : MeshDeformation
    D : (n_control, d) array_like
    allow_inverted : bool
        Return the mesh even if cells are inverted (the report still says so).

    Returns
    -------
    mesh : VolumeMesh
    report : QualityReport

    Raises
    ------
    MeshQualityError
        Cells inverted by the deformation (not already inverted before), and not
        ``allow_inverted``; the message gives the count, the first cells and their centres.
    """
    mesh = md.mesh
    base = extrude_2d(mesh) if mesh.dim == 2 else mesh
    topo = mesh_topology(base)
    before = mesh_quality(mesh, topology=topo)
    deformed = md.deformed(D)
    after = mesh_quality(deformed, topology=topo)
    try:
        fold = lattice_jacobian(md.deformer, D)
    except InputError:
        fold = None
    report = QualityReport(before, after, fold)
    if after.n_inverted > before.n_inverted and not allow_inverted:
        where = "; ".join(
            f"cell {c} at ({', '.join(f'{v:.4g}' for v in x)})"
            for c, x in zip(after.inverted[:5], after.inverted_centres[:5])
        )
        folds = ""
        if fold is not None and fold.folds.shape[0]:
            folds = (
                f"; the lattice map folds over (Jacobian determinant down to "
                f"{fold.min_det:.3g}) at {fold.folds.shape[0]} sample points"
            )
        raise MeshQualityError(
            f"the deformation inverts {after.n_inverted - before.n_inverted} cell(s) of the "
            f"{after.n_cells} (min volume {after.min_volume:.3g}): {where}{folds}. Nothing was "
            "written; reduce the deformation, or write it anyway (--allow-inverted)",
            report=report,
        )
    return deformed, report

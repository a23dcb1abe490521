r"""Shared pieces of the nonlinear shape parameters: a base class and small vector kernels.

Conventions (see :mod:`shapeparam.core.parameter`): a parameter reading ``k`` vertices sees their
coordinates as ``P`` ``(k, d)``; jacobian columns and hessian rows/columns are vertex major
(``v * d + j``).  The kernels here are vectorised over elements (faces, edges, chain vertices):

* :func:`skew` — the cross-product matrix :math:`[v]_\times` with :math:`[v]_\times x = v \times x`;
* :func:`scatter_gradient` — sum per-element gradients into one ``(k d,)`` row;
* :func:`assemble_blocks` — sum per-element dense blocks into a sparse ``(k d, k d)`` matrix.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..core.parameter import ShapeParameter
from ..errors import InputError, SolveError
from ..geometry import Geometry

__all__ = [
    "NonlinearParameter",
    "ResidualParameter",
    "assemble_blocks",
    "describe_with",
    "scatter_gradient",
    "skew",
    "unit",
]


def skew(v: NDArray) -> NDArray:
    """Cross-product matrices ``(..., 3, 3)`` of vectors ``(..., 3)``: ``skew(v) @ x = v × x``."""
    v = np.asarray(v, dtype=np.float64)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def unit(v: NDArray) -> tuple[NDArray, NDArray]:
    """Unit vectors and lengths of ``v`` ``(..., d)``: ``(v / |v|, |v|)`` (lengths ``(...,)``)."""
    n = np.linalg.norm(v, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return v / n[..., None], n


def scatter_gradient(idx: NDArray, grads: NDArray, n_vertices: int) -> NDArray:
    """Sum per-element vertex gradients into one flat row.

    Parameters
    ----------
    idx : (e, q) int ndarray
        Local vertex indices of each element.
    grads : (e, q, d) ndarray
        Gradient of the element's term with respect to each of its vertices.
    n_vertices : int
        ``k``, the number of local vertices.

    Returns
    -------
    (k d,) ndarray
    """
    d = grads.shape[-1]
    cols = (idx[..., None] * d + np.arange(d)).ravel()
    return np.bincount(cols, weights=grads.ravel(), minlength=n_vertices * d)


def assemble_blocks(idx: NDArray, blocks: NDArray, n_vertices: int) -> sps.csr_array:
    """Sum per-element dense blocks into a sparse symmetric matrix.

    Parameters
    ----------
    idx : (e, q) int ndarray
        Local vertex indices of each element.
    blocks : (e, q d, q d) ndarray
        Each element's matrix in its own vertex-major ordering.
    n_vertices : int
        ``k``.

    Returns
    -------
    (k d, k d) csr_array
        Duplicates summed.
    """
    e, q = idx.shape
    d = blocks.shape[-1] // q
    dof = (idx[..., None] * d + np.arange(d)).reshape(e, q * d)
    rows = np.broadcast_to(dof[:, :, None], blocks.shape).ravel()
    cols = np.broadcast_to(dof[:, None, :], blocks.shape).ravel()
    kd = n_vertices * d
    return sps.csr_array((blocks.ravel(), (rows, cols)), shape=(kd, kd))


class NonlinearParameter(ShapeParameter):
    """Base of the nonlinear shape parameters: binding records the geometry's size.

    Subclasses validate their rest configuration in :meth:`_check_rest` (raising
    :class:`~shapeparam.errors.InputError`), and report a configuration met during a solve where
    they are not differentiable with :meth:`_degenerate` (a
    :class:`~shapeparam.errors.SolveError`; the solver then shortens its step).
    """

    linear: ClassVar[bool] = False

    def __init__(self, vertices: ArrayLike, *, name: str | None = None) -> None:
        super().__init__(vertices, name=name)
        self.length_scale = 1.0

    def _bind(self, geometry: Geometry) -> None:
        b = geometry.bounds
        self.length_scale = max(float(np.max(b[1] - b[0])), 1e-300)
        self._check_rest(geometry, np.asarray(geometry.points[self.vertices], dtype=np.float64))

    def _check_rest(self, geometry: Geometry, P: NDArray) -> None:
        """Validate the parameter on its rest coordinates ``P`` ``(k, d)`` (default: nothing)."""

    def _require_dim(self, geometry: Geometry, dims: tuple[int, ...]) -> None:
        if geometry.dim not in dims:
            raise InputError(
                f"{self.label} needs a {' or '.join(f'{d}D' for d in dims)} geometry, "
                f"got {geometry.dim}D"
            )

    def _require_bound(self) -> int:
        if self.dim is None:
            raise InputError(f"{self.label} is not bound to a geometry yet (add it to a model)")
        return self.dim

    def _degenerate(self, message: str) -> SolveError:
        return SolveError(f"{self.label}: {message}")


class ResidualParameter(NonlinearParameter):
    """A parameter whose values are residuals that vanish on the wanted shape (target 0).

    A scalar target is broadcast to every component, so ``target=0`` asks for the exact shape
    (straight, planar).
    """

    def check_target(self, target: ArrayLike) -> NDArray:
        arr = np.asarray(target, dtype=np.float64).reshape(-1)
        if arr.size == 1:
            arr = np.full(self.size, float(arr[0]))
        return super().check_target(arr)


def describe_with(param: ShapeParameter, **extra: Any) -> dict[str, Any]:
    """``param.describe()`` plus the keyword arguments that rebuild it."""
    out = ShapeParameter.describe(param)
    out.update(extra)
    return out

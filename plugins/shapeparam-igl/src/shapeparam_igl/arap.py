r"""As-rigid-as-possible energy on the surface, solved local–global by the model's iteration.

With rest vertices ``x``, deformed ``y = x + u``, rest and deformed edges ``e_ij = x_i − x_j``,
``e'_ij = y_i − y_j``, weights ``w_ij`` and one rotation ``R_i`` per vertex (Sorkine & Alexa 2007,
"spokes" energy),

.. math::  E(u) = \min_{R}\ \tfrac12 \sum_i \sum_{j \in N(i)} w_{ij}\,
           \lVert e'_{ij} - R_i e_{ij} \rVert^2 .

The weights are the stiffness weights of :mod:`shapeparam_igl.operators` (cotangent weights on
triangles, ``1/|e|`` on a polyline) *clamped at zero*: with the negative cotangent weights of
obtuse triangles the energy could be negative and has spurious minima (libigl keeps them; on
meshes without obtuse angles the two agree).  For fixed rotations the energy is quadratic:
``E = uᵀ K u − 2 b(R)ᵀ u + c`` with ``K = S⁺ ⊗ I_d`` (``S⁺`` the weighted graph Laplacian of the
clamped weights, positive semi-definite) and

.. math::  b_i = \tfrac12 \sum_{j \in N(i)} w_{ij} (R_i + R_j) e_{ij} - (S^+ x)_i .

:meth:`ArapEnergy.linear_term` fits the rotations at the current iterate (the *local* step:
``R_i`` is the rotation closest to ``Σ_j w_ij e'_ij e_ijᵀ``, by SVD) and returns ``b``; the model's
Newton–KKT loop then minimises ``uᵀKu − 2bᵀu`` under the constraints (the *global* step) and
repeats.  Each step lowers the energy; convergence is linear, so give the model a looser ``tol``
(e.g. ``1e-7``) and more iterations (``max_iter=200``) than for a quadratic energy.  At rest
every ``R_i = I`` and ``b = 0``: the rest shape costs nothing and is stationary.

Translations and rigid rotations cost exactly zero (unlike the harmonic energy, which charges
the rotation's displacement).  The sensitivities the model returns after an ARAP solve treat
``b`` as fixed at the solution, so they are those of the last global step, not the exact
derivative of the ARAP minimiser.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from shapeparam.core.deformer import Deformer
from shapeparam.core.energy import Energy

from .deformer import SurfaceDeformer
from .energies import require_surface

__all__ = ["ArapEnergy", "clamped_spokes", "fit_rotations"]


def fit_rotations(C: NDArray) -> NDArray:
    """Rotations ``R`` ``(n, d, d)`` maximising ``tr(Rᵀ C_i)`` for covariances ``C`` ``(n, d, d)``.

    ``C_i = U Σ Vᵀ`` gives ``R_i = U Vᵀ``, with the sign of ``U``'s last column flipped where
    that would be a reflection.
    """
    U, _, Vt = np.linalg.svd(C)
    det = np.linalg.det(U @ Vt)
    U[det < 0, :, -1] *= -1.0
    return U @ Vt


def clamped_spokes(surface: SurfaceDeformer) -> tuple[NDArray, NDArray, sps.csr_array]:
    """Edges ``(e, 2)``, clamped weights ``w⁺ = max(w, 0)`` ``(e,)`` and their Laplacian ``S⁺``."""
    edges, w = surface.spokes
    keep = w > 0
    edges, w = edges[keep], w[keep]
    n = surface.n_control
    i, j = edges[:, 0], edges[:, 1]
    S = sps.csr_array(
        (
            np.concatenate([-w, -w, w, w]),
            (np.concatenate([i, j, i, j]), np.concatenate([j, i, i, j])),
        ),
        shape=(n, n),
    )
    return edges, w, S


class ArapEnergy(Energy):
    """As-rigid-as-possible (spokes) energy; nonlinear, minimised local–global."""

    name: ClassVar[str] = "arap"

    def __init__(self) -> None:
        self._cache: tuple[SurfaceDeformer, tuple[NDArray, NDArray, sps.csr_array]] | None = None

    def _spokes(self, deformer: Deformer) -> tuple[NDArray, NDArray, sps.csr_array]:
        surface = require_surface(deformer, self.name)
        if self._cache is None or self._cache[0] is not surface:
            self._cache = (surface, clamped_spokes(surface))
        return self._cache[1]

    @property
    def is_quadratic(self) -> bool:
        return False

    def part_matrix(self, deformer: Deformer) -> sps.csr_array:
        """``K = S⁺ ⊗ I_d`` (the quadratic part for fixed rotations)."""
        _, _, S = self._spokes(deformer)
        return sps.csr_array(sps.kron(S, sps.identity(deformer.dim), format="csr"))

    def rotations(self, deformer: Deformer, D: NDArray) -> NDArray:
        """The local step: best-fit rotation ``(n, d, d)`` of every vertex's spokes at ``D``."""
        edges, w, _ = self._spokes(deformer)
        x = deformer.control_points
        d = deformer.dim
        y = x + np.asarray(D, dtype=np.float64).reshape(x.shape)
        i, j = edges[:, 0], edges[:, 1]
        e = x[i] - x[j]
        e1 = y[i] - y[j]
        outer = w[:, None, None] * e1[:, :, None] * e[:, None, :]
        C = np.zeros((x.shape[0], d, d))
        np.add.at(C, i, outer)
        np.add.at(C, j, outer)
        return fit_rotations(C)

    def linear_term(self, deformer: Deformer, D: NDArray) -> NDArray:
        """``b(Dᵏ)`` ``(n d,)`` for the rotations fitted at ``Dᵏ``."""
        edges, w, S = self._spokes(deformer)
        R = self.rotations(deformer, D)
        x = deformer.control_points
        i, j = edges[:, 0], edges[:, 1]
        e = x[i] - x[j]
        v = 0.5 * w[:, None] * np.einsum("kab,kb->ka", R[i] + R[j], e)
        b = np.zeros_like(x)
        np.add.at(b, i, v)
        np.add.at(b, j, -v)
        b -= S @ x
        return b.reshape(-1)

    def value(self, deformer: Deformer, D: NDArray, K: sps.sparray | None = None) -> float:
        """The ARAP energy at ``D`` ``(n, d)``, with the rotations fitted at ``D``."""
        edges, w, _ = self._spokes(deformer)
        R = self.rotations(deformer, D)
        x = deformer.control_points
        y = x + np.asarray(D, dtype=np.float64).reshape(x.shape)
        i, j = edges[:, 0], edges[:, 1]
        e = x[i] - x[j]
        e1 = y[i] - y[j]
        ri = e1 - np.einsum("kab,kb->ka", R[i], e)
        rj = e1 - np.einsum("kab,kb->ka", R[j], e)
        return float(
            0.5 * np.sum(w * (np.einsum("ka,ka->k", ri, ri) + np.einsum("ka,ka->k", rj, rj)))
        )

r"""The contract test kit: what every deformer, energy and shape parameter must satisfy.

Two layers:

* **check functions** (``check_*``) on plain objects, raising :class:`AssertionError` with a
  message naming the object and the size of the violation — usable from any test runner;
* **pytest suites** (:class:`DeformerContract`, :class:`EnergyContract`,
  :class:`ParameterContract`) parametrized over whatever the registry has installed
  (:func:`shapeparam.registry.get_registry`), so a third-party backend runs the same suite by
  subclassing them in its own tests::

      # plugins/my-backend/tests/test_my_contract.py
      from shapeparam.testing import ParameterContract, DeformerContract, EnergyContract

      class TestMyDeformer(DeformerContract):
          deformers = ("my-backend",)          # default None: every available deformer

      class TestMyEnergies(EnergyContract):
          deformers = ("my-backend",)

      class TestConstraintsOnMyBackend(ParameterContract):
          deformers = ("my-backend",)

The contract
------------
Deformer (``T = T0 + W D``):

1. the basis ``W`` of ``n`` points is ``(n, n_control)``, finite, and the same from
   :meth:`~shapeparam.core.deformer.Deformer.basis` and from the embedding (``basis``, ``rows``);
2. identity at zero: ``D = 0`` leaves every point where it is;
3. the map is linear in ``D``, and its jacobian is ``W``: central finite differences of
   ``deform(points, D)`` along random directions equal ``W`` times the direction; the embedding's
   ``apply_transpose`` is the adjoint of ``displacement`` (``⟨W D, G⟩ = ⟨D, Wᵀ G⟩``);
4. affine reproduction, *where promised*: if ``deformer.reproduces_affine`` is true, moving every
   control point by an affine map moves every embedded point by that map;
5. ``rebuilt(geometry)`` returns a rest deformer of the same dimension for a new baseline;
6. it describes itself: ``type(d).for_geometry(geometry, **d.get_options())`` rebuilds it with
   the same controls and the same basis, bit for bit (what case files rely on).

Energy (on each deformer it applies to; :class:`~shapeparam.errors.EnergyNotApplicableError`
means "not applicable" and skips):

7. ``K`` is ``(n_dof, n_dof)``, finite, symmetric and positive semi-definite;
8. a non-quadratic (local–global) energy has a finite linear term ``b(D)`` ``(n_dof,)``, a
   stationary rest shape (``K·0 − b(0) = 0``), and, if it overrides ``value``, the gradient of
   ``value`` is ``2 (K D − b(D))``.

Shape parameter:

9. the jacobian equals central finite differences of ``value``; a ``linear`` parameter is exactly
   affine; the weighted Hessian equals finite differences of the weighted jacobian;
10. through the solver, on every deformer: a target reached by some deformation of that deformer
   is met to ``1e-8`` of the geometry size.

Capabilities, declared on the interfaces
----------------------------------------
The kit reads only attributes the abstract classes declare and document, the same way for
built-ins and plugins:

``Deformer.reproduces_affine`` : bool (class attribute or property, default False)
    Checked by 4.  A clamped lattice, an RBF with affine polynomial part and the surface
    backend (``W = I``) promise it.
``Deformer.supported_dims`` : tuple of int (class attribute, default ``(2, 3)``)
    The suites only build the deformer on the kit's geometries of these dimensions.
``ShapeParameter.contract_examples(geometry)`` : classmethod, default ``[]``
    Instances to test on the kit's geometry (:func:`contract_geometry`).  A class that does not
    override it is skipped with a message saying so; one whose examples are empty in a
    dimension "does not apply" there.

Examples
--------
>>> import shapeparam as sp
>>> foil = contract_geometry(2)
>>> check_deformer(sp.Lattice.around(foil, shape=(6, 4)), foil)   # raises if broken
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from .core.deformer import Deformer
from .core.energy import Energy
from .core.parameter import ShapeParameter
from .errors import EnergyNotApplicableError
from .geometry import Geometry

__all__ = [
    "ContractCase",
    "DeformerContract",
    "EnergyContract",
    "ParameterContract",
    "check_affine_reproduction",
    "check_basis",
    "check_constraint_solve",
    "check_deformer",
    "check_energy",
    "check_energy_linear_term",
    "check_energy_matrix",
    "check_identity_at_zero",
    "check_jacobian",
    "check_options",
    "check_parameter",
    "check_parameter_hessian",
    "check_parameter_jacobian",
    "check_rebuilt",
    "constraint_cases",
    "contract_geometry",
    "declares_examples",
    "deformer_cases",
    "energy_cases",
    "parameter_examples",
    "promises",
]

#: Dense eigenvalue checks are done up to this many unknowns (random Rayleigh quotients above).
DENSE_CHECK_LIMIT = 3000


# =============================================================================== geometries
def contract_geometry(dim: int) -> Geometry:
    """The kit's small test geometry of dimension ``dim``.

    2D: a NACA 0012 airfoil, 41 vertices (closed polyline).  3D: a closed triangulated
    ellipsoid (semi-axes 1, 0.4, 0.15; 162 vertices) — small enough for dense checks.
    """
    if dim == 2:
        from .airfoil import naca4

        return naca4("0012", n=41)
    if dim == 3:
        import trimesh

        sphere = trimesh.creation.icosphere(subdivisions=2)
        pts = np.asarray(sphere.vertices) * np.array([1.0, 0.4, 0.15]) + np.array([0.5, 0.0, 0.0])
        return Geometry(pts, faces=np.asarray(sphere.faces), name="ellipsoid")
    raise ValueError(f"the kit has geometries of dimension 2 and 3, not {dim}")


def _scale(geometry: Geometry | NDArray) -> float:
    pts = geometry.points if isinstance(geometry, Geometry) else np.asarray(geometry)
    return max(float(np.ptp(pts, axis=0).max()), 1e-300)


def _label(obj: Any) -> str:
    return repr(getattr(obj, "name", None) or type(obj).__name__)


def promises(deformer: Deformer | type[Deformer]) -> dict[str, Any]:
    """What a deformer (instance or class) promises: ``reproduces_affine``, ``supported_dims``.

    ``reproduces_affine`` is None when asked of a class that makes it a property (it depends
    on the instance's options).
    """
    affine = deformer.reproduces_affine
    if isinstance(affine, property):  # asked on the class: unknown until built
        affine = None
    return {
        "reproduces_affine": None if affine is None else bool(affine),
        "supported_dims": tuple(deformer.supported_dims),
    }


def _dense(a: Any) -> NDArray:
    return a.toarray() if sps.issparse(a) else np.asarray(a, dtype=np.float64)


# =============================================================================== deformers
def check_basis(
    deformer: Deformer, points: NDArray, rng: np.random.Generator | None = None
) -> None:
    """Contract 1: shapes, finiteness, and ``basis`` = embedding ``basis`` = ``rows``."""
    rng = rng or np.random.default_rng(0)
    n = points.shape[0]
    W = deformer.basis(points)
    assert sps.issparse(W), f"deformer {_label(deformer)}: basis() must return a sparse array"
    assert W.shape == (n, deformer.n_control), (
        f"deformer {_label(deformer)}: basis has shape {W.shape}, "
        f"expected {(n, deformer.n_control)}"
    )
    Wd = _dense(W)
    assert np.isfinite(Wd).all(), f"deformer {_label(deformer)}: basis has non-finite entries"
    cp = np.asarray(deformer.control_points)
    assert cp.shape == (deformer.n_control, deformer.dim), (
        f"deformer {_label(deformer)}: control_points has shape {cp.shape}"
    )
    assert deformer.n_dof == deformer.n_control * deformer.dim
    emb = deformer.embed(points)
    assert emb.n_points == n and emb.n_control == deformer.n_control
    tol = 1e-12 * max(1.0, float(np.abs(Wd).max()))
    err = float(np.abs(_dense(emb.basis) - Wd).max()) if n else 0.0
    assert err <= tol, (
        f"deformer {_label(deformer)}: embedding basis differs from basis() by {err:.3g}"
    )
    idx = rng.choice(n, size=min(n, 7), replace=False)
    err = float(np.abs(_dense(emb.rows(idx)) - Wd[idx]).max())
    assert err <= tol, (
        f"deformer {_label(deformer)}: embedding rows() differ from the basis by {err:.3g}"
    )


def check_identity_at_zero(deformer: Deformer, points: NDArray) -> None:
    """Contract 2: ``D = 0`` leaves every point unmoved (exactly, to rounding)."""
    zero = np.zeros((deformer.n_control, deformer.dim))
    tol = 1e-12 * _scale(points)
    for what, moved in (
        ("deform", deformer.deform(points, zero)),
        ("embed().apply", deformer.embed(points).apply(zero)),
        ("deform(flat)", deformer.deform(points, zero.reshape(-1))),
    ):
        err = float(np.abs(np.asarray(moved) - points).max())
        assert err <= tol, (
            f"deformer {_label(deformer)}: {what} with D = 0 moves a point by {err:.3g}"
        )


def check_jacobian(
    deformer: Deformer, points: NDArray, rng: np.random.Generator | None = None, *, n_dir: int = 3
) -> None:
    """Contract 3: finite differences of ``deform`` equal ``W`` times the direction; adjoint test."""
    rng = rng or np.random.default_rng(1)
    shape = (deformer.n_control, deformer.dim)
    s = _scale(points)
    emb = deformer.embed(points)
    W = _dense(deformer.basis(points))
    D0 = 0.05 * s * rng.normal(size=shape)
    h = 1e-3 * s
    for _ in range(n_dir):
        E = rng.normal(size=shape)
        fd = (deformer.deform(points, D0 + h * E) - deformer.deform(points, D0 - h * E)) / (2 * h)
        exact = W @ E
        err = float(np.abs(fd - exact).max())
        assert err <= 1e-7 * max(1.0, float(np.abs(exact).max())), (
            f"deformer {_label(deformer)}: finite-difference jacobian differs from W by {err:.3g}"
        )
        lin = deformer.deform(points, D0 + E) - deformer.deform(points, D0) - exact
        assert float(np.abs(lin).max()) <= 1e-9 * max(s, float(np.abs(exact).max())), (
            f"deformer {_label(deformer)}: deform() is not linear in D"
        )
    G = rng.normal(size=points.shape)
    E = rng.normal(size=shape)
    lhs = float(np.sum(emb.displacement(E) * G))
    rhs = float(np.sum(E * emb.apply_transpose(G)))
    size = float(np.linalg.norm(W)) * float(np.linalg.norm(E)) * float(np.linalg.norm(G))
    assert abs(lhs - rhs) <= 1e-12 * max(size, 1e-300), (
        f"deformer {_label(deformer)}: apply_transpose is not the adjoint of displacement "
        f"(<WD,G> = {lhs:.12g}, <D,WᵀG> = {rhs:.12g})"
    )


def check_affine_reproduction(
    deformer: Deformer, points: NDArray, rng: np.random.Generator | None = None
) -> None:
    """Contract 4: controls moved by ``x ↦ A x + t`` move every point by the same map."""
    rng = rng or np.random.default_rng(2)
    d = deformer.dim
    A = np.eye(d) + 0.2 * rng.normal(size=(d, d))
    t = 0.1 * _scale(points) * rng.normal(size=d)
    cp = np.asarray(deformer.control_points)
    D = cp @ (A - np.eye(d)).T + t
    expected = points @ A.T + t
    err = float(np.abs(deformer.deform(points, D) - expected).max())
    tol = 1e-9 * max(_scale(points), float(np.abs(cp).max()))
    assert err <= tol, (
        f"deformer {_label(deformer)} promises `reproduces_affine` but misses an affine map "
        f"by {err:.3g}"
    )


def check_rebuilt(
    deformer: Deformer, geometry: Geometry, rng: np.random.Generator | None = None
) -> None:
    """Contract 5: ``rebuilt`` on a moved baseline is a rest deformer of the same dimension."""
    rng = rng or np.random.default_rng(3)
    moved = geometry.with_points(
        geometry.points + 0.01 * _scale(geometry) * rng.normal(size=geometry.points.shape)
    )
    fresh = deformer.rebuilt(moved)
    assert isinstance(fresh, Deformer) and fresh.dim == deformer.dim, (
        f"deformer {_label(deformer)}: rebuilt() must return a Deformer of dimension {deformer.dim}"
    )
    check_identity_at_zero(fresh, moved.points)


def check_options(deformer: Deformer, geometry: Geometry) -> None:
    """Contract 6: ``for_geometry(geometry, **get_options())`` rebuilds the deformer bit for bit.

    ``geometry`` must be the one the deformer was built for.
    """
    options = deformer.get_options()
    again = type(deformer).for_geometry(geometry, **options)
    label = _label(deformer)
    assert type(again) is type(deformer), (
        f"deformer {label}: rebuilt from get_options() as {type(again).__qualname__}"
    )
    assert again.n_control == deformer.n_control and again.dim == deformer.dim, (
        f"deformer {label}: rebuilt from get_options() with {again.n_control} controls in "
        f"{again.dim}D instead of {deformer.n_control} in {deformer.dim}D"
    )
    assert np.array_equal(again.control_points, deformer.control_points), (
        f"deformer {label}: control points rebuilt from get_options() differ by "
        f"{float(np.abs(again.control_points - deformer.control_points).max()):.3g}"
    )
    pts = np.asarray(geometry.points)
    W0, W1 = _dense(deformer.basis(pts)), _dense(again.basis(pts))
    assert np.array_equal(W0, W1), (
        f"deformer {label}: basis rebuilt from get_options() differs by "
        f"{float(np.abs(W0 - W1).max()):.3g}"
    )


def check_deformer(
    deformer: Deformer, geometry: Geometry, rng: np.random.Generator | None = None
) -> None:
    """Run every deformer check (1–6) on ``geometry``; affine only if promised."""
    rng = rng or np.random.default_rng(0)
    pts = np.asarray(geometry.points)
    check_basis(deformer, pts, rng)
    check_identity_at_zero(deformer, pts)
    check_jacobian(deformer, pts, rng)
    if deformer.reproduces_affine:
        check_affine_reproduction(deformer, pts, rng)
    check_rebuilt(deformer, geometry, rng)
    check_options(deformer, geometry)


# =============================================================================== energies
def check_energy_matrix(
    energy: Energy, deformer: Deformer, rng: np.random.Generator | None = None
) -> None:
    """Contract 6: ``K`` square of size ``n_dof``, finite, symmetric, positive semi-definite.

    Raises
    ------
    EnergyNotApplicableError
        Passed through: the energy does not apply to this deformer.
    """
    rng = rng or np.random.default_rng(4)
    K = energy.matrix(deformer)
    N = deformer.n_dof
    label = f"energy {_label(energy)} on deformer {_label(deformer)}"
    assert K.shape == (N, N), f"{label}: K has shape {K.shape}, expected {(N, N)}"
    Kc = sps.csr_array(K)
    assert np.isfinite(Kc.data).all(), f"{label}: K has non-finite entries"
    kmax = float(np.abs(Kc.data).max()) if Kc.nnz else 0.0
    asym = float(np.abs((Kc - Kc.T).data).max()) if (Kc - Kc.T).nnz else 0.0
    assert asym <= 1e-10 * max(kmax, 1e-300), f"{label}: K is not symmetric (|K - Kᵀ| = {asym:.3g})"
    if N <= DENSE_CHECK_LIMIT:
        w = np.linalg.eigvalsh(0.5 * (Kc + Kc.T).toarray())
        wmax = max(float(np.abs(w).max()), 1e-300)
        assert w[0] >= -1e-9 * wmax, (
            f"{label}: K is not positive semi-definite (smallest eigenvalue {w[0]:.3g}, "
            f"largest {wmax:.3g})"
        )
    else:
        X = rng.normal(size=(N, 8))
        q = np.einsum("ij,ij->j", X, Kc @ X)
        assert (q >= -1e-9 * kmax * N).all(), f"{label}: K has a negative Rayleigh quotient"


def check_energy_linear_term(
    energy: Energy, deformer: Deformer, rng: np.random.Generator | None = None
) -> None:
    """Contract 7 for local–global energies (``is_quadratic`` False); nothing for quadratic ones."""
    if energy.is_quadratic:
        assert energy.linear_term(deformer, np.zeros((deformer.n_control, deformer.dim))) is None, (
            f"energy {_label(energy)} is quadratic but returns a linear term"
        )
        return
    rng = rng or np.random.default_rng(5)
    label = f"energy {_label(energy)} on deformer {_label(deformer)}"
    shape = (deformer.n_control, deformer.dim)
    K = sps.csr_array(energy.matrix(deformer))
    b0 = np.asarray(energy.linear_term(deformer, np.zeros(shape)), dtype=np.float64)
    assert b0.shape == (deformer.n_dof,), f"{label}: linear term has shape {b0.shape}"
    kscale = float(np.abs(K.data).max()) * max(1.0, float(np.abs(deformer.control_points).max()))
    assert float(np.abs(b0).max()) <= 1e-10 * kscale, (
        f"{label}: the rest shape is not stationary (|K·0 − b(0)| = {np.abs(b0).max():.3g})"
    )
    if type(energy).value is Energy.value:
        return
    s = max(float(np.ptp(deformer.control_points, axis=0).max()), 1e-300)
    D = 0.02 * s * rng.normal(size=shape)
    b = np.asarray(energy.linear_term(deformer, D), dtype=np.float64)
    assert np.isfinite(b).all(), f"{label}: linear term is not finite"
    grad = 2.0 * (K @ D.reshape(-1) - b)
    h = 1e-6 * s
    for _ in range(3):
        E = rng.normal(size=shape)
        fd = (energy.value(deformer, D + h * E, K) - energy.value(deformer, D - h * E, K)) / (2 * h)
        exact = float(grad @ E.reshape(-1))
        assert abs(fd - exact) <= 1e-5 * max(1.0, abs(exact), float(np.abs(grad).sum())), (
            f"{label}: the gradient of value() is {fd:.8g} along a direction, "
            f"2 (K D − b(D)) gives {exact:.8g}"
        )


def check_energy(
    energy: Energy, deformer: Deformer, rng: np.random.Generator | None = None
) -> None:
    """Run every energy check (7–8); :class:`EnergyNotApplicableError` passes through."""
    check_energy_matrix(energy, deformer, rng)
    check_energy_linear_term(energy, deformer, rng)


# =============================================================================== parameters
def _bound_points(param: ShapeParameter, geometry: Geometry, rng: np.random.Generator) -> NDArray:
    param.bind(geometry)
    P = np.array(geometry.points[param.vertices])
    return P + 0.01 * _scale(geometry) * rng.normal(size=P.shape)


def check_parameter_jacobian(
    param: ShapeParameter, geometry: Geometry, rng: np.random.Generator | None = None
) -> None:
    """Contract 8 (first part): jacobian vs central differences; ``linear`` means exactly affine."""
    rng = rng or np.random.default_rng(6)
    P = _bound_points(param, geometry, rng)
    k, d = P.shape
    val = np.asarray(param.value(P), dtype=np.float64).reshape(-1)
    assert val.shape == (param.size,), (
        f"{param.label}: value has {val.size} entries, size is {param.size}"
    )
    J = _dense(param.jacobian(P))
    assert J.shape == (param.size, k * d), (
        f"{param.label}: jacobian has shape {J.shape}, expected {(param.size, k * d)}"
    )
    h = 1e-6 * _scale(geometry)
    flat = P.reshape(-1)
    fd = np.empty_like(J)
    for c in range(k * d):
        e = np.zeros(k * d)
        e[c] = h
        fd[:, c] = (
            np.asarray(param.value((flat + e).reshape(k, d))).reshape(-1)
            - np.asarray(param.value((flat - e).reshape(k, d))).reshape(-1)
        ) / (2 * h)
    err = float(np.abs(fd - J).max()) if J.size else 0.0
    assert err <= 1e-6 * max(1.0, float(np.abs(J).max())), (
        f"{param.label}: jacobian differs from finite differences by {err:.3g}"
    )
    if param.linear:
        dP = 0.1 * _scale(geometry) * rng.normal(size=P.shape)
        moved = np.asarray(param.value(P + dP)).reshape(-1)
        err = float(np.abs(moved - val - J @ dP.reshape(-1)).max())
        assert err <= 1e-10 * max(1.0, _scale(geometry)), (
            f"{param.label} says it is linear but is not affine (error {err:.3g})"
        )


def check_parameter_hessian(
    param: ShapeParameter, geometry: Geometry, rng: np.random.Generator | None = None
) -> None:
    """Contract 8 (second part): ``hessian(P, w)`` = finite differences of ``wᵀ jacobian``."""
    rng = rng or np.random.default_rng(7)
    P = _bound_points(param, geometry, rng)
    k, d = P.shape
    w = rng.normal(size=param.size)
    H = _dense(param.hessian(P, w))
    assert H.shape == (k * d, k * d), f"{param.label}: hessian has shape {H.shape}"
    if param.linear:
        assert float(np.abs(H).max(initial=0.0)) == 0.0, (
            f"{param.label} is linear but has curvature"
        )
        return
    h = 1e-5 * _scale(geometry)
    flat = P.reshape(-1)
    fd = np.empty_like(H)
    for c in range(k * d):
        e = np.zeros(k * d)
        e[c] = h
        fd[:, c] = (
            w
            @ (
                _dense(param.jacobian((flat + e).reshape(k, d)))
                - _dense(param.jacobian((flat - e).reshape(k, d)))
            )
            / (2 * h)
        )
    err = float(np.abs(fd - H).max())
    assert err <= 1e-4 * max(1.0, float(np.abs(H).max())), (
        f"{param.label}: hessian differs from finite differences of the jacobian by {err:.3g}"
    )


def check_constraint_solve(
    param: ShapeParameter,
    geometry: Geometry,
    deformer: Deformer,
    *,
    energy: Energy | str = "least-squares",
    rng: np.random.Generator | None = None,
    registry: Any = None,
) -> None:
    """Contract 9: a target some deformation reaches is met through :class:`ShapeModel`.

    The target is the parameter's value after a random small deformation ``D`` of ``deformer``,
    so it is feasible by construction.
    """
    from .core.model import ShapeModel

    rng = rng or np.random.default_rng(8)
    # the random target may ask a backend with local controls (one per vertex) for a fold:
    # this check is about meeting targets, so folds are reported, not refused
    model = ShapeModel(geometry, deformer, energy, registry=registry, flips="report")
    handle = model.add(param)
    D = 0.01 * _scale(geometry) * rng.normal(size=(deformer.n_control, deformer.dim))
    target = model.values(model.embedding.apply(D))[handle.name]
    result = model.solve({handle: target})
    res = float(np.abs(result.residuals[handle.name]).max())
    assert res <= 1e-8 * _scale(geometry), (
        f"{param.label} on deformer {_label(deformer)}: residual {res:.3g} after the solve"
    )


def check_parameter(
    param_factory: Callable[[], ShapeParameter],
    geometry: Geometry,
    deformer: Deformer | None = None,
) -> None:
    """Run checks 9 (and 10 if a deformer is given) on fresh instances from ``param_factory``."""
    check_parameter_jacobian(param_factory(), geometry)
    check_parameter_hessian(param_factory(), geometry)
    if deformer is not None:
        check_constraint_solve(param_factory(), geometry, deformer)


def declares_examples(cls: type[ShapeParameter]) -> bool:
    """Whether a shape-parameter class overrides ``contract_examples``."""
    return cls.contract_examples.__func__ is not ShapeParameter.contract_examples.__func__


def parameter_examples(cls: type[ShapeParameter], geometry: Geometry) -> list[ShapeParameter]:
    """Instances of shape-parameter class ``cls`` for the kit's ``geometry``:
    ``cls.contract_examples(geometry)`` (``[]`` for a class that declares none)."""
    return list(cls.contract_examples(geometry))


# =============================================================================== pytest layer
@dataclasses.dataclass(frozen=True)
class ContractCase:
    """One parametrized contract case (names are resolved in the registry when run)."""

    dim: int
    deformer: str | None = None
    energy: str | None = None
    constraint: str | None = None
    options: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def id(self) -> str:
        return "-".join(
            x for x in (self.constraint, self.energy, self.deformer, f"{self.dim}d") if x
        )

    def geometry(self) -> Geometry:
        return contract_geometry(self.dim)

    def build_deformer(self, geometry: Geometry, registry: Any = None) -> Deformer:
        reg = _registry(registry)
        return reg.deformer(self.deformer).for_geometry(geometry, **dict(self.options))


def _registry(registry: Any) -> Any:
    if registry is not None:
        return registry
    from .registry import get_registry

    return get_registry()


def _names(kind: str, names: Iterable[str] | None, registry: Any) -> list[str]:
    available = _registry(registry).available(kind)
    if names is None:
        return available
    return list(names)


def deformer_cases(
    deformers: Iterable[str] | None = None,
    dims: Sequence[int] = (2, 3),
    options: Mapping[str, Mapping[str, Any]] | None = None,
    registry: Any = None,
) -> list[ContractCase]:
    """One :class:`ContractCase` per (available deformer, supported dimension)."""
    reg = _registry(registry)
    out = []
    for name in _names("deformer", deformers, reg):
        supported = promises(reg.deformer(name))["supported_dims"]
        out += [
            ContractCase(dim, deformer=name, options=dict((options or {}).get(name, {})))
            for dim in dims
            if dim in supported
        ]
    return out


def energy_cases(
    deformers: Iterable[str] | None = None,
    energies: Iterable[str] | None = None,
    dims: Sequence[int] = (2, 3),
    options: Mapping[str, Mapping[str, Any]] | None = None,
    registry: Any = None,
) -> list[ContractCase]:
    """One :class:`ContractCase` per (energy, deformer case)."""
    reg = _registry(registry)
    return [
        dataclasses.replace(c, energy=e)
        for e in _names("energy", energies, reg)
        for c in deformer_cases(deformers, dims, options, reg)
    ]


def constraint_cases(
    constraints: Iterable[str] | None = None,
    deformers: Iterable[str] | None = None,
    dims: Sequence[int] = (2, 3),
    options: Mapping[str, Mapping[str, Any]] | None = None,
    registry: Any = None,
) -> list[ContractCase]:
    """One :class:`ContractCase` per (shape-parameter kind, deformer case)."""
    reg = _registry(registry)
    return [
        dataclasses.replace(c, constraint=k)
        for k in _names("parameter", constraints, reg)
        for c in deformer_cases(deformers, dims, options, reg)
    ]


def _parametrize(metafunc: Any, cases: list[ContractCase]) -> None:
    metafunc.parametrize("case", cases, ids=[c.id for c in cases])


class _Contract:
    """Shared selection attributes of the suites (override them in a subclass)."""

    #: deformer names to test; ``None``: every available one
    deformers: ClassVar[Sequence[str] | None] = None
    #: dimensions of the kit geometries to use
    dims: ClassVar[Sequence[int]] = (2, 3)
    #: per deformer name, keyword options for ``for_geometry``
    options: ClassVar[Mapping[str, Mapping[str, Any]]] = {}
    #: registry to take names from; ``None``: the process-wide one
    registry: ClassVar[Any] = None


class DeformerContract(_Contract):
    """Checks 1–6 for every selected deformer on the kit geometries (subclass as ``Test...``)."""

    def pytest_generate_tests(self, metafunc: Any) -> None:
        if "case" in metafunc.fixturenames:
            _parametrize(
                metafunc, deformer_cases(self.deformers, self.dims, self.options, self.registry)
            )

    def _build(self, case: ContractCase) -> tuple[Geometry, Deformer]:
        geometry = case.geometry()
        return geometry, case.build_deformer(geometry, self.registry)

    def test_basis(self, case: ContractCase) -> None:
        geometry, deformer = self._build(case)
        check_basis(deformer, np.asarray(geometry.points))

    def test_identity_at_zero(self, case: ContractCase) -> None:
        geometry, deformer = self._build(case)
        check_identity_at_zero(deformer, np.asarray(geometry.points))

    def test_jacobian(self, case: ContractCase) -> None:
        geometry, deformer = self._build(case)
        check_jacobian(deformer, np.asarray(geometry.points))

    def test_affine_reproduction(self, case: ContractCase) -> None:
        import pytest

        geometry, deformer = self._build(case)
        if not deformer.reproduces_affine:
            pytest.skip(f"deformer {case.deformer!r} does not promise `reproduces_affine`")
        check_affine_reproduction(deformer, np.asarray(geometry.points))

    def test_rebuilt(self, case: ContractCase) -> None:
        geometry, deformer = self._build(case)
        check_rebuilt(deformer, geometry)

    def test_options_rebuild_it(self, case: ContractCase) -> None:
        geometry, deformer = self._build(case)
        check_options(deformer, geometry)


class EnergyContract(_Contract):
    """Checks 7–8 for every (selected energy, deformer) pair where the energy applies."""

    #: energy names to test; ``None``: every available one
    energies: ClassVar[Sequence[str] | None] = None

    def pytest_generate_tests(self, metafunc: Any) -> None:
        if "case" in metafunc.fixturenames:
            _parametrize(
                metafunc,
                energy_cases(self.deformers, self.energies, self.dims, self.options, self.registry),
            )

    def _run(self, case: ContractCase, check: Callable[[Energy, Deformer], None]) -> None:
        import pytest

        geometry = case.geometry()
        deformer = case.build_deformer(geometry, self.registry)
        energy = _registry(self.registry).energy(case.energy)()
        try:
            check(energy, deformer)
        except EnergyNotApplicableError as exc:
            pytest.skip(f"not applicable: {exc}")

    def test_matrix_symmetric_psd(self, case: ContractCase) -> None:
        self._run(case, check_energy_matrix)

    def test_linear_term(self, case: ContractCase) -> None:
        self._run(case, check_energy_linear_term)


class ParameterContract(_Contract):
    """Check 9 for every selected shape-parameter kind, and 10 on every selected deformer.

    The derivative checks (9) are parametrized over (kind, dimension) only; the solve (10) over
    (kind, deformer, dimension).
    """

    #: shape-parameter kinds to test; ``None``: every available one
    constraints: ClassVar[Sequence[str] | None] = None

    def pytest_generate_tests(self, metafunc: Any) -> None:
        if "case" in metafunc.fixturenames:
            cases = constraint_cases(
                self.constraints, self.deformers, self.dims, self.options, self.registry
            )
            if metafunc.function.__name__ != "test_solve":
                seen: dict[str, ContractCase] = {}
                for c in cases:
                    seen.setdefault(
                        f"{c.constraint}-{c.dim}", ContractCase(c.dim, constraint=c.constraint)
                    )
                cases = list(seen.values())
            _parametrize(metafunc, cases)

    def _examples(self, case: ContractCase) -> tuple[Geometry, Callable[[], list[ShapeParameter]]]:
        import pytest

        geometry = case.geometry()
        cls = _registry(self.registry).parameter(case.constraint)
        if not parameter_examples(cls, geometry):
            if declares_examples(cls):
                pytest.skip(f"{cls.__qualname__} does not apply to the kit's {case.dim}D geometry")
            pytest.skip(f"{cls.__qualname__} has no `contract_examples(geometry)` for the kit")
        return geometry, lambda: parameter_examples(cls, geometry)

    def test_jacobian(self, case: ContractCase) -> None:
        geometry, make = self._examples(case)
        for param in make():
            check_parameter_jacobian(param, geometry)

    def test_hessian(self, case: ContractCase) -> None:
        geometry, make = self._examples(case)
        for param in make():
            check_parameter_hessian(param, geometry)

    def test_solve(self, case: ContractCase) -> None:
        geometry, make = self._examples(case)
        deformer = case.build_deformer(geometry, self.registry)
        for param in make():
            check_constraint_solve(param, geometry, deformer, registry=self.registry)


#: old public names kept for one release: name -> (new name, where it is now)
_DEPRECATED = {
    "Case": ("ContractCase", "shapeparam.testing.ContractCase"),
    "ConstraintContract": ("ParameterContract", "shapeparam.testing.ParameterContract"),
}


def __getattr__(name: str):  # PEP 562: deprecated aliases warn on use
    if name in _DEPRECATED:
        import warnings

        new, where = _DEPRECATED[name]
        warnings.warn(
            f"{__name__}.{name} is deprecated and will be removed in the next release; use {where}",
            DeprecationWarning,
            stacklevel=2,
        )
        return globals()[new]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

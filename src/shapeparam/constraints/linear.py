r"""Linear shape parameters: pilot points, relative positions, fixed regions, general linear.

All of them are linear in the vertex coordinates, so with a linear deformer the constraint system
is linear and is solved in one step (paper §3.A).

* :class:`PilotPoint` — ``f = v_i`` (any subset of x/y/z): the absolute position of a vertex.
* :class:`RelativePosition` — ``f = v_i − v_j`` (paper Eq. 1): a thickness vector.
* :class:`FixedRegion` — many pilot points at once: ``f = (v_a, v_b, ...)``.
* :class:`LinearConstraint` — ``f = M vec(P)`` for any ``(m, k d)`` matrix ``M``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..core.parameter import AXES, ShapeParameter, parse_components
from ..errors import InputError
from ..geometry import Geometry

__all__ = ["FixedRegion", "LinearConstraint", "PilotPoint", "RelativePosition"]


class _ComponentParameter(ShapeParameter):
    """A parameter that selects coordinate components of its vertices."""

    linear: ClassVar[bool] = True

    def __init__(
        self,
        vertices: ArrayLike,
        components: str | ArrayLike | None = None,
        *,
        name: str | None = None,
    ) -> None:
        super().__init__(vertices, name=name)
        self._components_spec = components
        self.components: NDArray | None = None

    def _bind(self, geometry: Geometry) -> None:
        self.components = parse_components(self._components_spec, geometry.dim, what=self.label)

    def _require_bound(self) -> NDArray:
        if self.components is None:
            raise InputError(f"{self.label} is not bound to a geometry yet (add it to a model)")
        return self.components

    def describe(self) -> dict[str, Any]:
        out = super().describe()
        comps = self._components_spec
        if self.components is not None:
            comps = "".join(AXES[c] for c in self.components)
        out["components"] = comps
        return out


class PilotPoint(_ComponentParameter):
    """The position of one surface vertex, or some of its coordinates.

    Parameters
    ----------
    vertex : int
        Vertex index.
    components : str or sequence of int, optional
        Which coordinates are parameters (``"y"``, ``"xz"``, ``[0, 1]``); default all.
    name : str, optional
        Label used in results and errors.

    Examples
    --------
    >>> import numpy as np
    >>> from shapeparam.geometry import Geometry
    >>> p = PilotPoint(1, components="y")
    >>> p.bind(Geometry(np.eye(2)))
    >>> p.value(np.array([[0.5, 2.0]]))
    array([2.])
    """

    kind: ClassVar[str] = "pilot-point"

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[PilotPoint]:
        """Instances for the plugin test kit (:mod:`shapeparam.testing`)."""
        n = geometry.n_points
        b, c = n // 3, (2 * n) // 3
        return [cls(b), cls(c, components="y")]

    def __init__(
        self, vertex: int, components: str | ArrayLike | None = None, *, name: str | None = None
    ) -> None:
        idx = np.asarray(vertex)
        if idx.size != 1:
            raise InputError(f"pilot-point: `vertex` must be one index, got {vertex!r}")
        super().__init__(idx.reshape(1), components, name=name)

    @property
    def vertex(self) -> int:
        """The vertex index."""
        return int(self.vertices[0])

    @property
    def size(self) -> int:
        return int(self._require_bound().size)

    def labels(self) -> list[str]:
        return [AXES[c] for c in self._require_bound()]

    def value(self, P: NDArray) -> NDArray:
        return np.asarray(P[0, self._require_bound()], dtype=np.float64)

    def jacobian(self, P: NDArray) -> sps.csr_array:
        comps = self._require_bound()
        d = P.shape[1]
        n = comps.size
        return sps.csr_array((np.ones(n), (np.arange(n), comps)), shape=(n, d))


class RelativePosition(_ComponentParameter):
    """The vector ``v_i − v_j`` between two vertices (paper Eq. 1), or some components of it.

    Parameters
    ----------
    vertex_i, vertex_j : int
        The two vertices, e.g. upper and lower surface at one chord station.
    components : str or sequence of int, optional
        Which components of the difference are parameters; default all.
    name : str, optional
    """

    kind: ClassVar[str] = "relative-position"

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[RelativePosition]:
        """Instances for the plugin test kit (:mod:`shapeparam.testing`)."""
        n = geometry.n_points
        a, b, c = 0, n // 3, (2 * n) // 3
        return [cls(b, c), cls(a, b, components="x")]

    def __init__(
        self,
        vertex_i: int,
        vertex_j: int,
        components: str | ArrayLike | None = None,
        *,
        name: str | None = None,
    ) -> None:
        if int(vertex_i) == int(vertex_j):
            raise InputError(f"relative-position: the two vertices are the same ({vertex_i})")
        super().__init__(np.array([vertex_i, vertex_j]), components, name=name)

    @property
    def size(self) -> int:
        return int(self._require_bound().size)

    def labels(self) -> list[str]:
        return [f"d{AXES[c]}" for c in self._require_bound()]

    def value(self, P: NDArray) -> NDArray:
        comps = self._require_bound()
        return np.asarray(P[0, comps] - P[1, comps], dtype=np.float64)

    def jacobian(self, P: NDArray) -> sps.csr_array:
        comps = self._require_bound()
        d = P.shape[1]
        n = comps.size
        rows = np.concatenate([np.arange(n), np.arange(n)])
        cols = np.concatenate([comps, d + comps])
        vals = np.concatenate([np.ones(n), -np.ones(n)])
        return sps.csr_array((vals, (rows, cols)), shape=(n, 2 * d))


class FixedRegion(_ComponentParameter):
    """The positions of many vertices at once (pin a region where it is).

    Parameters
    ----------
    vertices : (k,) array_like of int
        Distinct vertex indices.
    components : str or sequence of int, optional
        Which coordinates of every vertex are parameters; default all.
    name : str, optional
    """

    kind: ClassVar[str] = "fixed-region"

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[FixedRegion]:
        """Instances for the plugin test kit (:mod:`shapeparam.testing`)."""
        n = geometry.n_points
        a, b, c = 0, n // 3, (2 * n) // 3
        return [cls([a, b, c])]

    def __init__(
        self,
        vertices: ArrayLike,
        components: str | ArrayLike | None = None,
        *,
        name: str | None = None,
    ) -> None:
        super().__init__(vertices, components, name=name)
        if np.unique(self.vertices).size != self.vertices.size:
            raise InputError(f"{self.label}: repeated vertex in `vertices`")

    @property
    def size(self) -> int:
        return int(self._require_bound().size * self.vertices.size)

    def labels(self) -> list[str]:
        comps = self._require_bound()
        return [f"{v}.{AXES[c]}" for v in self.vertices for c in comps]

    def value(self, P: NDArray) -> NDArray:
        return np.asarray(P[:, self._require_bound()], dtype=np.float64).reshape(-1)

    def jacobian(self, P: NDArray) -> sps.csr_array:
        comps = self._require_bound()
        k, d = P.shape
        nc = comps.size
        cols = (np.arange(k)[:, None] * d + comps[None, :]).reshape(-1)
        return sps.csr_array((np.ones(k * nc), (np.arange(k * nc), cols)), shape=(k * nc, k * d))


class LinearConstraint(ShapeParameter):
    """A general linear function ``f = M vec(P)`` of a few vertices' coordinates.

    Parameters
    ----------
    vertices : (k,) array_like of int
        The vertices read.
    matrix : (m, k d) array_like or sparse
        Coefficients; column ``v * d + j`` multiplies coordinate ``j`` of ``vertices[v]``.
    name : str, optional
    """

    kind: ClassVar[str] = "linear"

    @classmethod
    def contract_examples(cls, geometry: Geometry) -> list[LinearConstraint]:
        """Instances for the plugin test kit (:mod:`shapeparam.testing`)."""
        n = geometry.n_points
        b, c = n // 3, (2 * n) // 3
        M = np.random.default_rng(9).normal(size=(2, 2 * geometry.dim))
        return [cls([b, c], M)]

    linear: ClassVar[bool] = True

    def __init__(self, vertices: ArrayLike, matrix: Any, *, name: str | None = None) -> None:
        super().__init__(vertices, name=name)
        M = (
            sps.csr_array(matrix)
            if sps.issparse(matrix)
            else sps.csr_array(np.atleast_2d(np.asarray(matrix, dtype=np.float64)))
        )
        if not np.isfinite(M.data).all():
            raise InputError(f"{self.label}: `matrix` has a non-finite entry")
        self.matrix = M

    def _bind(self, geometry: Geometry) -> None:
        expected = self.vertices.size * geometry.dim
        if self.matrix.shape[1] != expected:
            raise InputError(
                f"{self.label}: `matrix` needs {expected} columns ({self.vertices.size} vertices x "
                f"{geometry.dim} coordinates), got {self.matrix.shape[1]}"
            )

    @property
    def size(self) -> int:
        return int(self.matrix.shape[0])

    def value(self, P: NDArray) -> NDArray:
        return np.asarray(self.matrix @ P.reshape(-1), dtype=np.float64)

    def jacobian(self, P: NDArray) -> sps.csr_array:
        return self.matrix

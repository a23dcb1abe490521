"""Deformers describe themselves: ``get_options`` rebuilds them, and case files use only that.

For the lattice (around a geometry, an explicit box, rotated, Blender convention), the RBF
backend (grid, surface and explicit centres) and the surface backend: the deformer written to a
case file and read back has the same controls and the same basis, bit for bit, and solves to
the same surface bit for bit.  The capabilities the contract kit reads are declared attributes
of the interfaces, the same for built-ins and plugins.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import shapeparam as sp
from shapeparam.case import load_case, save_case
from shapeparam.core.deformer import Deformer
from shapeparam.core.parameter import ShapeParameter
from shapeparam.errors import FileFormatError, InputError
from shapeparam.geometry import Geometry
from shapeparam.lattice.lattice import Lattice
from shapeparam.testing import check_options, declares_examples, promises


def foil() -> Geometry:
    return sp.airfoil.naca4("2412", n=41)


def body() -> Geometry:
    m = trimesh.creation.icosphere(subdivisions=1)
    return Geometry(m.vertices * np.array([1.0, 0.6, 0.4]), faces=m.faces, name="body")


def _rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


LATTICES = {
    "around": lambda g: Lattice.around(g, shape=(7, 4), padding=0.15),
    "around-rotated": lambda g: Lattice.around(g, (6, 5), [0.1, 0.3], rotation=_rotation(0.3)),
    "box": lambda g: Lattice([-0.1, -0.2], [1.3, 0.45], (6, 4)),
    "box-blender": lambda g: Lattice([-0.1, -0.2], [1.3, 0.45], (5, 5), convention="blender"),
    "box-rotated-ignore": lambda g: Lattice(
        [0.0, -0.3], [1.2, 0.7], (5, 4), rotation=_rotation(0.1), outside="ignore"
    ),
}


def _needs(name: str) -> None:
    if name not in sp.get_registry().available("deformer"):
        pytest.skip(f"the {name!r} deformer plugin is not installed")


def plugin_deformers() -> dict:
    out = {}

    def rbf(**kw):
        def make(g):
            _needs("rbf")
            return sp.get_registry().deformer("rbf").for_geometry(g, **kw)

        return make

    out["rbf-grid"] = rbf(grid_shape=4, kernel="thin-plate")
    out["rbf-surface"] = rbf(centres="surface", n_centres=12, kernel="wendland-c2")

    def rbf_direct(g):
        _needs("rbf")
        cls = sp.get_registry().deformer("rbf")
        rng = np.random.default_rng(1)
        return cls(
            g.points[rng.choice(g.n_points, 9, replace=False)], "multiquadric", length_scale=0.37
        )

    out["rbf-centres"] = rbf_direct

    def surface(g):
        _needs("surface")
        return sp.get_registry().deformer("surface").for_geometry(g, max_distance=1e-5)

    out["surface"] = surface
    return out


ALL = {**LATTICES, **plugin_deformers()}


def _same_deformer(a: Deformer, b: Deformer, points: np.ndarray) -> None:
    assert type(a) is type(b) and a.describe() == b.describe()
    assert np.array_equal(a.control_points, b.control_points)
    Wa, Wb = a.basis(points), b.basis(points)
    assert (abs(Wa - Wb) > 0).nnz == 0  # bit for bit


@pytest.mark.parametrize("kind", list(ALL))
def test_get_options_rebuild_the_deformer(kind):
    g = foil()
    d = ALL[kind](g)
    check_options(d, g)  # the contract kit's check, here on every form
    options = d.get_options()
    assert isinstance(options, dict) and options is not d.get_options()  # a fresh copy
    _same_deformer(d, type(d).for_geometry(g, **options), np.asarray(g.points))


@pytest.mark.parametrize("kind", list(ALL))
def test_a_case_file_round_trips_every_backend_bit_for_bit(tmp_path, kind):
    g = foil()
    d = ALL[kind](g)
    model = sp.ShapeModel(g, d, energy="least-squares")
    model.add(sp.PilotPoint(g.nearest((0.4, 0.07)), components="y"), name="top", target=0.09)
    model.add(sp.PilotPoint(g.nearest((0.0, 0.0))), name="le")
    path = save_case(model, tmp_path / f"{kind}.toml")
    text = path.read_text()
    assert f'name = "{d.name}"' in text
    again = load_case(path).model
    _same_deformer(model.deformer, again.deformer, np.asarray(g.points))
    assert model.deformer.get_options().keys() == again.deformer.get_options().keys()
    assert np.array_equal(model.solve().points, again.solve().points)


def test_a_3d_lattice_and_a_surface_deformer_round_trip(tmp_path):
    g = body()
    made = [Lattice.around(g, (4, 3, 3)), Lattice([-1.2, -0.8, -0.6], [2.4, 1.6, 1.2], 4)]
    if "surface" in sp.get_registry().available("deformer"):
        made.append(sp.get_registry().deformer("surface").for_geometry(g))
    for i, d in enumerate(made):
        model = sp.ShapeModel(g, d)
        model.add(sp.PilotPoint(g.nearest((1, 0, 0))), name="nose", target=[1.1, 0.0, 0.0])
        again = load_case(save_case(model, tmp_path / f"body{i}.toml")).model
        _same_deformer(model.deformer, again.deformer, np.asarray(g.points))
        assert np.array_equal(model.solve().points, again.solve().points)


def test_recipes_rebuild_around_a_new_baseline():
    g = foil()
    lat = Lattice.for_geometry(g, shape="7x4", padding=0.2)
    assert lat.recipe == {"shape": [7, 4], "padding": 0.2}
    bigger = g.with_points(2.0 * g.points)
    fresh = lat.rebuilt(bigger)
    np.testing.assert_allclose(fresh.lengths, 2.0 * lat.lengths)
    box = Lattice([-0.1, -0.2], [1.3, 0.45], (6, 4))
    assert box.recipe is None and box.rebuilt(bigger) is box  # an explicit box stays put
    assert box.get_options()["box"]["lengths"].tolist() == [1.3, 0.45]


def test_lattice_options_are_checked_and_named():
    g = foil()
    cases = [
        ({"shape": "7y4"}, "`shape` '7y4' is not a shape"),
        ({"shape": [7, 4, 4]}, "`shape` must have 2 entries"),
        ({"box": {"origin": [0, 0]}}, "`box` must be a table of `origin` and `lengths`"),
        ({"box": {"origin": [0, 0], "lengths": [1, 1]}, "padding": 0.1}, "either `padding`"),
        ({"block": 0}, "`block` only applies with `file`"),
        ({"file": "ffd.xyz", "shape": 4}, "`shape` comes from the Plot3D `file`"),
        ({"paddin": 0.1}, "unknown lattice option `paddin`"),
    ]
    for options, message in cases:
        with pytest.raises(InputError, match=message):
            Lattice.for_geometry(g, **options)


def test_case_files_check_keys_and_choices_the_backend_declares(tmp_path):
    from shapeparam.io import write_airfoil

    write_airfoil(tmp_path / "foil.dat", foil())
    head = 'geometry = "foil.dat"\n[deformer]\nname = "lattice"\n'
    for body_text, words in [
        ("shap = [6, 4]\n", ["`shap`", "did you mean 'shape'"]),
        ('outside = "ignor"\n', ["`outside`", "did you mean 'ignore'"]),
        ("box = { origin = [0.0, 0.0] }\n", ["`box`", "`lengths`"]),
        ('file = "missing.xyz"\n', ["`file`", "missing.xyz"]),
    ]:
        (tmp_path / "c.toml").write_text(head + body_text)
        with pytest.raises(FileFormatError) as info:
            load_case(tmp_path / "c.toml")
        for w in words:
            assert w in str(info.value)


class _Bare(Deformer):
    """A backend that does not describe itself: its constructor argument has no attribute."""

    name = "bare"

    def __init__(self, centres):
        self._c = np.asarray(centres, dtype=float)

    dim = property(lambda self: self._c.shape[1])
    n_control = property(lambda self: self._c.shape[0])
    control_points = property(lambda self: self._c)

    def basis(self, points):
        import scipy.sparse as sps

        return sps.csr_array(np.ones((len(points), self.n_control)) / self.n_control)


def test_a_deformer_that_cannot_describe_itself_says_why(tmp_path):
    with pytest.raises(InputError, match="takes `centres` but it has no attribute"):
        _Bare([[0.0, 0.0], [1.0, 0.0]]).get_options()


def test_capabilities_are_declared_on_the_interfaces():
    reg = sp.get_registry()
    assert Deformer.reproduces_affine is False and Deformer.supported_dims == (2, 3)
    for name in reg.available("deformer"):
        cls = reg.deformer(name)
        assert issubclass(cls, Deformer)
        assert set(promises(cls)["supported_dims"]) <= {2, 3}
    assert Lattice.around(foil(), (5, 4)).reproduces_affine  # clamped, every point inside
    assert not Lattice([0, 0], [1, 1], 5, convention="blender").reproduces_affine
    for kind in reg.available("parameter"):
        cls = reg.parameter(kind)
        assert issubclass(cls, ShapeParameter)
        assert declares_examples(cls), f"{kind}: no contract_examples"
    assert ShapeParameter.contract_examples(foil()) == []

"""Parameterization files: every mistake names the file, the line and the key, and suggests.

The expected line of each error is found in the test's own text (the line holding a marker), not
copied from the implementation's output; a hypothesis test misspells random keys in random
places and checks the reported line is where the misspelled key is written.
"""

from __future__ import annotations

import re
import tomllib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from shapeparam.airfoil import naca4
from shapeparam.case import load_case
from shapeparam.case._emit import _key, dumps
from shapeparam.case._locate import KeyLines
from shapeparam.errors import FileFormatError
from shapeparam.io import write_airfoil

GOOD = """\
geometry = "foil.dat"
energy = "elastic"

[deformer]
name = "lattice"
shape = [8, 4]

[[parameter]]
name = "le"
kind = "pilot-point"
at = [0.0, 0.0]

[[parameter]]
name = "top"
kind = "pilot-point"
station = 0.4
side = "upper"
components = "y"
role = "design-variable"
bounds = [0.0, 0.1]

[[parameter]]
name = "t30"
kind = "thickness"
station = 0.3
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("cases")
    write_airfoil(d / "foil.dat", naca4("0012", n=61))
    return d


def _write(folder, text, name="case.toml"):
    path = folder / name
    path.write_text(text)
    return path


def _line_of(text: str, marker: str) -> int:
    hits = [i for i, line in enumerate(text.splitlines(), 1) if marker in line]
    assert len(hits) == 1, f"marker {marker!r} must occur once"
    return hits[0]


def _error(folder, text) -> FileFormatError:
    path = _write(folder, text)
    with pytest.raises(FileFormatError) as info:
        load_case(path)
    err = info.value
    assert str(err).startswith(f"{path}:") or str(err).startswith(str(path))
    return err


def test_the_good_file_loads(folder):
    case = load_case(_write(folder, GOOD))
    assert case.model.names == ["le", "top", "t30"]


@pytest.mark.parametrize(
    ("old", "new", "marker", "key", "suggestion"),
    [
        (
            'geometry = "foil.dat"',
            'geometry = "foil.dat"\ngeometery = 1',
            "geometery",
            "geometery",
            "geometry",
        ),
        ("station = 0.3", "statoin = 0.3", "statoin", "statoin", "station"),
        ('kind = "thickness"', 'kind = "thicknes"', "thicknes", "kind", "thickness"),
        ('energy = "elastic"', 'energy = "elastik"', "elastik", "name", "elastic"),
        (
            "shape = [8, 4]",
            'shape = [8, 4]\nconvention = "clamp"',
            "clamp",
            "convention",
            "clamped",
        ),
        ('side = "upper"', 'side = "uper"', "uper", "side", "upper"),
        (
            'role = "design-variable"',
            'role = "design"',
            'role = "design"',
            "role",
            "design-variable",
        ),
        ("bounds = [0.0, 0.1]", "bounds = { z = [0.0, 0.1] }", "bounds = {", "z", "y"),
        ('name = "lattice"', 'name = "latice"', "latice", "name", "lattice"),
    ],
)
def test_unknown_names_give_file_line_key_and_suggestion(folder, old, new, marker, key, suggestion):
    text = GOOD.replace(old, new, 1)
    assert text != GOOD
    err = _error(folder, text)
    assert err.line == _line_of(text, marker)
    assert f"`{key}`" in str(err)
    assert f"did you mean {suggestion!r}" in str(err)


def test_suggestions_list_every_name_only_when_there_are_few():
    from shapeparam.case._fields import suggest

    few = ["upper", "lower"]
    assert suggest("uper", few) == "; did you mean 'upper'? (valid: lower, upper)"
    many = [f"name{i:02d}" for i in range(40)]
    assert suggest("name37", many).startswith("; did you mean 'name37'")
    assert "valid" not in suggest("name37", many)
    assert (
        suggest("zzz", many) == " (40 valid names, e.g. name00, name01, name02, name03, "
        "name04, name05, ...)"
    )


def test_an_energy_option_is_checked_against_its_constructor(folder):
    text = GOOD.replace('energy = "elastic"\n', "") + '\n[energy]\nname = "elastic"\npoison = 0.3\n'
    err = _error(folder, text)
    assert err.line == _line_of(text, "poison")
    assert "did you mean 'poisson_ratio'" in str(err)


@pytest.mark.parametrize(
    ("old", "new", "marker", "words"),
    [
        ("shape = [8, 4]", "shape = [8, 4, 4]", "shape", ["`shape`", "2 integers"]),
        ("shape = [8, 4]", "shape = [8, 1]", "shape", ["at least 2"]),
        ("station = 0.3", "station = 1.3", "station = 1.3", ["`station`", "at most 1"]),
        ("bounds = [0.0, 0.1]", "bounds = [0.0, 0.04]", "bounds", ["outside its bounds", "top.y"]),
        ("bounds = [0.0, 0.1]", "bounds = [0.2, 0.1]", "bounds", ["not an interval"]),
        ('role = "design-variable"\n', "", "bounds", ["only design variables have bounds"]),
        (
            "at = [0.0, 0.0]",
            "vertex = 999",
            "vertex = 999",
            ["`vertex`", "vertex 999", "out of range"],
        ),
        ("at = [0.0, 0.0]", "at = [0.0, 0.0]\nvertex = 3", "at = [0.0, 0.0]", ["one way"]),
        (
            'geometry = "foil.dat"',
            'geometry = "missing.dat"',
            "missing.dat",
            ["`geometry`", "missing.dat"],
        ),
        ("at = [0.0, 0.0]", "at = [0.0]", "at = [0.0]", ["`at`", "2 numbers"]),
        ('components = "y"', 'components = "w"', 'components = "w"', ["`components`", "'w'"]),
        (
            'components = "y"',
            'components = "y"\ntarget = [0.1, 0.2]',
            "target = [0.1",
            ["`target`", "needs 1 values"],
        ),
        (
            "at = [0.0, 0.0]",
            "at = [0.0, 0.0]\ntarget = [0.1, 0.2, 0.3]",
            "target = [0.1",
            ["`target`", "2 values"],
        ),
    ],
)
def test_bad_values_are_located(folder, old, new, marker, words):
    text = GOOD.replace(old, new, 1)
    assert text != GOOD
    err = _error(folder, text)
    for word in words:
        assert word in str(err), str(err)
    if marker is not None:
        assert err.line == _line_of(text, marker)


def test_a_single_parameter_table_asks_for_double_brackets(folder):
    text = GOOD.split("[[parameter]]")[0] + '[parameter]\nname = "le"\nkind = "pilot-point"\n'
    err = _error(folder, text)
    assert err.line == _line_of(text, "[parameter]")
    assert "[[parameter]]" in str(err)


def test_a_duplicate_name_points_at_the_second_definition(folder):
    text = GOOD.replace('name = "t30"', 'name = "top"')
    err = _error(folder, text)
    lines = [i for i, line in enumerate(text.splitlines(), 1) if line == 'name = "top"']
    assert err.line == lines[1]
    assert "already defined" in str(err)


def test_toml_syntax_errors_keep_the_line_tomllib_reports(folder):
    text = GOOD.replace("station = 0.3", "station = = 0.3")
    err = _error(folder, text)
    assert err.line == _line_of(text, "= = 0.3")
    assert "not valid TOML" in str(err)


def test_a_multiline_value_does_not_confuse_the_lines(folder):
    text = GOOD.replace("at = [0.0, 0.0]", "at = [\n  0.0,  # x\n  0.0,\n]\nstation = 0.2")
    err = _error(folder, text)
    assert err.line == _line_of(text, "station = 0.2")


# ---------------------------------------------------------------------------------- property tests
_KEYS = {
    0: ["name", "kind", "at"],
    1: ["name", "kind", "station", "side", "components", "role", "bounds"],
    2: ["name", "kind", "station"],
}


@given(
    entry=st.integers(0, 2),
    pick=st.integers(0, 10),
    typo=st.sampled_from(["x", "q", "zz"]),
)
def test_a_misspelled_key_is_reported_where_it_is_written(folder, entry, pick, typo):
    keys = [k for k in _KEYS[entry] if k not in ("name", "kind")]
    key = keys[pick % len(keys)]
    chunks = GOOD.split("[[parameter]]")
    body = chunks[entry + 1]
    bad_key = key + typo
    body = re.sub(rf"^{key} =", f"{bad_key} =", body, count=1, flags=re.MULTILINE)
    text = "[[parameter]]".join(chunks[: entry + 1] + [body] + chunks[entry + 2 :])
    err = _error(folder, text)
    assert err.line == _line_of(text, f"{bad_key} =")
    assert f"`{bad_key}`" in str(err)
    assert f"did you mean {key!r}" in str(err)


_scalars = st.one_of(
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=False, width=64),
    st.text(alphabet="ab c\"'\\#=[]{}.é", max_size=8),
    st.booleans(),
)
_names = st.text(alphabet='abcxyz_-.0 "', min_size=1, max_size=6)


def _values(depth: int = 2):
    base = st.one_of(_scalars, st.lists(_scalars, max_size=4))
    if depth == 0:
        return base
    return st.one_of(base, st.dictionaries(_names, _values(depth - 1), max_size=3))


@given(
    st.dictionaries(
        _names,
        st.one_of(
            _values(),
            st.lists(
                st.dictionaries(_names, _values(1), min_size=1, max_size=3), min_size=1, max_size=3
            ),
        ),
        max_size=5,
    )
)
def test_written_documents_read_back_and_every_key_line_holds_its_key(doc):
    text = dumps(doc)  # checks tomllib.loads(text) == doc itself
    assert tomllib.loads(text) == doc
    lines = KeyLines(text)
    all_lines = text.splitlines()

    def header_path(line: str) -> list[str]:
        """The string keys of a ``[a.b]`` / ``[[a.b]]`` header, read by tomllib itself."""
        parsed, out = tomllib.loads(line), []
        while True:
            if isinstance(parsed, list):
                parsed = parsed[-1]
            if not isinstance(parsed, dict) or not parsed:
                return out
            ((key, parsed),) = parsed.items()
            out.append(key)

    def walk(table, path):
        for key, value in table.items():
            here = path + (key,)
            number = lines.exact(here)
            assert number is not None, here
            line = all_lines[number - 1]
            if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
                assert number == lines.exact(here + (0,))  # an array: its first entry
                for i, entry in enumerate(value):
                    n_i = lines.exact(here + (i,))
                    assert header_path(all_lines[n_i - 1]) == [
                        p for p in here if isinstance(p, str)
                    ]
                    walk(entry, here + (i,))
            elif line.startswith("["):
                assert header_path(line) == [p for p in here if isinstance(p, str)]
                walk(value, here)
            else:
                assert line.startswith(_key(key) + " = ")

    walk(doc, ())

"""Every ``>>>`` example in the package's docstrings runs and gives what it shows.

Modules are found by walking the installed package, so a new example is checked without
editing this file.  A module whose optional dependency is missing is skipped with its reason.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

#: the package and the plugin packages of ``plugins/`` (those installed)
PACKAGES = (
    "shapeparam",
    "shapeparam_aero",
    "shapeparam_rbf",
    "shapeparam_igl",
    "shapeparam_example_constraints",
)


def _modules() -> list[str]:
    names = []
    for top in PACKAGES:
        try:
            package = importlib.import_module(top)
        except ImportError:
            continue
        names.append(top)
        for info in pkgutil.walk_packages(package.__path__, prefix=f"{top}."):
            if not info.name.endswith("__main__"):  # running it is the command itself
                names.append(info.name)
    return sorted(names)


def _with_examples() -> list[str]:
    found = []
    finder = doctest.DocTestFinder(exclude_empty=True)
    for name in _modules():
        try:
            module = importlib.import_module(name)
        except ImportError:
            found.append(name)  # reported (skipped) by the test itself
            continue
        if any(t.examples for t in finder.find(module, name)):
            found.append(name)
    return found


MODULES = _with_examples()

#: examples found stale when every module's examples started running; fix the example (or the
#: code) and remove the entry — the strict xfail fails as soon as it passes
STALE: dict[str, str] = {}


def test_the_package_has_examples():
    assert len(MODULES) >= 20


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.xfail(reason=STALE[n], strict=True)) if n in STALE else n
        for n in MODULES
    ],
)
def test_docstring_examples(name, tmp_path, monkeypatch):
    try:
        module = importlib.import_module(name)
    except ImportError as exc:
        pytest.skip(f"{name}: {exc}")
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in finder.find(module, name):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"

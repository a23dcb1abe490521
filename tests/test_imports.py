"""The import rules of the package, read from the source with ``ast`` (nothing is imported).

1. The core (``shapeparam.core``) imports nothing of the layers built on it: ``case``, ``wing``,
   ``aero``, ``cli`` (nor ``studies``, ``plotting``).
2. No import circles between modules.  Imports under ``if TYPE_CHECKING:`` are not run and are
   left out (the hookspec ↔ registry pair is such a typing-only pair).  Imports inside functions
   count: they are run when the function is.

A module ``from . import sub`` depends on the submodule ``sub``; ``from .pkg import name`` on
``pkg`` (its ``__init__``) unless ``name`` is itself a submodule.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import shapeparam

ROOT = Path(shapeparam.__file__).parent
LAYERS_ABOVE_CORE = ("case", "wing", "aero", "cli", "studies", "plotting")


def _modules() -> dict[str, Path]:
    out = {}
    for f in ROOT.rglob("*.py"):
        parts = list(f.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


MODULES = _modules()


def _typing_only(tree: ast.AST) -> set[int]:
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return skip


def _known(name: str) -> str | None:
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(module: str) -> set[str]:
    """The package modules ``module`` imports (at run time)."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _typing_only(tree)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    deps: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                origin = ".".join(base + ([node.module] if node.module else []))
            else:
                origin = node.module or ""
            subs = [f"{origin}.{a.name}" for a in node.names if f"{origin}.{a.name}" in MODULES]
            targets = subs + ([origin] if len(subs) < len(node.names) else [])
        else:
            continue
        for t in targets:
            if t.startswith("shapeparam"):
                known = _known(t)
                if known and known != module:
                    deps.add(known)
    return deps


GRAPH = {m: imports_of(m) for m in MODULES}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    counter = 0
    for root, deps in graph.items():
        if root in index:
            continue
        work = [(root, iter(sorted(deps)))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_the_import_graph_is_read():
    assert "shapeparam.core.model" in GRAPH
    assert "shapeparam.core.newton" in GRAPH["shapeparam.core.model"]
    assert "shapeparam.core.stacked" in GRAPH["shapeparam.core.newton"]
    assert "shapeparam.registry" not in GRAPH["shapeparam.hookspecs"]  # typing-only: left out


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("shapeparam.core")))
def test_the_core_imports_no_layer_above_it(module):
    above = sorted(d for d in GRAPH[module] if d.split(".")[1] in LAYERS_ABOVE_CORE)
    assert not above, f"{module} imports {above}"


#: circles known when this test was written, each with its way out; a new one fails the test
KNOWN_CIRCLES: set[frozenset[str]] = set()  # none left; a new one must be broken, not listed


def test_no_import_circles():
    found = {frozenset(c) for c in _cycles(GRAPH)}
    assert found - KNOWN_CIRCLES == set()


def test_known_circles_are_still_there():
    """A known circle that disappeared must leave the list (so the list only shrinks)."""
    found = {frozenset(c) for c in _cycles(GRAPH)}
    assert KNOWN_CIRCLES <= found


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_model_save_is_a_deprecated_delegation_to_the_case_layer(tmp_path):
    import shapeparam as sp
    from shapeparam.case import load_case

    foil = sp.airfoil.naca4("0012", n=31)
    model = sp.ShapeModel(foil, sp.Lattice.around(foil, shape=(5, 4)))
    model.add(sp.PilotPoint(foil.nearest((0, 0))), name="le")
    with pytest.warns(DeprecationWarning, match="use shapeparam.case.save_case"):
        path = model.save(tmp_path / "foil.toml")
    assert load_case(path).model.names == ["le"]

"""Who may import whom (docs/architecture.md), checked on the source: every import statement,
at module level or inside a function, of every module of the package."""

from __future__ import annotations

import ast
from pathlib import Path

import shapeparam

ROOT = Path(shapeparam.__file__).resolve().parent

#: importer prefix -> prefixes it must never import
FORBIDDEN = {
    "shapeparam.core": (
        "shapeparam.case",
        "shapeparam.wing",
        "shapeparam.cli",
        "shapeparam.demos",
        "shapeparam.plotting",
        "shapeparam.lattice",
        "shapeparam.constraints",
        "shapeparam.benchmark",
        "matplotlib",
    ),
    "shapeparam.lattice": (
        "shapeparam.case",
        "shapeparam.wing",
        "shapeparam.cli",
        "shapeparam.demos",
        "shapeparam.plotting",
        "matplotlib",
    ),
    "shapeparam.constraints": (
        "shapeparam.case",
        "shapeparam.wing",
        "shapeparam.cli",
        "shapeparam.demos",
        "shapeparam.plotting",
        "matplotlib",
    ),
    "shapeparam.wing": (
        "shapeparam.case",
        "shapeparam.cli",
        "shapeparam.demos",
        "shapeparam.plotting",
        "matplotlib",
    ),
    "shapeparam.io": ("shapeparam.cli", "shapeparam.demos", "shapeparam.plotting"),
    "shapeparam.case": ("shapeparam.cli", "shapeparam.demos"),
    "shapeparam.benchmark": (
        "shapeparam.cli",
        "shapeparam.demos",
        "shapeparam.plotting",
        "matplotlib",
    ),
    "shapeparam.plotting": ("shapeparam.cli", "shapeparam.demos"),
}
#: Every library module: no import of the application layer.
LIBRARY_NEVER = ("shapeparam.cli", "shapeparam.demos")
APPLICATION = ("shapeparam.cli", "shapeparam.demos")

#: Known exceptions, each with the reason it is still there.
KNOWN = {
    # ShapeModel.save writes a case file; moving it out of core/ is issue 10 item 7
    ("shapeparam.core.model", "shapeparam.case"),
}


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}
    return out


def _violations() -> list[tuple[str, str]]:
    found = []
    for path in sorted(ROOT.rglob("*.py")):
        importer = _module_name(path)
        rules = [v for k, v in FORBIDDEN.items() if importer == k or importer.startswith(k + ".")]
        if not importer.startswith(APPLICATION):
            rules.append(LIBRARY_NEVER)
        for imported in _imports(path):
            for forbidden in (f for rule in rules for f in rule):
                if imported == forbidden or imported.startswith(forbidden + "."):
                    found.append((importer, forbidden))
    return sorted(set(found))


def test_the_resolver_sees_relative_and_function_level_imports():
    imports = _imports(ROOT / "case" / "picture.py")  # `from ..plotting import` in a function
    assert "shapeparam.plotting.new_figure" in imports
    assert "shapeparam.case.case.Case" in imports  # `from .case import Case` at the top
    assert "shapeparam.hookspecs.hookimpl" in _imports(ROOT / "cli" / "plugin.py")  # `..`


def test_no_module_imports_against_the_layering():
    assert [v for v in _violations() if v not in KNOWN] == []

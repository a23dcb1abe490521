"""The studio's page works offline: every asset is in the package, none from a CDN."""

from __future__ import annotations

import fnmatch
import hashlib
import re
import tomllib
from pathlib import Path

import pytest

from shapeparam import studio

ROOT = Path(__file__).parents[1]
STATIC = Path(studio.__file__).parent / "static"


def test_vendored_three_matches_its_recorded_checksums():
    note = (STATIC / "vendor" / "VENDOR.md").read_text()
    found = re.findall(r"^([0-9a-f]{64})  (\S+)$", note, re.MULTILINE)
    recorded = {name: digest for digest, name in found}
    assert set(recorded) == {"three.module.js", "three.core.js", "OrbitControls.js"}
    for name, digest in recorded.items():
        assert hashlib.sha256((STATIC / "vendor" / name).read_bytes()).hexdigest() == digest
    assert "MIT License" in (STATIC / "vendor" / "LICENSE-three.txt").read_text()


def test_page_loads_nothing_from_outside():
    own = [STATIC / "index.html", *STATIC.glob("*.js"), *STATIC.glob("*.css")]
    for path in own:
        text = path.read_text()
        assert not re.search(r"""(src|href|import[^'"]*from)\s*=?\s*["']https?://""", text), path
        assert "cdn" not in text.lower(), path
    # every module the page imports is a file of the package
    for path in STATIC.glob("*.js"):
        for spec in re.findall(r"""from\s+['"]([^'"]+)['"]""", path.read_text()):
            if spec == "three":
                continue  # the import map in index.html
            assert spec.startswith("/static/"), (path, spec)
            assert (STATIC / spec.removeprefix("/static/")).is_file(), spec
    imports = re.search(
        r'<script type="importmap">(.*?)</script>', (STATIC / "index.html").read_text(), re.DOTALL
    ).group(1)
    assert '"/static/vendor/three.module.js"' in imports
    three = (STATIC / "vendor" / "three.module.js").read_text()
    for spec in re.findall(r"""from\s+['"](\./[^'"]+)['"]""", three):
        assert (STATIC / "vendor" / spec[2:]).is_file(), spec


def test_package_data_ships_every_static_file():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = meta["tool"]["setuptools"]["package-data"]["shapeparam"]
    for path in STATIC.rglob("*"):
        if path.is_file():
            rel = path.relative_to(ROOT / "src" / "shapeparam").as_posix()
            assert any(
                fnmatch.fnmatch(rel, p) and rel.count("/") == p.count("/") for p in patterns
            ), f"{rel} is not package data"
    extra = meta["project"]["optional-dependencies"]["studio"]
    assert all(re.match(r"[a-z]+>=\d", dep) for dep in extra), extra


def test_missing_extra_names_it(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "uvicorn" else real(name, *a)
    )
    with pytest.raises(studio.MissingExtraError, match=r"shapeparam\[studio\].*|uvicorn"):
        studio.require_studio()

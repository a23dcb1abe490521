"""The library is importable without matplotlib, and ``import shapeparam`` stays cheap."""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys

import shapeparam

#: The application and plotting layers: the only places allowed to need matplotlib.
APPLICATION_LAYERS = ("shapeparam.demos", "shapeparam.cli", "shapeparam.plotting")
#: Modules that only say where their content went (taking a name from them raises ImportError).
MOVED = {"shapeparam.aero": ("shapeparam_aero", "TsfoilSolver")}


def library_modules() -> list[str]:
    names = [m.name for m in pkgutil.walk_packages(shapeparam.__path__, "shapeparam.")]
    return sorted(n for n in names if not n.startswith(APPLICATION_LAYERS))


def _run(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_walk_finds_the_library():
    mods = library_modules()
    assert {
        "shapeparam.core.model",
        "shapeparam.lattice.lattice",
        "shapeparam.case.picture",
        "shapeparam.wing.wingtip",
        "shapeparam.io.mesh",
        "shapeparam.testing",
    } <= set(mods)
    assert not [m for m in mods if m.startswith(APPLICATION_LAYERS)]


def test_every_library_module_imports_with_matplotlib_blocked():
    code = (
        "import importlib, json, sys\n"
        "for m in ('matplotlib', 'mpl_toolkits', 'pylab'):\n"
        "    sys.modules[m] = None  # any import of it raises ImportError\n"
        f"mods = {library_modules()!r}\n"
        "failed = {}\n"
        "for m in mods:\n"
        "    try:\n"
        "        importlib.import_module(m)\n"
        "    except Exception as exc:\n"
        "        failed[m] = f'{type(exc).__name__}: {exc}'\n"
        "print(json.dumps(failed))\n"
    )
    assert _run(code) == {}


def test_matplotlib_blocking_really_blocks():
    code = (
        "import json, sys\n"
        "sys.modules['matplotlib'] = None\n"
        "try:\n"
        "    from shapeparam.plotting import new_figure; new_figure()\n"
        "    ok = False\n"
        "except ImportError:\n"
        "    ok = True\n"
        "print(json.dumps(ok))\n"
    )
    assert _run(code) is True


def test_import_shapeparam_is_cheap():
    code = (
        "import json, sys\n"
        "before = set(sys.modules)\n"
        "import shapeparam\n"
        "new = sorted(set(sys.modules) - before)\n"
        "r = sys.modules.get('shapeparam.registry')\n"
        "print(json.dumps({'registry_built': r is not None and r._REGISTRY is not None, "
        "'new': new}))\n"
    )
    out = _run(code)
    assert out["registry_built"] is False
    heavy = (
        "numpy",
        "scipy",
        "matplotlib",
        "trimesh",
        "networkx",
        "meshio",
        "click",
        "rich",
        "shapeparam.core",
        "shapeparam.lattice",
        "shapeparam.constraints",
        "shapeparam.case",
    )
    loaded = [m for m in out["new"] if m.split(".")[0] in heavy or m.startswith(heavy)]
    assert loaded == []
    assert [m for m in out["new"] if m.startswith("shapeparam")] == ["shapeparam"]


def test_a_public_name_loads_its_module_on_first_use_only():
    code = (
        "import json, sys\n"
        "import shapeparam as sp\n"
        "a = 'shapeparam.lattice.lattice' in sys.modules\n"
        "sp.Lattice\n"
        "b = 'shapeparam.lattice.lattice' in sys.modules\n"
        "print(json.dumps([a, b, 'matplotlib' in sys.modules]))\n"
    )
    assert _run(code) == [False, True, False]


def test_a_moved_module_says_where_it_went():
    import importlib

    import pytest

    for old, (new, name) in MOVED.items():
        module = importlib.import_module(old)
        with pytest.raises(ImportError, match=rf"{old} moved .*`import {new}`.*'{name}'"):
            getattr(module, name)
        with pytest.raises(ImportError, match=f"{old} moved"):
            exec(f"from {old} import {name}", {})

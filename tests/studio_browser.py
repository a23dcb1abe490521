"""Headless Chromium for the studio's end-to-end tests (Playwright with the system browser).

Playwright's own browser download is not used: the tests drive Debian's ``chromium``.  Where
it (or Playwright) is missing the tests skip with the reason — and fail instead when
``CI=true``, so a CI machine without the browser cannot pass silently.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = os.environ.get("SHAPEPARAM_CHROMIUM", "/usr/bin/chromium")
#: Launch flags: headless, no network side-traffic, WebGL through SwiftShader (software GL).
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


def missing(reason: str) -> None:
    """Skip with ``reason``, or fail when running in CI."""
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(
            f"{reason} (CI=true: the browser tests must run; scripts/test.sh installs "
            "chromium with apt when root)"
        )
    pytest.skip(reason)


def chromium() -> str:
    """Path of the system Chromium (or skip/fail)."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing("Playwright for Python is not installed (pip install 'shapeparam[browser-test]')")
    path = CHROMIUM if Path(CHROMIUM).is_file() else shutil.which("chromium")
    if not path:
        missing(f"no Chromium at {CHROMIUM} (apt-get install chromium)")
    return path


def launch(
    playwright, user_data_dir: Path, executable: str, *, width: int = 1200, height: int = 760
):
    """A fresh persistent context (its own --user-data-dir) of headless Chromium."""
    return playwright.chromium.launch_persistent_context(
        str(user_data_dir),
        executable_path=executable,
        args=FLAGS,
        headless=True,
        viewport={"width": width, "height": height},
        accept_downloads=True,
    )


def wait_idle(page, timeout: float = 90_000) -> None:
    """Until the page has no action in flight and nothing queued."""
    page.wait_for_function(
        "() => window.studio && window.studio.ready && window.studio.pending === 0"
        " && !window.studio.inflight && !window.studio.latest",
        timeout=timeout,
    )


def canvas_pixels(page, path: Path) -> np.ndarray:
    """Screenshot of the 3D view as an (h, w, 3) uint8 array (also written to ``path``)."""
    import matplotlib.image as mpimg

    page.locator("#canvas").screenshot(path=str(path))
    img = mpimg.imread(str(path))
    return (np.asarray(img)[..., :3] * 255).astype(np.uint8)


def shots_dir(tmp_path: Path) -> Path:
    """Where screenshots go: ``SHAPEPARAM_STUDIO_SHOTS`` (the docs) or the test's tmp dir."""
    out = os.environ.get("SHAPEPARAM_STUDIO_SHOTS")
    path = Path(out) if out else tmp_path
    path.mkdir(parents=True, exist_ok=True)
    return path

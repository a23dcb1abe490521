"""The studio end to end in a real browser: headless Chromium driven by Playwright.

Flows: open a case, add a pilot point by clicking on the canvas, drag it, check the vertex moved
by the expected amount (read back from the server), undo, redo, save, reload; screenshots
checked to show the surface; errors shown next to their culprit.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from studio_browser import canvas_pixels, chromium, launch, shots_dir, wait_idle

pytest.importorskip("starlette", reason="the studio extra is not installed")

from shapeparam.case import load_case
from shapeparam.studio import document as docs
from shapeparam.studio.server import StudioServer
from shapeparam.studio.session import Session

pytestmark = pytest.mark.browser
EXAMPLES = Path(__file__).parents[1] / "examples" / "cases"


@pytest.fixture
def executable():
    return chromium()


def serve(tmp_path: Path, case: str) -> StudioServer:
    for f in EXAMPLES.glob(f"{Path(case).stem}.*"):
        shutil.copy(f, tmp_path / f.name)
    path = tmp_path / case
    session = Session(docs.from_case_file(path), workdir=tmp_path, sources=[path])
    return StudioServer(session).start()


def server_state(server: StudioServer) -> dict:
    import httpx

    r = httpx.get(
        f"http://127.0.0.1:{server.port}/api/state", params={"points": 1, "token": server.app.token}
    )
    r.raise_for_status()
    return r.json()


def not_blank(pixels: np.ndarray, min_fraction: float) -> float:
    """Fraction of non-white pixels (the surface, lattice and markers drawn)."""
    ink = np.any(pixels < 235, axis=-1)
    fraction = float(ink.mean())
    assert fraction > min_fraction, f"the view is blank: {fraction:.4f} of the pixels drawn"
    return fraction


def test_airfoil_pick_drag_undo_save_reload(tmp_path, executable):
    from playwright.sync_api import sync_playwright

    server = serve(tmp_path, "naca0012.toml")
    shots = shots_dir(tmp_path)
    try:
        with sync_playwright() as pw:
            ctx = launch(pw, tmp_path / "chromium-profile", executable)
            page = ctx.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(server.url)
            wait_idle(page)
            assert page.evaluate("() => window.studio.state.dim") == 2
            base = not_blank(canvas_pixels(page, shots / "studio-airfoil.png"), 0.005)

            state0 = server_state(server)
            n_params = len(state0["parameters"])
            # a vertex on the upper surface near x = 0.5 that no parameter reads
            base_pts = np.array(state0["baseline_list"])
            used = {v for p in state0["parameters"] for v in p["vertices"]}
            upper = [i for i in range(len(base_pts)) if base_pts[i, 1] > 0 and i not in used]
            i = min(upper, key=lambda k: abs(base_pts[k, 0] - 0.5))
            x, y = page.evaluate(
                "(i) => { const s = window.studio.view.toScreen(window.studio.view.vertex(i));"
                " return [s.x, s.y]; }",
                i,
            )
            page.select_option("#tool", "pilot")
            page.mouse.click(x, y)
            wait_idle(page)
            state1 = server_state(server)
            assert len(state1["parameters"]) == n_params + 1
            new = state1["parameters"][-1]
            assert new["kind"] == "pilot-point" and new["vertices"] == [i]
            np.testing.assert_allclose(state1["points_list"], state0["points_list"], atol=1e-12)

            # drag the new pilot point's marker by (dx, dy) pixels
            x, y = page.evaluate(
                "(i) => { const s = window.studio.view.toScreen(window.studio.view.vertex(i));"
                " return [s.x, s.y]; }",
                i,
            )
            wpp = page.evaluate("() => window.studio.view.worldPerPixel()")
            dx, dy = 40, -30
            page.mouse.move(x, y)
            page.mouse.down()
            page.mouse.move(x + dx / 2, y + dy / 2, steps=4)
            page.mouse.move(x + dx, y + dy, steps=4)
            page.mouse.up()
            wait_idle(page)
            state2 = server_state(server)
            moved = np.array(state2["points_list"][i]) - np.array(state1["points_list"][i])
            np.testing.assert_allclose(moved, [dx * wpp, -dy * wpp], rtol=1e-4, atol=1e-6)
            assert state2["max_residual"] < 1e-9  # every other parameter still met
            assert np.linalg.norm(moved) > 0.02
            not_blank(canvas_pixels(page, shots / "studio-airfoil-dragged.png"), base * 0.5)
            page.screenshot(path=str(shots / "studio-page-airfoil.png"))

            # one drag is one undo step; a second undo removes the pilot point
            page.click("#undo")
            wait_idle(page)
            state3 = server_state(server)
            np.testing.assert_allclose(state3["points_list"], state1["points_list"], atol=1e-12)
            assert len(state3["parameters"]) == n_params + 1
            page.click("#undo")
            wait_idle(page)
            assert len(server_state(server)["parameters"]) == n_params
            page.click("#redo")
            page.click("#redo")
            wait_idle(page)
            state4 = server_state(server)
            np.testing.assert_allclose(state4["points_list"], state2["points_list"], atol=1e-12)

            # save, and the file loads back into the same surface
            page.fill("#save-name", "edited.toml")
            page.click("#save")
            wait_idle(page)
            saved = tmp_path / "edited.toml"
            assert saved.is_file()
            again = load_case(saved)
            np.testing.assert_allclose(again.solve().points, state4["points_list"], atol=1e-12)

            # reload: the page shows the server's state again
            page.reload()
            wait_idle(page)
            names = page.evaluate("() => window.studio.state.parameters.map(p => p.name)")
            assert names == [p["name"] for p in state4["parameters"]]
            not_blank(canvas_pixels(page, shots / "studio-airfoil-reloaded.png"), base * 0.5)
            assert not errors, errors
            ctx.close()
    finally:
        server.stop()


def test_wing_surface_and_sensitivity_colours(tmp_path, executable):
    from playwright.sync_api import sync_playwright

    server = serve(tmp_path, "wing.toml")
    shots = shots_dir(tmp_path)
    try:
        with sync_playwright() as pw:
            ctx = launch(pw, tmp_path / "chromium-profile", executable)
            page = ctx.new_page()
            page.goto(server.url)
            wait_idle(page)
            assert page.evaluate("() => window.studio.state.dim") == 3
            plain = canvas_pixels(page, shots / "studio-wing.png")
            not_blank(plain, 0.02)
            page.select_option("#colour", "sens:tip.tz")
            wait_idle(page)
            page.fill('input[type=number][data-label="tip.tz"]', "0.3")
            page.press('input[type=number][data-label="tip.tz"]', "Enter")
            wait_idle(page)
            state = server_state(server)
            tz = next(p for p in state["parameters"] if p["name"] == "tip")
            assert tz["targets"][tz["labels"].index("tip.tz")] == pytest.approx(0.3)
            coloured = canvas_pixels(page, shots / "studio-wing-sensitivity.png")
            page.screenshot(path=str(shots / "studio-page-wing.png"))

            # the colour ramp replaces the plain grey-blue surface: its warm end (large
            # dT/d(tip.tz), at the tip) and its cool end (the pinned root) are both drawn
            def warm(img):
                c = img.astype(int)
                return float((c[..., 0] > c[..., 2] + 60).mean())

            def cool(img):
                c = img.astype(int)
                return float((c[..., 2] > c[..., 0] + 60).mean())

            assert warm(plain) == 0.0
            assert warm(coloured) > 0.005, f"no warm colours drawn ({warm(coloured):.4f})"
            assert cool(coloured) > 0.005

            # a section from a picked vertex: the plane through it, normal to the span
            base = np.array(server_state(server)["baseline_list"])
            i = int(np.argmin(np.hypot(base[:, 1] - 1.5, base[:, 0] - 0.3) + (base[:, 2] < 0)))
            page.select_option("#tool", "select")
            x, y = page.evaluate(
                "(i) => { const s = window.studio.view.toScreen(window.studio.view.vertex(i));"
                " return [s.x, s.y]; }",
                i,
            )
            page.mouse.click(x, y)
            picked = page.evaluate("() => [...window.studio.view.selection]")
            assert len(picked) == 1
            page.select_option("#kind", "section-group")
            page.fill("#new-name", "mid")
            page.click("#add")
            wait_idle(page)
            mid = next(p for p in server_state(server)["parameters"] if p["name"] == "mid")
            assert mid["kind"] == "section-group" and len(mid["vertices"]) == 10
            np.testing.assert_allclose(base[mid["vertices"], 1], base[picked[0], 1], atol=1e-9)
            ctx.close()
    finally:
        server.stop()


def test_errors_shown_next_to_the_culprit(tmp_path, executable):
    from playwright.sync_api import sync_playwright

    server = serve(tmp_path, "naca0012.toml")
    try:
        with sync_playwright() as pw:
            ctx = launch(pw, tmp_path / "chromium-profile", executable)
            page = ctx.new_page()
            page.goto(server.url)
            wait_idle(page)
            before = server_state(server)
            # a parameter the geometry cannot take: vertex out of range
            page.select_option("#tool", "select")
            page.select_option("#kind", "pilot-point")
            page.fill('#kind-args [data-arg="vertex"]', "99999")
            page.click("#add")
            wait_idle(page)
            message = page.text_content('[data-error-for="palette"]')
            assert "99999" in message and "out of range" in message
            after = server_state(server)
            assert [p["name"] for p in after["parameters"]] == [
                p["name"] for p in before["parameters"]
            ]
            # another lattice resolution, then a deformer the energy cannot work with
            page.fill("#lattice-shape", "12,5")
            page.click("#apply-options")
            wait_idle(page)
            assert server_state(server)["lattice_rest"]["shape"] == [12, 5]
            deformers = page.evaluate("() => window.studio.state.deformers")
            if "rbf" in deformers:
                page.select_option("#deformer", "rbf")
                page.select_option("#energy", "elastic")
                page.click("#apply-options")
                wait_idle(page)
                message = page.text_content('[data-error-for="deformer energy solver"]')
                assert "elastic" in message and "lattice" in message, message
                assert server_state(server)["lattice_rest"]["shape"] == [12, 5]  # unchanged
                page.select_option("#deformer", "lattice")
            # an unreachable target: a second pilot point on the pinned leading edge asked to
            # move is fitted in the least-squares sense and flagged "not met" next to it
            le = next(p for p in before["parameters"] if p["name"] == "le")["vertices"][0]
            page.fill('#kind-args [data-arg="vertex"]', str(le))
            page.fill('#kind-args [data-arg="components"]', "y")
            page.fill("#new-name", "le-up")
            page.click("#add")
            wait_idle(page)
            page.fill('input[type=number][data-label="le-up.y"]', "0.05")
            page.press('input[type=number][data-label="le-up.y"]', "Enter")
            wait_idle(page)
            state = server_state(server)
            fit = next(p for p in state["parameters"] if p["name"] == "le-up")
            assert fit["residuals"][0] == pytest.approx(0.025, rel=1e-6)  # halfway: LSQ fit
            shown = page.locator('.param[data-param="le-up"] .residual').text_content()
            assert shown.startswith("not met: 2.5e-2"), shown
            pinned = page.locator('.param[data-param="le"] .residual').first.text_content()
            assert pinned == "", pinned  # le.x is met; le.y is the other half of the fit
            ctx.close()
    finally:
        server.stop()


def test_box_and_brush_selection_and_png_export(tmp_path, executable):
    import matplotlib.image as mpimg
    from playwright.sync_api import sync_playwright

    server = serve(tmp_path, "naca0012.toml")
    try:
        with sync_playwright() as pw:
            ctx = launch(pw, tmp_path / "chromium-profile", executable)
            page = ctx.new_page()
            page.goto(server.url)
            wait_idle(page)
            base = np.array(server_state(server)["baseline_list"])
            screen = np.array(
                page.evaluate(
                    "() => { const v = window.studio.view; const out = [];"
                    " for (let i = 0; i < v.n; i++) { const s = v.toScreen(v.vertex(i));"
                    " out.push([s.x, s.y]); } return out; }"
                )
            )
            # box: around the upper-surface vertices between 30 % and 45 % chord
            inside = np.flatnonzero((base[:, 0] > 0.3) & (base[:, 0] < 0.45) & (base[:, 1] > 0))
            x0, y0 = screen[inside].min(axis=0) - 2
            x1, y1 = screen[inside].max(axis=0) + 2
            expect = np.flatnonzero(
                (screen[:, 0] >= x0)
                & (screen[:, 0] <= x1)
                & (screen[:, 1] >= y0)
                & (screen[:, 1] <= y1)
            )
            assert set(inside) <= set(expect) and not (base[expect, 1] < 0).any()
            page.select_option("#tool", "box")
            page.mouse.move(x0, y0)
            page.mouse.down()
            page.mouse.move((x0 + x1) / 2, (y0 + y1) / 2, steps=3)
            page.mouse.move(x1, y1, steps=3)
            page.mouse.up()
            page.select_option("#kind", "fixed-region")
            page.fill("#new-name", "box-region")
            page.click("#add")
            wait_idle(page)
            region = next(
                p for p in server_state(server)["parameters"] if p["name"] == "box-region"
            )
            assert region["kind"] == "fixed-region"
            assert sorted(region["vertices"]) == sorted(expect.tolist())

            # brush: press on one lower-surface vertex, sweep to another
            a, b = (int(np.argmin(np.hypot(base[:, 0] - x, base[:, 1] + 0.05))) for x in (0.5, 0.6))
            page.click("#clear-selection")
            page.select_option("#tool", "brush")
            page.mouse.move(*screen[a])
            page.mouse.down()
            page.mouse.move(*screen[b], steps=12)
            page.mouse.up()
            chosen = page.evaluate("() => [...window.studio.view.selection]")
            assert a in chosen and b in chosen
            assert all(base[i, 1] < 0 and 0.45 < base[i, 0] < 0.65 for i in chosen), chosen

            # a relative-position (thickness) pair: two picks fill vertex_i, vertex_j in order
            page.click("#clear-selection")
            page.select_option("#tool", "select")
            up, low = (
                int(np.argmin(np.hypot(base[:, 0] - 0.7, base[:, 1] - s * 0.04))) for s in (1, -1)
            )
            page.mouse.click(*screen[up])
            page.keyboard.down("Shift")
            page.mouse.click(*screen[low])
            page.keyboard.up("Shift")
            page.select_option("#kind", "relative-position")
            page.fill("#new-name", "t70")
            page.click("#add")
            wait_idle(page)
            pair = next(p for p in server_state(server)["parameters"] if p["name"] == "t70")
            assert pair["vertices"] == [up, low] and pair["labels"] == ["t70.dx", "t70.dy"]
            np.testing.assert_allclose(pair["values"], base[up] - base[low], atol=1e-12)

            with page.expect_download() as info:
                page.click("#png")
            png = tmp_path / "view.png"
            info.value.save_as(png)
            img = (np.asarray(mpimg.imread(png))[..., :3] * 255).astype(np.uint8)
            not_blank(img, 0.005)
            ctx.close()
    finally:
        server.stop()

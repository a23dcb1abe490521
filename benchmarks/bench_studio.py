"""The studio's round trip on a 10K-vertex surface: a target moved, the solved surface back.

A 10,242-vertex icosphere in a 6×6×6 elastic lattice with eight linear pilot points (the
issue's case: linear parameters, ≤ 50 ms per round trip).  Groups:

``studio-roundtrip-session``  :meth:`Session.apply` alone (solve, apply, encode the reply)
``studio-roundtrip-ws``       a websocket client on the real uvicorn server: send, wait for the
                              ``update`` and parse it (JSON + base64 surface)
``studio-roundtrip-browser``  the same from inside headless Chromium: ``channel.send`` → the
                              page's ``applyUpdate`` (decode, upload to WebGL, render), timed
                              with ``performance.now()`` in the page (``extra_info``)

Run on purpose, compare within one run::

    python -m pytest benchmarks/bench_studio.py --benchmark-only -q
"""

from __future__ import annotations

import itertools
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("starlette")

from shapeparam.studio import document as docs
from shapeparam.studio.server import StudioServer
from shapeparam.studio.session import Session

N_PILOTS = 8


@pytest.fixture(scope="module")
def session():
    import trimesh

    from shapeparam.geometry import Geometry
    from shapeparam.io import write_geometry

    tmp = Path(tempfile.mkdtemp(prefix="bench-studio-"))
    ball = trimesh.creation.icosphere(subdivisions=5)  # 10,242 vertices
    path = write_geometry(
        tmp / "ball.tri", Geometry(np.asarray(ball.vertices, float), np.asarray(ball.faces))
    )
    doc = docs.from_geometry(path, shape=[6, 6, 6])
    rng = np.random.default_rng(0)
    for k, v in enumerate(rng.choice(len(ball.vertices), N_PILOTS, replace=False)):
        doc["parameter"].append({"name": f"p{k}", "kind": "pilot-point", "vertex": int(v)})
    s = Session(doc, workdir=tmp)
    assert s.case.model.geometry.n_points == 10242 and s.linear
    yield s
    s.close()


def moves():
    for t in itertools.count():
        yield {
            "action": "set_target",
            "targets": {"p0.z": 0.05 * np.sin(0.1 * t)},
            "gesture": "bench",
        }


def _info(benchmark, session):
    benchmark.extra_info.update(
        {
            "n_points": session.case.model.geometry.n_points,
            "n_control": session.case.model.deformer.n_control,
            "n_values": session.case.model.n_values,
        }
    )


@pytest.mark.benchmark(group="studio-roundtrip")
def test_roundtrip_session(benchmark, session):
    gen = moves()
    session.apply(next(gen))
    benchmark(lambda: session.apply(next(gen)))
    _info(benchmark, session)


@pytest.mark.benchmark(group="studio-roundtrip")
def test_roundtrip_websocket(benchmark, session):
    from websockets.sync.client import connect

    server = StudioServer(session).start()
    try:
        url = f"ws://127.0.0.1:{server.port}/ws?token={server.app.token}"
        with connect(url, origin=f"http://127.0.0.1:{server.port}", max_size=None) as ws:
            gen = moves()

            def roundtrip():
                ws.send(json.dumps(next(gen)))
                while True:
                    reply = json.loads(ws.recv())
                    if reply["kind"] != "progress":
                        assert reply["kind"] == "update", reply
                        return reply

            roundtrip()
            benchmark(roundtrip)
            benchmark.extra_info["reply_bytes"] = len(json.dumps(roundtrip()))
    finally:
        server.server.should_exit = True
        server._thread.join(timeout=10)
        server.socket.close()
    _info(benchmark, session)


@pytest.mark.benchmark(group="studio-roundtrip")
def test_roundtrip_browser(benchmark, session, tmp_path):
    import sys

    sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
    from studio_browser import chromium, launch, wait_idle

    executable = chromium()
    from playwright.sync_api import sync_playwright

    server = StudioServer(session).start()
    try:
        with sync_playwright() as pw:
            ctx = launch(pw, tmp_path / "profile", executable)
            page = ctx.new_page()
            page.goto(server.url)
            wait_idle(page, timeout=120_000)
            # act(): send, wait for the reply, decode it, update WebGL buffers and the
            # parameter list, render — what a designer waits for
            script = """async (k) => {
                const t0 = performance.now();
                const reply = await window.studio.act({action: 'set_target',
                    targets: {'p0.z': 0.05 * Math.sin(0.1 * k)}, gesture: 'bench'});
                return [reply.solve_ms, performance.now() - t0, reply.kind];
            }"""
            times = []
            counter = itertools.count()

            def roundtrip():
                solve, total, kind = page.evaluate(script, next(counter))
                assert kind == "update"
                times.append((solve, total))

            roundtrip()
            benchmark(roundtrip)
            solve, total = np.median(np.array(times[1:]), axis=0)
            benchmark.extra_info.update(
                {"in_page_total_ms": float(total), "server_apply_ms": float(solve)}
            )
            ctx.close()
    finally:
        server.server.should_exit = True
        server._thread.join(timeout=10)
        server.socket.close()
    _info(benchmark, session)

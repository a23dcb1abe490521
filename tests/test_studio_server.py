"""The studio's websocket: progress of a slow action; cancelling keeps the last good state."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("starlette", reason="the studio extra is not installed")

from starlette.testclient import TestClient

from shapeparam.studio import document as docs
from shapeparam.studio.server import StudioApp
from shapeparam.studio.session import Session

EXAMPLES = Path(__file__).parents[1] / "examples" / "cases"
PORT = 8766
HEADERS = {"origin": f"http://127.0.0.1:{PORT}", "host": f"127.0.0.1:{PORT}"}


@pytest.fixture
def app(tmp_path):
    for f in EXAMPLES.glob("naca0012.*"):
        shutil.copy(f, tmp_path / f.name)
    case = tmp_path / "naca0012.toml"
    app = StudioApp(Session(docs.from_case_file(case), workdir=tmp_path), port=PORT)
    yield app
    app.session.close()


def test_slow_action_reports_progress_and_cancel_keeps_the_last_good_state(app, monkeypatch):
    session = app.session
    p0 = session.points()
    target0 = session.case.model.targets["top-fwd"].copy()
    real = session.case.solve

    def slow(**options):
        time.sleep(1.0)
        return real(**options)

    monkeypatch.setattr(session.case, "solve", slow)
    client = TestClient(app, base_url=f"http://127.0.0.1:{PORT}")
    with client.websocket_connect(f"/ws?token={app.token}", headers=HEADERS) as ws:
        ws.send_json({"action": "set_target", "targets": {"top-fwd.y": 0.085}, "id": 1})
        first = ws.receive_json()
        assert first["kind"] == "progress" and first["id"] == 1 and first["elapsed"] > 0.2
        ws.send_json({"action": "cancel", "id": 2})
        replies = [ws.receive_json()]
        while replies[-1].get("id") != 1 or replies[-1]["kind"] == "progress":
            replies.append(ws.receive_json())
    kinds = [r["kind"] for r in replies]
    assert "cancelling" in kinds and kinds[-1] == "cancelled"
    monkeypatch.undo()
    np.testing.assert_array_equal(session.points(), p0)
    np.testing.assert_array_equal(session.case.model.targets["top-fwd"], target0)
    assert not session.undo_stack
    # and the model itself is back at the last good targets: a new solve gives the old surface
    np.testing.assert_allclose(session.case.solve().points, p0, atol=1e-14)


def test_bad_messages_get_an_error_and_the_channel_stays_open(app):
    client = TestClient(app, base_url=f"http://127.0.0.1:{PORT}")
    with client.websocket_connect(f"/ws?token={app.token}", headers=HEADERS) as ws:
        ws.send_text("{not json")
        assert ws.receive_json()["kind"] == "error"
        ws.send_text("[1, 2]")
        assert "JSON object" in ws.receive_json()["message"]
        ws.send_json({"action": "no-such-action", "id": 5})
        reply = ws.receive_json()
        assert reply["kind"] == "error" and reply["culprit"] == "action" and reply["id"] == 5
        ws.send_json({"action": "state", "id": 6})
        assert ws.receive_json()["kind"] == "state"

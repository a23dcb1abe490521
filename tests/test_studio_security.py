"""The studio is safe by default: loopback only, a token on everything, Host and Origin checked,
writes confined to the working directory, uploads size-limited and read by the CLI's readers."""

from __future__ import annotations

import os
import shutil
import socket
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("starlette", reason="the studio extra is not installed")

from starlette.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from shapeparam.case import load_case
from shapeparam.cli import main
from shapeparam.errors import InputError
from shapeparam.studio import document as docs
from shapeparam.studio.paths import confine
from shapeparam.studio.server import StudioApp, StudioServer
from shapeparam.studio.session import Session

EXAMPLES = Path(__file__).parents[1] / "examples" / "cases"
PORT = 8765


@pytest.fixture
def workdir(tmp_path):
    for f in EXAMPLES.glob("naca0012.*"):
        shutil.copy(f, tmp_path / f.name)
    return tmp_path


@pytest.fixture
def app(workdir):
    case = workdir / "naca0012.toml"
    session = Session(
        docs.from_case_file(case), workdir=workdir, sources=[case, workdir / "naca0012.dat"]
    )
    app = StudioApp(session, port=PORT, max_upload=200_000)
    yield app
    app.close()


def client(app, host=f"127.0.0.1:{PORT}") -> TestClient:
    return TestClient(app, base_url=f"http://{host}")


ORIGIN = {"origin": f"http://127.0.0.1:{PORT}", "host": f"127.0.0.1:{PORT}"}


# ---------------------------------------------------------------------- 127.0.0.1 only
def test_server_listens_on_loopback_only(workdir):
    case = workdir / "naca0012.toml"
    server = StudioServer(Session(docs.from_case_file(case), workdir=workdir))
    try:
        assert server.address[0] == "127.0.0.1"
        assert server.url.startswith(f"http://127.0.0.1:{server.port}/?token=")
        # another address of this machine does not reach it
        others = {ai[4][0] for ai in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)}
        others -= {"127.0.0.1", "127.0.1.1"}
        for addr in others:
            with pytest.raises(OSError):
                socket.create_connection((addr, server.port), timeout=2).close()
    finally:
        server.socket.close()
        server.app.session.close()


def test_cli_has_no_way_to_bind_elsewhere(capsys):
    assert main(["studio", "--host", "0.0.0.0", "--no-browser"]) == 2
    assert "No such option" in capsys.readouterr().err


# ---------------------------------------------------------------------- the token
@pytest.mark.parametrize(
    "path", ["/", "/api/state", "/static/studio.js", "/static/vendor/three.module.js"]
)
def test_every_request_needs_the_token(app, path):
    c = client(app)
    assert c.get(path).status_code == 403
    assert c.get(path, params={"token": "x" + app.token}).status_code == 403
    assert c.get(path, params={"token": app.token}).status_code == 200


def test_token_cookie_from_the_page_and_header(app):
    c = client(app)
    r = c.get("/", params={"token": app.token})
    assert r.status_code == 200
    cookie = r.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie.replace("Strict", "strict")
    assert c.get("/static/studio.js").status_code == 200  # the cookie now carries it
    fresh = client(app)
    assert fresh.get("/api/state", headers={"x-studio-token": app.token}).status_code == 200
    assert fresh.post("/api/action", json={"action": "undo"}).status_code == 403


def test_websocket_needs_the_token(app):
    c = client(app)
    with (
        pytest.raises(WebSocketDisconnect) as exc,
        c.websocket_connect("/ws", headers=ORIGIN) as ws,
    ):
        ws.receive_text()
    assert exc.value.code == 4403 and "token" in exc.value.reason
    with c.websocket_connect(f"/ws?token={app.token}", headers=ORIGIN) as ws:
        ws.send_json({"action": "set_target", "targets": {"top-fwd.y": 0.08}, "id": 7})
        reply = ws.receive_json()
        while reply["kind"] == "progress":
            reply = ws.receive_json()
        assert reply["id"] == 7 and reply["kind"] == "update"


# ---------------------------------------------------------------------- Host and Origin
@pytest.mark.parametrize(
    "host", ["evil.example:8765", f"127.0.0.1:{PORT + 1}", f"rebind.attacker.test:{PORT}"]
)
def test_foreign_host_refused_even_with_token(app, host):
    r = client(app, host).get("/api/state", params={"token": app.token})
    assert r.status_code == 403 and "host" in r.text


def test_localhost_name_is_accepted(app):
    assert (
        client(app, f"localhost:{PORT}").get("/api/state", params={"token": app.token}).status_code
        == 200
    )


def test_foreign_origin_refused(app):
    c = client(app)
    r = c.post(
        "/api/action",
        json={"action": "undo"},
        params={"token": app.token},
        headers={"origin": "http://evil.example"},
    )
    assert r.status_code == 403 and "origin" in r.text
    host = {"host": f"127.0.0.1:{PORT}"}
    for headers in ({"origin": "http://evil.example", **host}, host):
        url = f"/ws?token={app.token}"
        with (
            pytest.raises(WebSocketDisconnect) as exc,
            c.websocket_connect(url, headers=headers) as ws,
        ):
            ws.receive_text()
        assert exc.value.code == 4403 and "rigin" in exc.value.reason


def test_page_forbids_framing_and_foreign_scripts(app):
    r = client(app).get("/", params={"token": app.token})
    policy = r.headers["content-security-policy"]
    assert "script-src 'self' 'sha256-" in policy and "frame-ancestors 'none'" in policy
    assert r.headers["x-frame-options"] == "DENY"


# ---------------------------------------------------------------------- file access
def test_static_files_do_not_leak_other_files(app):
    c = client(app)
    for path in (
        "/static/../server.py",
        "/static/%2e%2e/server.py",
        "/static/..%2fsession.py",
        "/static//etc/passwd",
    ):
        r = c.get(path, params={"token": app.token})
        assert r.status_code in (403, 404), path
        assert "import" not in r.text and "root:" not in r.text


@pytest.mark.parametrize(
    "name",
    [
        "../escape.toml",
        "/tmp/escape.toml",
        "sub/../../escape.toml",
        "naca0012.toml",
        "nofolder/x.toml",
        "case.py",
        "",
    ],
)
def test_save_refuses_names_outside_or_inputs(app, workdir, name):
    before = {p: p.read_bytes() for p in workdir.iterdir() if p.is_file()}
    reply = (
        client(app)
        .post("/api/action", params={"token": app.token}, json={"action": "save", "path": name})
        .json()
    )
    assert reply["kind"] == "error" and reply["culprit"] == "save"
    assert not (workdir.parent / "escape.toml").exists()
    assert {p: p.read_bytes() for p in workdir.iterdir() if p.is_file()} == before


def test_save_refuses_a_symlink_out_of_the_working_directory(app, workdir, tmp_path_factory):
    outside = tmp_path_factory.mktemp("outside")
    os.symlink(outside, workdir / "link")
    reply = (
        client(app)
        .post(
            "/api/action",
            params={"token": app.token},
            json={"action": "save", "path": "link/x.toml"},
        )
        .json()
    )
    assert reply["kind"] == "error" and "outside" in reply["message"]
    assert list(outside.iterdir()) == []


def test_save_never_overwrites_a_file_it_did_not_write(app, workdir):
    (workdir / "mine.toml").write_text("# someone else's\n")
    c = client(app)
    reply = c.post(
        "/api/action",
        params={"token": app.token},
        json={"action": "save", "path": "mine.toml", "overwrite": True},
    ).json()
    assert reply["kind"] == "error"
    assert (workdir / "mine.toml").read_text() == "# someone else's\n"
    ok = c.post(
        "/api/action", params={"token": app.token}, json={"action": "save", "path": "new.toml"}
    ).json()
    assert ok["kind"] == "saved"
    again = c.post(
        "/api/action",
        params={"token": app.token},
        json={"action": "save", "path": "new.toml", "overwrite": True},
    ).json()
    assert again["kind"] == "saved"  # a file of this session may be replaced


# ---------------------------------------------------------------------- uploads
def test_upload_size_limited(app):
    c = client(app)
    big = b"x" * 200_001
    r = c.post("/api/upload", params={"token": app.token, "name": "big.stl"}, content=big)
    assert r.status_code == 413 and "too large" in r.json()["message"]

    def chunks():  # no Content-Length: the limit holds while streaming
        for _ in range(30):
            yield b"y" * 10_000

    r = c.post("/api/upload", params={"token": app.token, "name": "big.stl"}, content=chunks())
    assert r.status_code == 413


@pytest.mark.parametrize("name", ["../x.stl", "x.exe", "a/b.stl", ".hidden.stl"])
def test_upload_name_checked(app, name):
    r = client(app).post(
        "/api/upload", params={"token": app.token, "name": name}, content=b"solid x\nendsolid x\n"
    )
    assert r.status_code == 400


def test_upload_parsed_by_the_cli_reader(app, workdir):
    c = client(app)
    before = c.get("/api/state", params={"token": app.token, "points": 1}).json()
    r = c.post(
        "/api/upload",
        params={"token": app.token, "name": "bad.dat"},
        content=b"NACA\n0.0 0.0\n0.5 not-a-number\n1.0 0.0\n",
    )
    assert r.status_code == 422
    msg = r.json()["message"]
    assert ("bad.dat" in msg and "line" in msg.lower()) or ":3" in msg, msg
    after = c.get("/api/state", params={"token": app.token, "points": 1}).json()
    assert after["points_list"] == before["points_list"]  # the last good state stays

    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=1)
    data = trimesh.exchange.stl.export_stl(mesh)
    r = c.post("/api/upload", params={"token": app.token, "name": "ball.stl"}, content=data)
    assert r.status_code == 200, r.text
    state = r.json()
    assert state["dim"] == 3 and state["n_points"] == len(mesh.vertices)
    pts = np.frombuffer(__import__("base64").b64decode(state["baseline"]), "<f4").reshape(-1, 3)
    np.testing.assert_allclose(np.sort(pts, axis=0), np.sort(mesh.vertices, axis=0), atol=1e-6)
    # the uploaded surface stays usable: rebuild (add, undo), then save with its geometry
    token = {"token": app.token}
    for action in (
        {"action": "add_parameter", "entry": {"kind": "pilot-point", "vertex": 3}},
        {"action": "set_target", "targets": {"pilot-point1.z": 0.1}},
        {"action": "undo"},
        {"action": "redo"},
        {"action": "save", "path": "ball.toml"},
    ):
        reply = c.post("/api/action", params=token, json=action).json()
        assert reply["kind"] != "error", reply
    saved = load_case(workdir / "ball.toml")
    assert saved.geometry_path == (workdir / "ball.tri").resolve()
    np.testing.assert_allclose(saved.solve().points, app.session.points(), atol=1e-12)


def test_websocket_applies_actions_in_the_order_sent(app):
    """Actions sent back to back are queued, not refused as busy (two quick redo clicks)."""
    with client(app).websocket_connect(f"/ws?token={app.token}", headers=ORIGIN) as ws:
        for k, y in enumerate([0.07, 0.075, 0.08]):
            ws.send_json({"action": "set_target", "targets": {"top-fwd.y": y}, "id": k})
        ws.send_json({"action": "undo", "id": 3})
        ws.send_json({"action": "undo", "id": 4})
        replies = []
        while len(replies) < 5:
            r = ws.receive_json()
            if r["kind"] != "progress":
                replies.append(r)
    assert [r["id"] for r in replies] == [0, 1, 2, 3, 4]
    assert [r["kind"] for r in replies] == ["update"] * 3 + ["state"] * 2
    assert app.session.case.model.targets["top-fwd"][1] == pytest.approx(0.07)


@given(
    st.lists(
        st.sampled_from(["..", ".", "a", "b", "link", "", "/", "x.toml", "~", "%2e%2e"]),
        min_size=1,
        max_size=6,
    )
)
def test_confine_never_leaves_the_working_directory(tmp_path_factory, parts):
    """Any name built from risky pieces is refused or lands inside the working directory."""
    root = tmp_path_factory.mktemp("confine")
    work = (root / "work").resolve()
    (work / "a").mkdir(parents=True, exist_ok=True)
    (root / "outside").mkdir(exist_ok=True)
    if not (work / "link").exists():
        os.symlink(root / "outside", work / "link")
    name = "/".join(parts) + ".toml"
    try:
        path = confine(name, work, (".toml",))
    except InputError:
        return
    assert work in path.parents and path.suffix == ".toml"
    assert (root / "outside") not in path.parents

"""The studio's web server: a Starlette application on uvicorn, bound to 127.0.0.1 only.

Routes (all behind :class:`~shapeparam.studio.security.Guard`):

=====================  ==========================================================================
``GET /``              the page (sets the token cookie its assets load with)
``GET /static/...``    the page's scripts, styles and the vendored three.js (package data)
``GET /api/state``     the full state as JSON (``?points=1`` adds the surface as plain lists)
``POST /api/action``   one action (:meth:`Session.apply`) as JSON, for scripts and tests
``POST /api/upload``   a geometry file (``?name=wing.stl``), size-limited, read by the CLI's reader
``WS /ws``             the live channel: actions in, ``state``/``update``/``error``/``progress`` out
=====================  ==========================================================================

An action's reply carries the ``id`` it was sent with.  A failed action answers
``{"kind": "error", "message", "culprit"}`` and leaves the state as it was.
"""

from __future__ import annotations

import asyncio
import base64
import hashlib
import json
import math
import re
import socket
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

try:
    import uvicorn
    from starlette.applications import Starlette
    from starlette.requests import Request
    from starlette.responses import HTMLResponse, JSONResponse, Response
    from starlette.routing import Mount, Route, WebSocketRoute
    from starlette.staticfiles import StaticFiles
    from starlette.websockets import WebSocket, WebSocketDisconnect
except ImportError as _exc:  # the optional extra is missing: say which one
    from . import MissingExtraError

    raise MissingExtraError(
        f"the studio needs {_exc.name!r}: install the extra with `pip install 'shapeparam[studio]'`"
    ) from _exc

from ..errors import InputError, ShapeParamError
from ..io import SUFFIXES
from . import document as docs
from .paths import safe_upload_name
from .security import COOKIE, Guard, new_token
from .session import ActionError, Cancelled, Session

__all__ = ["MAX_UPLOAD", "StudioApp", "StudioServer", "bind"]

STATIC = Path(__file__).parent / "static"
#: Default upload limit in bytes.
MAX_UPLOAD = 64 * 1024 * 1024
#: A running action reports progress after this many seconds, then at this interval.
PROGRESS_EVERY = 0.25


def bind(port: int = 0) -> socket.socket:
    """A listening TCP socket on 127.0.0.1 (``port=0``: any free port).

    Raises
    ------
    InputError
        The port is taken or not allowed.
    """
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        sock.bind(("127.0.0.1", int(port)))
    except OSError as exc:
        sock.close()
        raise InputError(
            f"`--port` {port}: cannot listen on 127.0.0.1:{port} ({exc.strerror})"
        ) from None
    sock.listen(64)
    return sock


def _policy(html: str, port: int) -> str:
    """Content-Security-Policy of the page: its own scripts and the hash of its import map."""
    hashes = " ".join(
        "'sha256-" + base64.b64encode(hashlib.sha256(m.encode()).digest()).decode() + "'"
        for m in re.findall(r'<script type="importmap">(.*?)</script>', html, re.DOTALL)
    )
    return (
        f"default-src 'self'; script-src 'self' {hashes}; img-src 'self' data: blob:; "
        f"connect-src 'self' ws://127.0.0.1:{port} ws://localhost:{port}; "
        "style-src 'self' 'unsafe-inline'; frame-ancestors 'none'"
    )


def _finite(value: Any) -> Any:
    """JSON without NaN/Infinity (which browsers' JSON.parse refuses): ``inf`` as a string."""
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def dumps(message: dict[str, Any]) -> str:
    """A message as strict JSON."""
    return json.dumps(_finite(message), allow_nan=False)


class _JSON(JSONResponse):
    def render(self, content: Any) -> bytes:
        return dumps(content).encode("utf-8")


def _error(exc: Exception) -> dict[str, Any]:
    return {"kind": "error", "message": str(exc), "culprit": getattr(exc, "culprit", None)}


class StudioApp:
    """The ASGI application around one :class:`Session`.

    Parameters
    ----------
    session : Session
    port : int
        The port it is served on (checked against the ``Host`` header).
    token : str, optional
        Default: a fresh random one.
    max_upload : int
        Largest accepted upload, bytes.
    """

    def __init__(
        self, session: Session, *, port: int, token: str | None = None, max_upload: int = MAX_UPLOAD
    ) -> None:
        self.session = session
        self.port = port
        self.token = token or new_token()
        self.max_upload = int(max_upload)
        self._busy = threading.Lock()
        # uploaded geometry files live as long as the application, not one session
        self._uploads = tempfile.TemporaryDirectory(prefix="shapeparam-studio-uploads-")
        routes = [
            Route("/", self.index),
            Route("/favicon.ico", lambda request: Response(status_code=204)),
            Route("/api/state", self.api_state),
            Route("/api/action", self.api_action, methods=["POST"]),
            Route("/api/upload", self.api_upload, methods=["POST"]),
            WebSocketRoute("/ws", self.websocket),
            Mount("/static", app=StaticFiles(directory=STATIC), name="static"),
        ]
        self.starlette = Starlette(routes=routes)
        self.asgi = Guard(self.starlette, self.token, port)

    def close(self) -> None:
        """Remove the session's scratch files and the uploads."""
        self.session.close()
        self._uploads.cleanup()

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        await self.asgi(scope, receive, send)

    @property
    def url(self) -> str:
        """The URL to open (with the token)."""
        return f"http://127.0.0.1:{self.port}/?token={self.token}"

    # ------------------------------------------------------------------ http
    async def index(self, request: Request) -> Response:
        html = (STATIC / "index.html").read_text(encoding="utf-8")
        response = HTMLResponse(
            html,
            headers={
                "Cache-Control": "no-store",
                "Content-Security-Policy": _policy(html, self.port),
                "X-Frame-Options": "DENY",
            },
        )
        response.set_cookie(COOKIE, self.token, httponly=True, samesite="strict", path="/")
        return response

    async def api_state(self, request: Request) -> Response:
        state = self.session.state()
        if request.query_params.get("points"):
            state["points_list"] = self.session.points().tolist()
            state["baseline_list"] = self.session.baseline.tolist()
        return _JSON(state)

    async def api_action(self, request: Request) -> Response:
        try:
            action = json.loads(await self._body(request, 1024 * 1024))
        except ActionError as exc:
            return _JSON(_error(exc), status_code=413)
        except ValueError as exc:
            return _JSON(_error(InputError(f"not JSON: {exc}")), status_code=400)
        if not isinstance(action, dict):
            return _JSON(_error(InputError("an action is a JSON object")), status_code=400)
        reply = await self._run(action)
        return _JSON(reply, status_code=200 if reply["kind"] != "error" else 422)

    async def api_upload(self, request: Request) -> Response:
        """Replace the session's geometry with an uploaded file (the CLI's reader parses it)."""
        try:
            name = safe_upload_name(request.query_params.get("name"), SUFFIXES)
            body = await self._body(request, self.max_upload)
        except ShapeParamError as exc:
            status = 413 if "too large" in str(exc) else 400
            return _JSON(_error(exc), status_code=status)
        folder = Path(tempfile.mkdtemp(dir=self._uploads.name))  # one folder per upload
        path = folder / name
        path.write_bytes(body)
        try:
            new = await asyncio.to_thread(
                Session,
                docs.from_geometry(path),
                workdir=self.session.workdir,
                sources=self.session.sources,
                registry=self.session.registry,
                temporary_geometry=True,
            )
        except ShapeParamError as exc:
            return _JSON(
                _error(ActionError(str(exc).replace(str(folder) + "/", ""), "upload")),
                status_code=422,
            )
        old, self.session = self.session, new
        old.close()
        return _JSON(self.session.state())

    async def _body(self, request: Request, limit: int) -> bytes:
        length = request.headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > limit:
            raise ActionError(f"upload too large: {int(length)} bytes (limit {limit})", "upload")
        chunks, size = [], 0
        async for chunk in request.stream():
            size += len(chunk)
            if size > limit:
                raise ActionError(f"upload too large: over {limit} bytes", "upload")
            chunks.append(chunk)
        return b"".join(chunks)

    # ------------------------------------------------------------------ actions
    async def _run(self, action: dict[str, Any]) -> dict[str, Any]:
        if not self._busy.acquire(blocking=False):
            return _error(ActionError("busy: another action is running (cancel it first)", "busy"))
        try:
            reply = await asyncio.to_thread(self.session.apply, action)
        except Cancelled as exc:
            reply = {"kind": "cancelled", "message": str(exc)}
        except ShapeParamError as exc:
            reply = _error(exc)
        except Exception as exc:  # noqa: BLE001 - a bug must show on the page, not kill the server
            reply = _error(ActionError(f"internal error: {type(exc).__name__}: {exc}", "action"))
        finally:
            self._busy.release()
        return reply

    async def websocket(self, ws: WebSocket) -> None:
        await ws.accept()
        lock = asyncio.Lock()

        async def send(message: dict[str, Any]) -> None:
            async with lock:
                await ws.send_text(dumps(message))

        async def job(action: dict[str, Any]) -> None:
            task = asyncio.create_task(self._run(action))
            start = time.perf_counter()
            while True:
                done, _ = await asyncio.wait({task}, timeout=PROGRESS_EVERY)
                if done:
                    break
                await send(
                    {
                        "kind": "progress",
                        "id": action.get("id"),
                        "action": action.get("action"),
                        "elapsed": time.perf_counter() - start,
                    }
                )
            reply = task.result()
            reply["id"] = action.get("id")
            await send(reply)

        # actions run one after the other, in the order sent; `cancel` acts at once
        queue: asyncio.Queue = asyncio.Queue()

        async def worker() -> None:
            while True:
                await job(await queue.get())

        runner = asyncio.create_task(worker())
        try:
            while True:
                text = await ws.receive_text()
                try:
                    action = json.loads(text)
                except ValueError as exc:
                    await send(_error(InputError(f"bad message: {exc}")))
                    continue
                if not isinstance(action, dict):
                    await send(_error(InputError("bad message: an action is a JSON object")))
                    continue
                if action.get("action") == "cancel":
                    self.session.cancel()
                    await send({"kind": "cancelling", "id": action.get("id")})
                    continue
                queue.put_nowait(action)
        except WebSocketDisconnect:
            runner.cancel()


class StudioServer:
    """uvicorn serving a :class:`StudioApp` on a socket from :func:`bind`, in this or a thread.

    Parameters
    ----------
    session : Session
    port : int
        0 for any free port.
    token : str, optional
    max_upload : int
    """

    def __init__(
        self,
        session: Session,
        *,
        port: int = 0,
        token: str | None = None,
        max_upload: int = MAX_UPLOAD,
    ) -> None:
        self.socket = bind(port)
        self.port = self.socket.getsockname()[1]
        self.app = StudioApp(session, port=self.port, token=token, max_upload=max_upload)
        config = uvicorn.Config(
            self.app,
            log_level="warning",
            lifespan="off",
            ws="auto",
            ws_max_size=16 * 1024 * 1024,
            ws_per_message_deflate=False,
        )
        self.server = uvicorn.Server(config)
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        """The URL to open (with the token)."""
        return self.app.url

    @property
    def address(self) -> tuple[str, int]:
        """``(host, port)`` the server listens on."""
        return self.socket.getsockname()[:2]

    def run(self) -> None:
        """Serve until interrupted (blocks)."""
        self.server.run(sockets=[self.socket])

    def start(self) -> StudioServer:
        """Serve from a background thread; returns when it accepts connections."""
        self._thread = threading.Thread(target=self.run, daemon=True, name="shapeparam-studio")
        self._thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            if time.monotonic() > deadline or not self._thread.is_alive():
                raise ShapeParamError("the studio server did not start within 30 s")
            time.sleep(0.02)
        return self

    def stop(self) -> None:
        """Stop serving and remove the session's scratch files."""
        self.server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=10)
        self.socket.close()
        self.app.close()

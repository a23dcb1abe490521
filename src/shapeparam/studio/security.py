"""The studio's guard: a random token on every request, Host and Origin checked.

Like Jupyter, the studio prints a URL holding a random token; the page keeps it in a cookie
(``HttpOnly``, ``SameSite=Strict``) so that its scripts and styles load, and sends it with each
call and on the websocket.  A request without the right token is refused with 403.  The
``Host`` header must name the loopback address the server listens on (a DNS-rebinding page
sends its own host name), and an ``Origin`` header, when present — always for websockets — must
be the studio's own (another site's page cannot drive it).

The guard is a plain ASGI middleware, so HTTP and websocket scopes pass the same checks.
"""

from __future__ import annotations

import hmac
import secrets
from collections.abc import Awaitable, Callable, MutableMapping
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import parse_qs

__all__ = ["COOKIE", "HEADER", "Guard", "new_token"]

COOKIE = "shapeparam_studio_token"
HEADER = "x-studio-token"

Scope = MutableMapping[str, Any]
ASGIApp = Callable[
    [Scope, Callable[[], Awaitable[Any]], Callable[[Any], Awaitable[None]]], Awaitable[None]
]


def new_token() -> str:
    """A fresh random token (32 bytes, URL-safe)."""
    return secrets.token_urlsafe(32)


class Guard:
    """ASGI middleware refusing requests without the token or with a foreign Host/Origin.

    Parameters
    ----------
    app : ASGI application
    token : str
    port : int
        The port the server listens on (the only one ``Host`` may name).
    """

    def __init__(self, app: ASGIApp, token: str, port: int) -> None:
        self.app = app
        self.token = token
        self.port = port

    @property
    def hosts(self) -> set[str]:
        """Accepted ``Host`` header values."""
        return {f"127.0.0.1:{self.port}", f"localhost:{self.port}"}

    @property
    def origins(self) -> set[str]:
        """Accepted ``Origin`` header values."""
        return {f"http://{h}" for h in self.hosts}

    def check(self, scope: Scope) -> str | None:
        """Why the request is refused, or None if it may pass."""
        headers = {
            k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])
        }
        host = headers.get("host", "")
        if host not in self.hosts:
            return f"host {host!r} refused: the studio only answers on 127.0.0.1:{self.port}"
        origin = headers.get("origin")
        if scope["type"] == "websocket" and origin is None:
            return "websocket without an Origin header refused"
        if origin is not None and origin not in self.origins:
            return f"origin {origin!r} refused: only the studio's own page may call it"
        if not self._token_ok(scope, headers):
            return "missing or wrong token: open the URL the studio printed"
        return None

    def _token_ok(self, scope: Scope, headers: dict[str, str]) -> bool:
        candidates = []
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        candidates += query.get("token", [])
        if HEADER in headers:
            candidates.append(headers[HEADER])
        if "cookie" in headers:
            cookie = SimpleCookie()
            try:
                cookie.load(headers["cookie"])
            except Exception:  # noqa: BLE001 - a malformed cookie is no token
                cookie = SimpleCookie()
            if COOKIE in cookie:
                candidates.append(cookie[COOKIE].value)
        return any(hmac.compare_digest(c.encode(), self.token.encode()) for c in candidates)

    async def __call__(self, scope: Scope, receive: Any, send: Any) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        reason = self.check(scope)
        if reason is None:
            await self.app(scope, receive, send)
            return
        if scope["type"] == "websocket":
            await receive()  # the websocket.connect message
            await send({"type": "websocket.close", "code": 4403, "reason": reason[:120]})
            return
        body = reason.encode()
        await send(
            {
                "type": "http.response.start",
                "status": 403,
                "headers": [
                    (b"content-type", b"text/plain; charset=utf-8"),
                    (b"content-length", str(len(body)).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})

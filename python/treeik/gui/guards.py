"""The workbench's guards: the Host header and the WebSocket Origin must name the server
itself (no cross-site WebSocket hijacking, no DNS rebinding), and every HTTP answer
carries security headers (docs/gui.md, docs/reliability.md)."""

from __future__ import annotations

from urllib.parse import urlsplit

from fastapi.responses import PlainTextResponse
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send

# plotly.min.js (the full bundle inside the plotly wheel) builds some functions from strings,
# so scripts may 'unsafe-eval'; they still come only from this server ('self').
_SECURITY_HEADERS = [
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (
        b"content-security-policy",
        b"default-src 'self'; script-src 'self' 'unsafe-eval'; style-src 'self' 'unsafe-inline'; "
        b"img-src 'self' data: blob:; connect-src 'self'; "
        b"frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
    ),
]


def allowed_hosts(host: str, port: int) -> set[str] | None:
    """The Host header values the server answers to; ``None`` for a wildcard bind (any host,
    but then the Origin must equal the Host)."""
    if host in ("0.0.0.0", "::", ""):
        return None
    names = {"localhost", "127.0.0.1", "[::1]", host.lower() if ":" not in host else f"[{host.lower()}]"}
    forms = {f"{n}:{port}" for n in names}
    if port == 80:
        forms |= names
    return forms


def origin_allowed(origin: str, host_header: str, allowed: set[str] | None) -> bool:
    """True when a browser's Origin is the server itself (one of its own host:port forms)."""
    try:
        parts = urlsplit(origin)
    except ValueError:
        return False
    if parts.scheme not in ("http", "https") or not parts.netloc:
        return False
    netloc = parts.netloc.lower()
    if allowed is None:
        return netloc == host_header
    return netloc in allowed


class GuardMiddleware:
    """Refuse requests whose Host (or, for WebSockets and writes, Origin) is not the server's own,
    and add security headers to HTTP responses."""

    def __init__(self, app: ASGIApp, allowed: set[str] | None) -> None:
        self.app = app
        self.allowed = allowed

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        host = headers.get("host", "").lower()
        origin = headers.get("origin")
        reason = None
        if self.allowed is not None and host not in self.allowed:
            reason = f"Host {host!r} is not this server; open it as http://{sorted(self.allowed)[0]}/"
        elif origin is not None and (scope["type"] == "websocket" or scope.get("method") not in ("GET", "HEAD")):
            if not origin_allowed(origin, host, self.allowed):
                reason = f"Origin {origin!r} may not use this server"
        if reason is not None:
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008, "reason": reason[:120]})
            else:
                await PlainTextResponse(reason, status_code=403 if origin else 400)(scope, receive, send)
            return
        if scope["type"] == "websocket":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message.setdefault("headers", [])
                message["headers"] = list(message["headers"]) + _SECURITY_HEADERS
            await send(message)

        await self.app(scope, receive, send_with_headers)

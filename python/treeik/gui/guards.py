"""The workbench's guards: the Host header and the WebSocket Origin must name the server
itself (no cross-site WebSocket hijacking, no DNS rebinding), a server listening beyond
loopback also wants its per-launch token, and every HTTP answer carries security headers
(docs/gui.md, docs/reliability.md)."""

from __future__ import annotations

import hmac
import ipaddress
import secrets
import socket
from collections.abc import Iterable
from http.cookies import SimpleCookie
from urllib.parse import parse_qs, urlsplit

from fastapi.responses import PlainTextResponse, RedirectResponse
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
#: Names every server answers to (with its port).
LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")
#: Host headers remembered as this machine's (or not) after one look.
_MAX_CACHED = 256


def is_loopback(host: str) -> bool:
    """Whether listening on ``host`` keeps the workbench on this machine."""
    h = host.strip("[]").lower()
    if h == "localhost":
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


def is_wildcard(host: str) -> bool:
    """Whether ``host`` means every address of the machine."""
    return host.strip("[]") in ("0.0.0.0", "::", "")


def new_token() -> str:
    """A fresh per-launch token (256 random bits, URL-safe)."""
    return secrets.token_urlsafe(32)


def machine_names() -> set[str]:
    """This machine's own host names (short and fully qualified), lower case."""
    names: set[str] = set()
    for fn in (socket.gethostname, socket.getfqdn):
        try:
            n = fn().lower().rstrip(".")
        except OSError:
            continue
        if n:
            names |= {n, n.split(".")[0]}
    return names


def is_local_address(text: str) -> bool:
    """Whether ``text`` is an IP address of this machine (one this process can bind to)."""
    try:
        ip = ipaddress.ip_address(text)
    except ValueError:
        return False
    if ip.is_multicast:
        return False
    family = socket.AF_INET6 if ip.version == 6 else socket.AF_INET
    try:
        with socket.socket(family, socket.SOCK_DGRAM) as s:
            s.bind((str(ip), 0))
    except OSError:
        return False
    return True


def split_host(value: str) -> tuple[str, int | None] | None:
    """``(name, port)`` of a Host header (``name``, ``name:port``, ``[v6]``, ``[v6]:port``); None when malformed."""
    value = value.strip().lower()
    if not value or any(c.isspace() for c in value) or "@" in value or "/" in value:
        return None
    if value.startswith("["):
        end = value.find("]")
        if end < 0:
            return None
        name, rest = value[1:end], value[end + 1 :]
        if rest and not rest.startswith(":"):
            return None
        port_text = rest[1:] if rest else None
    elif value.count(":") == 1:
        name, port_text = value.split(":")
    elif ":" in value:
        return None  # a bare IPv6 address needs brackets
    else:
        name, port_text = value, None
    if port_text is None:
        return name.rstrip("."), None
    if not port_text.isdigit() or len(port_text) > 5:
        return None
    return name.rstrip("."), int(port_text)


class Access:
    """Who may use the server: the Host names it answers to and, when it listens beyond
    loopback, the per-launch token (in the URL once, then a cookie)."""

    def __init__(self, host: str, port: int, allow_hosts: Iterable[str] = (), token: str | None = None) -> None:
        self.host = host
        self.port = port
        self.token = token
        self.cookie = f"treeik-token-{port}"
        self.beyond_loopback = not is_loopback(host)
        self.wildcard = is_wildcard(host)
        names = set(LOOPBACK_NAMES) | {n.strip("[]").lower().rstrip(".") for n in allow_hosts if n.strip()}
        if not self.wildcard:
            names.add(host.strip("[]").lower())
        if self.beyond_loopback:
            names |= machine_names()
        self.names = names
        self._seen: dict[str, bool] = {}

    def host_ok(self, value: str) -> bool:
        """Whether a Host header (or an Origin's host and port) names this server."""
        parsed = split_host(value)
        if parsed is None:
            return False
        name, port = parsed
        if port is None:
            port = 80
        if port != self.port:
            return False
        if name in self.names:
            return True
        if not self.wildcard:
            return False
        # Listening on every address: any address of this machine, given as an IP (a DNS
        # rebinding attack needs a name, and names are only the machine's own or --allow-host).
        known = self._seen.get(name)
        if known is None:
            known = is_local_address(name)
            if len(self._seen) < _MAX_CACHED:
                self._seen[name] = known
        return known

    def origin_ok(self, origin: str) -> bool:
        """True when a browser's Origin is the server itself (one of its own host:port forms)."""
        try:
            parts = urlsplit(origin)
        except ValueError:
            return False
        if parts.scheme not in ("http", "https") or not parts.netloc or parts.path or parts.query:
            return False
        try:
            explicit = parts.port is not None
        except ValueError:
            return False
        netloc = parts.netloc if explicit or parts.scheme == "http" else parts.netloc + ":443"
        return self.host_ok(netloc)

    def token_ok(self, scope: Scope, headers: Headers) -> tuple[bool, bool]:
        """(whether the request carries the token, whether it came in the URL). Always true without a token."""
        if self.token is None:
            return True, False
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        for given in query.get("token", []):
            if hmac.compare_digest(given.encode(), self.token.encode()):
                return True, True
        auth = headers.get("authorization", "")
        scheme, _, value = auth.partition(" ")
        if scheme.lower() in ("token", "bearer") and hmac.compare_digest(value.strip().encode(), self.token.encode()):
            return True, False
        cookies = SimpleCookie()
        try:
            cookies.load(headers.get("cookie", ""))
        except Exception:  # a malformed Cookie header carries no token
            return False, False
        morsel = cookies.get(self.cookie)
        if morsel is not None and hmac.compare_digest(morsel.value.encode(), self.token.encode()):
            return True, False
        return False, False

    def set_cookie(self) -> bytes:
        """The Set-Cookie header that keeps the token after the first visit."""
        assert self.token is not None
        return f"{self.cookie}={self.token}; Path=/; HttpOnly; SameSite=Strict".encode()

    def url(self, shown_host: str) -> str:
        """The address to open, with the token when one is needed."""
        base = f"http://{shown_host}:{self.port}/"
        return base if self.token is None else f"{base}?token={self.token}"


class GuardMiddleware:
    """Refuse requests whose Host (or, for WebSockets and writes, Origin) is not the server's own,
    or that lack the launch token when one is set; add security headers to HTTP responses.

    A refused WebSocket handshake gets an HTTP answer (400 for the Host, 403 for the Origin or
    the token, with the reason as text), as RFC 6455 section 4.2.2 asks; browsers then report
    close code 1006 to the page."""

    def __init__(self, app: ASGIApp, access: Access) -> None:
        self.app = app
        self.access = access

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        access = self.access
        headers = Headers(scope=scope)
        host = headers.get("host", "")
        origin = headers.get("origin")
        refusal: tuple[int, str] | None = None
        from_url = False
        if not access.host_ok(host):
            refusal = 400, f"Host {host[:60]!r} is not this server; open it as http://127.0.0.1:{access.port}/"
        elif origin is not None and (scope["type"] == "websocket" or scope.get("method") not in ("GET", "HEAD")):
            if not access.origin_ok(origin):
                refusal = 403, f"Origin {origin[:60]!r} may not use this server"
        if refusal is None:
            ok, from_url = access.token_ok(scope, headers)
            if not ok:
                refusal = 403, "this workbench needs its token: open the address treeik gui printed (with ?token=...)"
        if refusal is not None:
            await self.refuse(scope, receive, send, *refusal)
            return
        if scope["type"] == "websocket":
            await self.app(scope, receive, send)
            return
        if from_url and scope.get("method") == "GET" and scope.get("path") == "/":
            # the first visit: keep the token in a cookie and take it out of the address bar
            response = RedirectResponse("/", status_code=303, headers={"cache-control": "no-store"})
            response.raw_headers.append((b"set-cookie", access.set_cookie()))
            response.raw_headers.extend(_SECURITY_HEADERS)
            await response(scope, receive, send)
            return
        extra = list(_SECURITY_HEADERS)
        if from_url:
            extra.append((b"set-cookie", access.set_cookie()))

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message["headers"] = list(message.get("headers", [])) + extra
            await send(message)

        await self.app(scope, receive, send_with_headers)

    @staticmethod
    async def refuse(scope: Scope, receive: Receive, send: Send, status: int, reason: str) -> None:
        """Answer ``status`` with ``reason``; a WebSocket handshake without the denial-response
        extension can only be closed (the server then answers 403)."""
        response = PlainTextResponse(
            reason, status_code=status, headers=dict((k.decode(), v.decode()) for k, v in _SECURITY_HEADERS)
        )
        if scope["type"] == "websocket" and "websocket.http.response" not in scope.get("extensions", {}):
            await send({"type": "websocket.close", "code": 1008, "reason": reason[:120]})
            return
        await response(scope, receive, send)

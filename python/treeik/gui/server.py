"""The workbench server: ``treeik gui`` binds the address, builds the app
(``treeik.gui.app``) and serves it with uvicorn until interrupted (docs/gui.md).

The pieces: ``guards`` (Host/Origin checks, the launch token, security headers), ``app``
(routes and the server-wide state), ``session`` (one tab's run and its messages), ``worker``
(engine work through the driver), ``pool`` (the daemon worker threads), ``exports`` (files
the page downloads) and ``protocol`` (limits and the pydantic models of the messages).
"""

from __future__ import annotations

import socket
import sys
import threading
from collections.abc import Iterable
from typing import Any

from treeik.bundled import load_scenario
from treeik.gui import protocol as P
from treeik.gui.app import DEFAULT_IDLE_TIMEOUT, DEFAULT_MAX_RUNS, Workbench, create_app, plotly_js
from treeik.gui.guards import Access, GuardMiddleware, is_loopback, is_wildcard, new_token
from treeik.gui.session import FRAME_INTERVAL, Run, limits, scenario_summary

__all__ = [
    "DEFAULT_IDLE_TIMEOUT",
    "DEFAULT_MAX_RUNS",
    "FRAME_INTERVAL",
    "SHUTDOWN_GRACE",
    "Access",
    "GuardMiddleware",
    "Run",
    "Workbench",
    "create_app",
    "limits",
    "plotly_js",
    "scenario_summary",
    "serve",
    "shown_host",
]

#: Seconds uvicorn waits for open sockets and handlers after SIGINT/SIGTERM before cancelling them.
SHUTDOWN_GRACE = 0.5


def shown_host(host: str, sock: socket.socket) -> str:
    """The address to print for a server bound to ``host``: for a wildcard bind, this machine's
    address on the network (the one a route to the outside would use), else the host itself."""
    if is_wildcard(host):
        family = sock.family
        probe = ("192.0.2.1", 9) if family == socket.AF_INET else ("2001:db8::1", 9)
        try:
            with socket.socket(family, socket.SOCK_DGRAM) as s:
                s.connect(probe)  # UDP: nothing is sent, the kernel only picks the source address
                addr = s.getsockname()[0]
        except OSError:
            addr = socket.gethostname()
        host = addr
    return f"[{host}]" if ":" in host else host


def serve(
    cli_file: str | None = None,
    *,
    host: str = "127.0.0.1",
    port: int = 8000,
    open_browser: bool = True,
    max_runs: int = DEFAULT_MAX_RUNS,
    idle_timeout: float = DEFAULT_IDLE_TIMEOUT,
    allow_hosts: Iterable[str] = (),
) -> None:
    """Listen on ``host:port`` (port 0: any free port), print the address and serve until interrupted.

    Beyond loopback every request needs a per-launch token, printed in the address."""
    import uvicorn

    if cli_file is not None:
        load_scenario(cli_file)  # a malformed file or unknown name is refused (with its line) before anything listens
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
        sock.listen(128)
    except OSError:
        sock.close()
        raise
    port = sock.getsockname()[1]
    token = None if is_loopback(host) else new_token()
    allow = list(allow_hosts)
    app = create_app(cli_file, host=host, port=port, max_runs=max_runs, idle_timeout=idle_timeout, allow_hosts=allow, token=token)
    bench: Workbench = app.state.bench
    access: Access = app.state.access
    url = access.url(shown_host(host, sock))
    config = uvicorn.Config(
        app,
        log_level="warning",
        lifespan="off",
        ws="websockets-sansio",
        ws_max_size=P.MAX_MESSAGE_CHARS * 4 + 1024,
        timeout_graceful_shutdown=SHUTDOWN_GRACE,  # type: ignore[arg-type]  # uvicorn waits with asyncio.wait_for
    )
    server = _server(config, bench)
    print(f"treeik gui: serving on {url}  (Ctrl+C stops)", file=sys.stderr, flush=True)
    if token is not None:
        print(
            f"treeik gui: WARNING: listening on {host}, so the workbench is reachable from the network;\n"
            "  anyone with the address above (its token included) can run work on this machine.\n"
            f"  Host names answered: {', '.join(sorted(access.names))}"
            + (", and this machine's IP addresses" if access.wildcard else "")
            + " (more with --allow-host NAME).",
            file=sys.stderr,
            flush=True,
        )
    if open_browser:
        import webbrowser

        timer = threading.Timer(0.6, webbrowser.open, [url])
        timer.daemon = True
        timer.start()
    try:
        server.run(sockets=[sock])
    finally:
        bench.shutdown()


def _server(config: Any, bench: Workbench) -> Any:
    """uvicorn's server, which also fires every run's cancel token as soon as a signal asks it to stop."""
    import uvicorn

    class Server(uvicorn.Server):
        def handle_exit(self, sig: int, frame: Any) -> None:
            bench.shutdown()  # generations under way end at their next slice; nothing waits for them
            super().handle_exit(sig, frame)

    return Server(config)

"""The workbench server: ``treeik gui`` binds the address, builds the app
(``treeik.gui.app``) and serves it with uvicorn until interrupted (docs/gui.md).

The pieces: ``guards`` (Host/Origin checks, security headers), ``app`` (routes and the
server-wide state), ``session`` (one tab's run and its messages), ``worker`` (engine
work through the driver, in threads), ``exports`` (files the page downloads) and
``protocol`` (limits and the pydantic models of the messages).
"""

from __future__ import annotations

import socket
import sys
import threading

from treeik._core import Scenario
from treeik.gui import protocol as P
from treeik.gui.app import DEFAULT_IDLE_TIMEOUT, DEFAULT_MAX_RUNS, Workbench, create_app, plotly_js
from treeik.gui.guards import GuardMiddleware, allowed_hosts, origin_allowed
from treeik.gui.session import FRAME_INTERVAL, Run, limits, scenario_summary

__all__ = [
    "DEFAULT_IDLE_TIMEOUT",
    "DEFAULT_MAX_RUNS",
    "FRAME_INTERVAL",
    "GuardMiddleware",
    "Run",
    "Workbench",
    "allowed_hosts",
    "create_app",
    "limits",
    "origin_allowed",
    "plotly_js",
    "scenario_summary",
    "serve",
]


def serve(
    cli_file: str | None = None,
    *,
    host: str = "127.0.0.1",
    port: int = 8000,
    open_browser: bool = True,
    max_runs: int = DEFAULT_MAX_RUNS,
    idle_timeout: float = DEFAULT_IDLE_TIMEOUT,
) -> None:
    """Listen on ``host:port`` (port 0: any free port), print the address and serve until interrupted."""
    import uvicorn

    if cli_file is not None:
        Scenario.load(cli_file)  # a malformed file is refused (with its line) before anything listens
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
    app = create_app(cli_file, host=host, port=port, max_runs=max_runs, idle_timeout=idle_timeout)
    shown = "127.0.0.1" if host in ("0.0.0.0", "::", "") else (f"[{host}]" if ":" in host else host)
    url = f"http://{shown}:{port}/"
    config = uvicorn.Config(
        app,
        log_level="warning",
        lifespan="off",
        ws="websockets-sansio",
        ws_max_size=P.MAX_MESSAGE_CHARS * 4 + 1024,
    )
    server = uvicorn.Server(config)
    print(f"treeik gui: serving on {url}  (Ctrl+C stops)", file=sys.stderr, flush=True)
    if open_browser:
        import webbrowser

        threading.Timer(0.6, webbrowser.open, [url]).start()
    server.run(sockets=[sock])

"""The browser workbench: ``treeik gui`` serves a page that loads a scenario, sets the
parameters, evolves live and exports the results (docs/gui.md)."""

from __future__ import annotations

import argparse
import sys


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the ``gui`` subcommand on the CLI's subparsers."""
    g = sub.add_parser("gui", help="open the workbench in the browser")
    g.add_argument(
        "file", nargs="?", metavar="FILE", help="a scenario file to offer besides the bundled ones, or a bundled name to open on"
    )
    g.add_argument("--host", default="127.0.0.1", help="address to listen on (default: 127.0.0.1, this machine only)")
    g.add_argument("--port", type=int, default=8000, help="port to listen on (default: 8000; 0: any free port)")
    g.add_argument(
        "--allow-host",
        action="append",
        default=[],
        metavar="NAME",
        help="also answer to this host name (a Host header), e.g. behind a proxy; repeatable",
    )
    g.add_argument("--no-browser", action="store_true", help="do not open a browser window")
    g.add_argument(
        "--max-runs",
        type=_positive,
        default=None,
        metavar="N",
        help="most simultaneous runs (browser tabs) (default: 16)",
    )
    g.add_argument(
        "--idle-timeout",
        type=_positive,
        default=None,
        metavar="SECONDS",
        help="free a run after this long without activity (default: 1800)",
    )
    g.set_defaults(func=cmd_gui)


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def cmd_gui(args: argparse.Namespace) -> int:
    """Run the workbench server until interrupted."""
    from treeik.gui import server

    if not 0 <= args.port <= 65535:
        print(f"treeik gui: --port must be between 0 and 65535, got {args.port}", file=sys.stderr)
        return 2
    try:
        server.serve(
            args.file,
            host=args.host,
            port=args.port,
            open_browser=not args.no_browser,
            max_runs=args.max_runs or server.DEFAULT_MAX_RUNS,
            idle_timeout=float(args.idle_timeout or server.DEFAULT_IDLE_TIMEOUT),
            allow_hosts=args.allow_host,
        )
    except OSError as e:
        hint = " (is another workbench running? --port 0 picks any free port)" if args.port else ""
        print(f"treeik gui: cannot listen on {args.host}:{args.port}: {e.strerror or e}{hint}", file=sys.stderr)
        return 2
    return 0

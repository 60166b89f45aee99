"""Shared test helpers: a small valid scenario with known line numbers, the
refusals every reader of it must report, and a runner for the ``treeik`` command."""

from __future__ import annotations

import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest


def pytest_configure(config: pytest.Config) -> None:
    """Ctrl+C raises KeyboardInterrupt in this process whatever disposition it inherited: a shell
    starts ``pytest &`` with SIGINT ignored, and a child process inherits an ignored signal but
    not a handler, so the tests that send SIGINT to themselves or to a ``treeik`` they start would
    otherwise wait for an interrupt that never comes."""
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(autouse=True)
def _default_sigint() -> Iterator[None]:
    """Every test starts with Python's own SIGINT handler and leaves it behind, whatever an
    earlier test (or the shell) set."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, signal.default_int_handler)


#: The report's example, compact: 1 width, 2 height, 3 start, 4-7 targets,
#: 8-13 edges, 14-15 obstacles.
BASE = (
    "8\n6\n3 5\n1 1\n5 1\n6 1\n7 5\n"
    "L 4 0 360\nLL 2 0 360\nLR 2 0 360\nR 3 0 360\nRL 4 0 360\nRR 1 0 360\n"
    "1 2 2 2\n2 2 2 4\n"
)

#: The report's exact solution, path -> joint angle.
REPORT_SOLUTION = {"L": 180.0, "LL": 90.0, "LR": 270.0, "R": 90.0, "RL": 90.0, "RR": 0.0}


def with_line(line: int, replacement: str) -> str:
    """``BASE`` with its 1-based ``line`` replaced."""
    lines = BASE.splitlines()
    lines[line - 1] = replacement
    return "\n".join(lines) + "\n"


#: (case, file content, line of the refusal, a fragment of its message).
REFUSALS: list[tuple[str, str | bytes, int, str]] = [
    ("non-number start", with_line(3, "3 x"), 3, 'start y: "x" is not a number'),
    ("non-number edge length", with_line(9, "LL two 0 360"), 9, 'edge length: "two" is not a number'),
    ("non-number obstacle", with_line(15, "1 2 2 y"), 15, 'obstacle y2: "y" is not a number'),
    (
        "edge with 3 fields",
        with_line(9, "LL 2 0"),
        9,
        "edge line (PATH length min max) needs 4 fields, found 3",
    ),
    ("edge with 5 fields", with_line(9, "LL 2 0 360 1"), 9, "needs 4 fields, found 5"),
    ("bad path letters", with_line(9, "LX 2 0 360"), 9, 'edge "LX": path may contain only L and R'),
    (
        "duplicate path",
        with_line(13, "RL 1 0 360"),
        13,
        'edge "RL": duplicate path (first defined on line 12)',
    ),
    ("missing parent", with_line(10, "LRL 2 0 360"), 10, 'its parent edge "LR" is missing'),
    (
        "target after edges",
        BASE.replace("RR 1 0 360\n", "RR 1 0 360\n4 4\n"),
        14,
        "target line after the edge",
    ),
    (
        "obstacle with 3 numbers",
        with_line(15, "1 2 2"),
        15,
        "obstacle line (x1 y1 x2 y2) needs 4 fields, found 3",
    ),
    ("obstacle with 5 numbers", with_line(14, "1 2 2 2 3"), 14, "needs 4 fields, found 5"),
    ("NaN obstacle", with_line(14, "nan 2 2 2"), 14, 'obstacle x1: "nan" is not a finite number'),
    ("infinite length", with_line(9, "LL inf 0 360"), 9, 'edge length: "inf" is not a finite number'),
    ("infinite start", with_line(3, "3 -inf"), 3, "not a finite number"),
    ("NaN limit", with_line(12, "RL 4 NaN 360"), 12, "edge min angle"),
    ("zero length", with_line(11, "R 0 0 360"), 11, 'edge "R": length must be > 0, got 0'),
    ("negative length", with_line(11, "R -1,5 0 360"), 11, "length must be > 0, got -1.5"),
    ("min above max", with_line(12, "RL 4 10 -10"), 12, "min angle 10 is greater than max angle -10"),
    ("too few targets", BASE.replace("7 5\n", ""), 7, "3 target(s) but the tree has 4 leaves"),
    ("too many targets", BASE.replace("7 5\n", "7 5\n7 4\n"), 9, "5 target(s) but the tree has 4 leaves"),
    ("start outside", with_line(3, "9 5"), 3, "start point (9, 5) lies outside the board"),
    ("empty file", "", 1, "empty file"),
    ("comment-only file", "# nothing here\r\n\r\n   # still nothing\n\t\n", 1, "empty file"),
    ("non-text data line", BASE.encode() + b"1 1 2 \xb3\n", 16, "not valid UTF-8"),
]


@pytest.fixture
def write(tmp_path: Path) -> Callable[[str, str | bytes], Path]:
    """A function writing text or bytes to a file in ``tmp_path`` and returning its path."""

    def _write(name: str, content: str | bytes) -> Path:
        p = tmp_path / name
        p.write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
        return p

    return _write


@pytest.fixture
def cli(tmp_path: Path) -> Callable[..., subprocess.CompletedProcess[str]]:
    """A function running ``treeik ARGS...`` in a fresh process (in ``tmp_path``)."""

    def _run(*args: str | Path, timeout: float = 120) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "treeik.cli", *map(str, args)],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            timeout=timeout,
        )

    return _run


@pytest.fixture
def client() -> Iterator[Any]:
    """The workbench's app on FastAPI's TestClient (gui_client.py's BASE)."""
    from fastapi.testclient import TestClient
    from gui_client import BASE
    from treeik.gui.server import create_app

    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        yield c


@pytest.fixture
def sock(client: Any) -> Iterator[Any]:
    """A WebSocket session on ``client`` (a gui_client.Socket), past its hello."""
    from gui_client import ORIGIN, WS, Socket
    from treeik.gui import protocol as P

    with client.websocket_connect(WS, headers=ORIGIN) as ws:
        s = Socket(ws)
        hello = s.recv()
        assert hello["type"] == "hello" and hello["limits"]["max_upload_bytes"] == P.MAX_UPLOAD_BYTES
        yield s

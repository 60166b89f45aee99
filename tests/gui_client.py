"""The workbench server in a test: an app on FastAPI's TestClient, a WebSocket session with
helpers to wait for a message type, for test_gui_api*.py and test_gui_track.py (the fixtures
``client`` and ``sock`` that open them are in conftest.py)."""

from __future__ import annotations

import json
from typing import Any

BASE = "http://127.0.0.1:8000"
ORIGIN = {"origin": BASE}
WS = "ws://127.0.0.1:8000/ws"


class Socket:
    """A WebSocket session with helpers to wait for a message type."""

    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.seen: list[dict[str, Any]] = []

    def send(self, kind: str, **fields: Any) -> None:
        self.ws.send_text(json.dumps({"type": kind, **fields}))

    def recv(self) -> dict[str, Any]:
        msg = self.ws.receive_json()
        self.seen.append(msg)
        return msg

    def until(self, kind: str, limit: int = 100_000, **match: Any) -> dict[str, Any]:
        """The next message of ``kind`` (with the given field values); an unexpected error fails."""
        for _ in range(limit):
            msg = self.recv()
            if msg["type"] == "error" and kind != "error":
                raise AssertionError(f"unexpected error: {msg}")
            if msg["type"] == kind and all(msg.get(k) == v for k, v in match.items()):
                return msg
        raise AssertionError(f"no {kind} message in {limit}")

    #: Message types a streaming session sends on its own (skipped while waiting for an error).
    STREAMING: tuple[str, ...] = ("frame", "state")

    def error(self) -> dict[str, Any]:
        """The next error message, skipping the frames and states of a streaming run."""
        while (msg := self.recv())["type"] in self.STREAMING:
            pass
        assert msg["type"] == "error", msg
        assert isinstance(msg["message"], str) and msg["message"]
        return msg

    def usable(self) -> None:
        """The socket still answers: a ping gets its pong."""
        self.send("ping", id="alive")
        assert self.until("pong")["id"] == "alive"

    def load(self, name: str = "report-example", **fields: Any) -> tuple[dict[str, Any], dict[str, Any]]:
        self.send("load", scenario={"source": "bundled", "name": name}, **fields)
        loaded = self.until("loaded")
        frame = self.until("frame")
        return loaded, frame

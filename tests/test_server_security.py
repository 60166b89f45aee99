"""Nobody gets in, and no message kills a run: hostile WebSocket messages (fuzzed)
are answered with an error while the socket stays usable; the Origin and Host
checks stop cross-site WebSocket hijacking and DNS rebinding; the server binds
to localhost by default; no path from the browser reaches the filesystem; and
schemathesis finds no 5xx or schema violation in the HTTP API."""

from __future__ import annotations

import argparse
import inspect
import json
import socket
import sys
from collections.abc import Iterator
from typing import Any

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.checks import positive_data_acceptance
from starlette.testclient import WebSocketDenialResponse
from treeik.gui import protocol as P
from treeik.gui import server
from treeik.gui.server import create_app

pytestmark = pytest.mark.timeout(180)

BASE = "http://127.0.0.1:8000"
WS = "ws://127.0.0.1:8000/ws"
ORIGIN = {"origin": BASE}
#: The types the server may send (docs/gui.md): the run view's, the Edit mode's and Track mode's.
SERVER_TYPES = {"hello", "loaded", "frame", "state", "replay", "export", "error", "closed", "pong"} | {
    "editor_opened",
    "editor_checked",
    "editor_solved",
    "track_motions",
    "track_loaded",
    "track_frame",
    "track_state",
}
#: Every message type a client may send, from the one registry (create_app registers the Edit
#: and Track modes' types): a mode's new message is fuzzed without touching this file.
CLIENT_TYPES = list(P.CLIENT_TYPES)
#: Every field any registered message has (and a few it has not), for the fuzzed messages' keys.
FIELDS = sorted({f for model in P.MESSAGES.values() for f in model.model_fields} - {"type"})


class Session:
    """One WebSocket: send anything, then read until the ping sent after it is answered."""

    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.pings = 0
        assert ws.receive_json()["type"] == "hello"

    def exchange(self, text: str) -> list[dict[str, Any]]:
        """Send ``text``, then a ping; every message up to the pong, which must come."""
        self.ws.send_text(text)
        self.pings += 1
        tag = f"p{self.pings}"
        self.ws.send_text(json.dumps({"type": "ping", "id": tag}))
        out = []
        while True:
            msg = self.ws.receive_json()
            assert isinstance(msg, dict) and msg.get("type") in SERVER_TYPES, msg
            if msg["type"] == "error":
                assert isinstance(msg["message"], str) and msg["message"]
            if msg["type"] == "pong" and msg.get("id") == tag:
                return out
            out.append(msg)

    def settle(self) -> None:
        """Stop anything a fuzzed message started, so the next example starts idle."""
        self.exchange(json.dumps({"type": "stop"}))


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        yield c


# ------------------------------------------------------------- fuzzed messages

scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=False)
    | st.text(max_size=10)
    | st.sampled_from(["report-example", "bundled", "upload", "cli", "../../etc/passwd", "statistics-csv"])
)
values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
field_names = st.sampled_from(FIELDS) | st.text(max_size=6)
messages = st.fixed_dictionaries(
    {"type": st.sampled_from(CLIENT_TYPES) | st.text(max_size=6) | values},
    optional={"_": st.dictionaries(field_names, values, max_size=4)},
).map(lambda m: {"type": m["type"], **m.get("_", {})})

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))


@FUZZ
@given(st.one_of(messages.map(json.dumps), st.text(max_size=40), values.map(json.dumps)))
def test_fuzzed_messages_before_load_are_answered(client: TestClient, text: str) -> None:
    with client.websocket_connect(WS, headers=ORIGIN) as ws:
        s = Session(ws)
        s.exchange(text)
        s.settle()


@pytest.fixture(scope="module")
def loaded(client: TestClient) -> Iterator[Session]:
    with client.websocket_connect(WS, headers=ORIGIN) as ws:
        s = Session(ws)
        load = {
            "type": "load",
            "scenario": {"source": "bundled", "name": "report-example"},
            "params": {"population": 20, "tournament": 4},
            "visible": 5,
        }
        got = s.exchange(json.dumps(load))
        assert any(m["type"] == "loaded" for m in got), got
        yield s


@FUZZ
@given(messages.filter(lambda m: m["type"] not in ("load", "configure")).map(json.dumps))
def test_fuzzed_messages_to_a_loaded_run_are_answered(loaded: Session, text: str) -> None:
    loaded.exchange(text)
    loaded.settle()
    # The run survives: it still steps.
    got = loaded.exchange(json.dumps({"type": "step"}))
    assert any(m["type"] == "frame" for m in got), got


BOUNDS = [
    ({"type": "evolve", "generations": 0}, "generations"),
    ({"type": "evolve", "generations": -1}, "generations"),
    ({"type": "evolve", "generations": P.MAX_GENERATIONS + 1 if hasattr(P, "MAX_GENERATIONS") else 10**7}, "generations"),
    ({"type": "evolve", "generations": "10"}, "generations"),
    ({"type": "evolve", "generations": 1.5}, "generations"),
    ({"type": "evolve", "generations": True}, "generations"),
    ({"type": "speed", "generations_per_frame": 0}, "generations_per_frame"),
    ({"type": "speed", "generations_per_frame": 10**6}, "generations_per_frame"),
    ({"type": "configure", "params": {"population": 1}}, "population"),
    ({"type": "configure", "params": {"population": 10**9}}, "population"),
    ({"type": "configure", "params": {"tournament": 10**6}}, "tournament"),
    ({"type": "configure", "params": {"threads": 0}}, None),
    ({"type": "configure", "visible": 0}, "visible"),
    ({"type": "configure", "visible": 10**6}, "visible"),
    ({"type": "configure", "seed": -1}, "seed"),
    ({"type": "configure", "seed": 2**64}, "seed"),
    ({"type": "replay", "generation": -5}, None),
    ({"type": "export", "what": "../../etc/passwd"}, "what"),
]


@pytest.mark.parametrize(("msg", "field"), BOUNDS, ids=[json.dumps(b[0])[:60] for b in BOUNDS])
def test_out_of_bounds_values_are_refused(loaded: Session, msg: dict[str, Any], field: str | None) -> None:
    got = loaded.exchange(json.dumps(msg))
    errors = [m for m in got if m["type"] == "error"]
    assert errors, got
    if field is not None:
        assert errors[0].get("field") == field or field in errors[0]["message"], errors[0]


def test_oversized_message_is_answered_or_closed_cleanly(client: TestClient) -> None:
    with client.websocket_connect(WS, headers=ORIGIN) as ws:
        s = Session(ws)
        got = s.exchange(
            json.dumps(
                {
                    "type": "load",
                    "scenario": {"source": "upload", "name": "big.txt", "text": "# " + "x" * (P.MAX_UPLOAD_BYTES + 10)},
                }
            )
        )
        assert any(m["type"] == "error" for m in got), got


# ------------------------------------------------------------- no path reaches the filesystem


@pytest.fixture
def opened() -> Iterator[list[str]]:
    """Paths the process opens while the test runs (a sys audit hook; hooks cannot be removed, so it
    records only while armed)."""
    record: list[str] = []
    state = {"on": True}

    def hook(event: str, args: tuple[Any, ...]) -> None:
        if state["on"] and event == "open" and isinstance(args[0], str | bytes):
            record.append(str(args[0]))

    sys.addaudithook(hook)
    yield record
    state["on"] = False


HOSTILE_SCENARIOS = [
    {"source": "bundled", "name": "../../../../etc/passwd"},
    {"source": "bundled", "name": "/etc/passwd"},
    {"source": "bundled", "name": "report-example/../../../../etc/passwd"},
    {"source": "file", "path": "/etc/passwd"},
    {"source": "cli"},
    {"source": "cli", "name": "/etc/passwd"},
    {"source": "upload", "name": "/etc/passwd"},
    {"source": "upload", "name": "/etc/passwd", "path": "/etc/passwd"},
]


@pytest.mark.parametrize("ref", HOSTILE_SCENARIOS, ids=[json.dumps(r) for r in HOSTILE_SCENARIOS])
def test_browser_paths_never_reach_the_filesystem(client: TestClient, opened: list[str], ref: dict[str, Any]) -> None:
    with client.websocket_connect(WS, headers=ORIGIN) as ws:
        got = Session(ws).exchange(json.dumps({"type": "load", "scenario": ref}))
    assert any(m["type"] == "error" for m in got), got
    assert not [p for p in opened if "passwd" in p]


def test_upload_name_is_only_a_label(client: TestClient, opened: list[str]) -> None:
    text = "8\n6\n3 5\n1 1\nL 4 0 360\n"
    with client.websocket_connect(WS, headers=ORIGIN) as ws:
        got = Session(ws).exchange(
            json.dumps({"type": "load", "scenario": {"source": "upload", "name": "../../etc/passwd", "text": text}})
        )
    loaded = [m for m in got if m["type"] == "loaded"]
    assert loaded and "/" not in loaded[0]["scenario"]["label"]
    r = client.post("/api/scenarios/parse", params={"name": "/etc/passwd"}, content=b"garbage\n", headers=ORIGIN)
    assert r.status_code == 422 and r.json()["error"]["message"].startswith("passwd:1:")
    assert not [p for p in opened if "passwd" in p]


# ------------------------------------------------------------- Origin, Host, binding


@pytest.mark.parametrize(
    ("headers", "why"),
    [
        ({"origin": "http://evil.example"}, "cross-site WebSocket hijacking"),
        ({"origin": "http://127.0.0.1:8000.evil.example"}, "look-alike origin"),
        ({"origin": "null"}, "sandboxed page"),
        ({"origin": "http://127.0.0.1:9999"}, "another local port"),
        ({"host": "evil.example:8000", "origin": "http://evil.example:8000"}, "DNS rebinding"),
        ({"host": "evil.example:8000"}, "DNS rebinding without an origin"),
    ],
)
def test_foreign_websocket_handshakes_are_refused(client: TestClient, headers: dict[str, str], why: str) -> None:
    # refused with an HTTP answer before the handshake completes (RFC 6455 4.2.2): 400 for the Host, 403 for the Origin
    with pytest.raises(WebSocketDenialResponse) as info:
        with client.websocket_connect(WS, headers=headers) as ws:
            ws.receive_json()
    assert info.value.status_code == (400 if "host" in headers else 403), why


def test_wildcard_bind_still_checks_the_host_and_requires_origin_to_match() -> None:
    own = socket.gethostname().lower()
    with TestClient(create_app(host="0.0.0.0", port=8000), base_url=f"http://{own}:8000") as c:
        # DNS rebinding on a wildcard bind: a foreign name (or an address not on this machine) is refused
        for host in ("evil.example:8000", "192.0.2.7:8000"):
            with pytest.raises(WebSocketDenialResponse) as denied:
                with c.websocket_connect(f"ws://{host}/ws", headers={"host": host, "origin": f"http://{host}"}) as ws:
                    ws.receive_json()
            assert denied.value.status_code == 400, host
        with pytest.raises(WebSocketDenialResponse) as info:
            with c.websocket_connect(f"ws://{own}:8000/ws", headers={"origin": "http://evil.example"}) as ws:
                ws.receive_json()
        assert info.value.status_code == 403
        for name in (own, "127.0.0.1"):  # the machine's own name, and any of its addresses
            with c.websocket_connect(f"ws://{name}:8000/ws", headers={"origin": f"http://{name}:8000"}) as ws:
                assert ws.receive_json()["type"] == "hello"


def test_foreign_origin_cannot_post(client: TestClient) -> None:
    r = client.post("/api/scenarios/parse", content=b"8\n", headers={"origin": "http://evil.example"})
    assert r.status_code == 403


def test_binds_to_localhost_by_default() -> None:
    assert inspect.signature(server.serve).parameters["host"].default == "127.0.0.1"
    from treeik import cli

    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert sub.choices["gui"].parse_args([]).host == "127.0.0.1"


# ------------------------------------------------------------- schemathesis on the HTTP API

_schema_app = create_app(host="127.0.0.1", port=80)  # port 80: the bare "localhost" Host is the server's own
schema = schemathesis.openapi.from_asgi("/openapi.json", _schema_app, headers={"host": "localhost"})


@schema.parametrize()
@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
def test_http_api_conforms_to_its_openapi(case: schemathesis.Case) -> None:
    response = case.call(headers={"host": "localhost"})
    assert response.status_code < 500, response.text
    # A schema-valid string need not be a valid scenario: 422 with its line is the right answer.
    case.validate_response(response, excluded_checks=[positive_data_acceptance])


def test_the_fuzzed_types_are_every_registered_type() -> None:
    # the Edit and Track modes' messages are fuzzed too: they come from the same registry
    assert {"editor_open", "editor_check", "track_load", "track_drag"} <= set(CLIENT_TYPES)
    assert CLIENT_TYPES == list(P.MESSAGES) and len(CLIENT_TYPES) == len(set(CLIENT_TYPES))

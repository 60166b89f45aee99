"""The workbench server's protocol under bad input and load (docs/gui.md): bad messages (answered
with an error, the socket stays usable), upload bounds, independent tabs, the run cap, the idle
timeout, the command line and the message registry."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from gui_client import BASE, ORIGIN, WS, Socket
from starlette.websockets import WebSocketDisconnect
from treeik import cli
from treeik.generate import breadth_first_tree
from treeik.gui import protocol as P
from treeik.gui.server import create_app

pytestmark = pytest.mark.timeout(120)

BROKEN = "8\n6\n3 5\n1 1\nL 4 0 360\nLX 2 0 360\n"  # line 6: a path with a letter other than L and R


# ---------------------------------------------------------------- bad messages
BAD_BEFORE_LOAD: list[tuple[str, str | None]] = [
    ('{"type": "load", ', None),
    ("[1, 2]", None),
    ('"load"', None),
    ('{"kind": "load"}', "type"),
    ('{"type": 3}', "type"),
    ('{"type": "launch"}', "type"),
    ('{"type": "step"}', None),
    ('{"type": "evolve", "generations": 5}', None),
    ('{"type": "export", "what": "config"}', None),
    ('{"type": "configure", "params": {}}', None),
    ('{"type": "replay", "generation": 0}', None),
    ('{"type": "load"}', "scenario"),
    ('{"type": "load", "scenario": "report-example"}', "scenario"),
    ('{"type": "load", "scenario": {"source": "disk", "name": "/etc/passwd"}}', "scenario.source"),
    ('{"type": "load", "scenario": {"source": "bundled", "name": "../../etc/passwd"}}', "scenario.name"),
    ('{"type": "load", "scenario": {"source": "cli"}}', "scenario.source"),
    ('{"type": "load", "scenario": {"source": "upload"}}', "scenario.text"),
    ('{"type": "speed"}', "generations_per_frame"),
    ('{"type": "speed", "generations_per_frame": 0}', "generations_per_frame"),
    ('{"type": "speed", "generations_per_frame": 1001}', "generations_per_frame"),
    ('{"type": "speed", "generations_per_frame": "fast"}', "generations_per_frame"),
    ('{"type": "speed", "generations_per_frame": true}', "generations_per_frame"),
    ('{"type": "ping", "id": {"a": 1}}', "id"),
]


@pytest.mark.parametrize(("text", "field"), BAD_BEFORE_LOAD)
def test_bad_message_before_load_is_answered_and_the_socket_stays_usable(sock: Socket, text: str, field: str | None) -> None:
    sock.ws.send_text(text)
    err = sock.error()
    if field is not None:
        assert err.get("field") == field, err
    sock.usable()
    sock.load()  # and it can still run


def _load(scenario: str = "report-example", **fields: Any) -> str:
    return json.dumps({"type": "load", "scenario": {"source": "bundled", "name": scenario}, **fields})


BAD_AFTER_LOAD: list[tuple[str, str | None]] = [
    ('{"type": "evolve"}', "generations"),
    ('{"type": "evolve", "generations": 0}', "generations"),
    ('{"type": "evolve", "generations": -3}', "generations"),
    ('{"type": "evolve", "generations": 2.5}', "generations"),
    (f'{{"type": "evolve", "generations": {P.MAX_GENERATIONS + 1}}}', "generations"),
    ('{"type": "evolve", "generations": "10"}', "generations"),
    ('{"type": "evolve", "generations": NaN}', "generations"),
    ('{"type": "replay"}', "generation"),
    ('{"type": "replay", "generation": -1}', "generation"),
    ('{"type": "replay", "generation": 99}', "generation"),
    ('{"type": "export"}', "what"),
    ('{"type": "export", "what": "passwords"}', "what"),
    ('{"type": "export", "what": "board-svg", "generation": 50}', "generation"),
    (_load(params={"population": 0}), "params.population"),
    (_load(params={"population": 10**9}), "params.population"),
    (_load(params={"population": "500"}), "params.population"),
    (_load(params={"population": True}), "params.population"),
    (_load(params={"mutation_chance": 1.5}), "params.mutation_chance"),
    (_load(params={"mutation_chance": 1e400}), "params.mutation_chance"),
    (_load(params={"mutation": "teleport"}), "params.mutation"),
    (_load(params={"crossover": None}), "params.crossover"),
    (_load(params={"walls": "yes"}), "params.walls"),
    (_load(params={"crossover_paths": ["LX"]}), "params.crossover_paths"),
    (_load(params={"threads": 64}), "params.threads"),
    (_load(params=[500]), "params"),
    (_load(seed=-1), "seed"),
    (_load(seed=2**64), "seed"),
    (_load(seed="12a"), "seed"),
    (_load(seed=1.5), "seed"),
    (_load(visible=0), "visible"),
    (_load(visible=P.MAX_VISIBLE + 1), "visible"),
    ('{"type": "configure", "params": {"tournament": 0}}', "params.tournament"),
    ('{"type": "configure", "seed": "x"}', "seed"),
]


@pytest.mark.parametrize(("text", "field"), BAD_AFTER_LOAD)
def test_bad_message_after_load_is_answered_and_the_run_survives(sock: Socket, text: str, field: str | None) -> None:
    sock.load(seed=77)
    sock.send("step")
    assert sock.until("frame")["generation"] == 1
    sock.ws.send_text(text)
    err = sock.error()
    assert err.get("field") == field, err
    assert err.get("request") == json.loads(text)["type"], err  # the refused message's type is named
    sock.usable()
    sock.send("step")  # the run is untouched by the refused message
    assert sock.until("frame")["generation"] == 2


def test_binary_and_oversized_messages(sock: Socket) -> None:
    sock.ws.send_bytes(b'{"type": "ping"}')
    assert "binary" in sock.error()["message"]
    sock.ws.send_text('{"type": "ping", "pad": "' + "x" * P.MAX_MESSAGE_CHARS + '"}')
    assert "limit" in sock.error()["message"]
    sock.usable()


def test_uploads_are_bounded_and_broken_ones_report_their_line(sock: Socket) -> None:
    sock.send("load", scenario={"source": "upload", "name": "broken.txt", "text": BROKEN})
    err = sock.error()
    assert err["request"] == "load" and err["line"] == 6 and err["message"].startswith("broken.txt:6:")
    big = "#" * (P.MAX_UPLOAD_BYTES + 1)
    sock.send("load", scenario={"source": "upload", "name": "big.txt", "text": big})
    assert sock.error()["field"] == "scenario.text"
    sock.send("load", scenario={"source": "upload", "name": "wide.txt", "text": breadth_first_tree(P.MAX_EDGES + 1)})
    assert "at most" in sock.error()["message"]
    sock.send(
        "load",
        scenario={"source": "upload", "name": "long.txt", "text": breadth_first_tree(300)},
        params={"population": P.MAX_POPULATION},
    )
    assert sock.error()["field"] == "params.population"  # 20000 x 300 angles is over the limit
    sock.send("load", scenario={"source": "upload", "name": "long.txt", "text": breadth_first_tree(300)}, visible=200)
    assert sock.error()["field"] == "visible"  # 200 x 300 segments per frame is over the limit
    sock.usable()


def test_engine_config_errors_are_answered(sock: Socket) -> None:
    sock.send(
        "load",
        scenario={"source": "bundled", "name": "report-example"},
        params={"crossover_paths": ["RRRRRRRR"]},
    )
    err = sock.error()
    assert err["request"] == "load"
    sock.usable()


# ---------------------------------------------------------------- runs: independence, cap, freeing
def test_tabs_are_independent_runs(client: TestClient) -> None:
    with (
        client.websocket_connect(WS, headers=ORIGIN) as a,
        client.websocket_connect(WS, headers=ORIGIN) as b,
    ):
        sa, sb = Socket(a), Socket(b)
        sa.until("hello")
        sb.until("hello")
        sa.load("report-example")
        sb.load("narrow-passage")
        for _ in range(3):
            sa.send("step")
            sa.until("frame")
        sb.send("export", what="statistics-json")
        doc = json.loads(sb.until("export")["text"])
        assert len(doc["statistics"]) == 1 and doc["scenario"] == "narrow-passage"
        assert len(client.app.state.bench.runs) == 2  # type: ignore[attr-defined]
    _wait_until(lambda: not client.app.state.bench.runs)  # type: ignore[attr-defined]


def _wait_until(cond: Any, seconds: float = 10.0) -> None:
    end = time.monotonic() + seconds
    while not cond():
        assert time.monotonic() < end, "condition not reached"
        time.sleep(0.02)


def test_closing_a_running_socket_frees_the_run(client: TestClient) -> None:
    bench = client.app.state.bench  # type: ignore[attr-defined]
    with client.websocket_connect(WS, headers=ORIGIN) as ws:
        s = Socket(ws)
        s.until("hello")
        s.load()
        s.send("evolve", generations=P.MAX_GENERATIONS, continue_after_exact=True)
        s.until("frame", generation=1)
        assert len(bench.runs) == 1
    _wait_until(lambda: not bench.runs)


def test_run_cap() -> None:
    with TestClient(create_app(max_runs=1), base_url=BASE) as c:
        with c.websocket_connect(WS, headers=ORIGIN) as first:
            assert first.receive_json()["type"] == "hello"
            with c.websocket_connect(WS, headers=ORIGIN) as second:
                msg = second.receive_json()
                assert msg["type"] == "error" and "too many runs" in msg["message"]
                with pytest.raises(WebSocketDisconnect) as e:
                    second.receive_json()
                assert e.value.code == 1013
            first.send_text('{"type": "ping"}')
            assert first.receive_json()["type"] == "pong"
        _wait_until(lambda: not c.app.state.bench.runs)  # type: ignore[attr-defined]
        with c.websocket_connect(WS, headers=ORIGIN) as again:  # the freed slot is usable again
            assert again.receive_json()["type"] == "hello"


def test_idle_timeout_frees_the_run() -> None:
    with TestClient(create_app(idle_timeout=0.3), base_url=BASE) as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            assert ws.receive_json()["type"] == "hello"
            assert ws.receive_json() == {"type": "closed", "reason": "idle"}
            with pytest.raises(WebSocketDisconnect) as e:
                ws.receive_json()
            assert e.value.code == 1001
        _wait_until(lambda: not c.app.state.bench.runs)  # type: ignore[attr-defined]


# ---------------------------------------------------------------- the command line
def test_cli_refuses_a_broken_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "broken.txt"
    f.write_text(BROKEN)
    assert cli.main(["gui", str(f), "--no-browser", "--port", "0"]) == 2
    assert f"{f}:6:" in capsys.readouterr().err


def test_cli_refuses_bad_ports(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["gui", "--no-browser", "--port", "70000"]) == 2
    assert "--port" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        cli.main(["gui", "--no-browser", "--max-runs", "0"])
    assert e.value.code == 2


def test_cli_reports_a_port_in_use(capsys: pytest.CaptureFixture[str]) -> None:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        assert cli.main(["gui", "--no-browser", "--port", str(port)]) == 2
    assert "cannot listen" in capsys.readouterr().err


def test_messages_during_a_streaming_run_never_race_the_engine(sock: Socket) -> None:
    # every handler answers from cached figures while a worker thread steps the engine
    sock.load("deep-tree", params={"population": 2000}, seed=1)
    sock.send("evolve", generations=P.MAX_GENERATIONS, continue_after_exact=True)
    sock.until("state", state="running")
    for i in range(40):
        sock.send("speed", generations_per_frame=1 + i % 3)
        sock.send("export", what="config")
        sock.send("replay", generation=0)
    answers = {"state": 0, "export": 0, "replay": 0}
    while sum(answers.values()) < 120:
        msg = sock.recv()
        assert msg["type"] != "error" or "no longer kept" in msg["message"], msg
        if msg["type"] in answers:
            answers[msg["type"]] += 1
    assert answers == {"state": 40, "export": 40, "replay": 40}
    sock.send("stop")
    sock.until("state", state="idle")


def test_the_message_registry_names_each_type_by_its_model_and_refuses_a_second_claim() -> None:
    from typing import Literal

    assert all(P.message_type(model) == kind for kind, model in P.MESSAGES.items())
    assert P.CLIENT_TYPES == tuple(P.MESSAGES)

    class Other(P._Message):
        type: Literal["ping"]

    with pytest.raises(TypeError, match="already registered"):
        P.register([Other])
    with pytest.raises(TypeError, match="accepts type 'ping'"):
        P.register({"pong": Other})

    class Untyped(P._Message):
        kind: str

    with pytest.raises(TypeError, match="needs a field type"):
        P.register([Untyped])
    assert P.MESSAGES["ping"] is P.Ping

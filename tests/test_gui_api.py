"""The workbench server's HTTP API and WebSocket protocol (docs/gui.md), through FastAPI's TestClient:
every message type, bad messages (answered with an error, the socket stays usable), Host and Origin
checks, upload limits, the run cap, the idle timeout and replay memory bounds."""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import treeik
from fastapi.testclient import TestClient
from starlette.testclient import WebSocketDenialResponse
from starlette.websockets import WebSocketDisconnect
from treeik import cli, schema
from treeik.bundled import bundled_path
from treeik.gui import protocol as P
from treeik.gui.server import create_app
from treeik.solution import parse_solution

pytestmark = pytest.mark.timeout(120)

BASE = "http://127.0.0.1:8000"
ORIGIN = {"origin": BASE}
WS = "ws://127.0.0.1:8000/ws"
BROKEN = "8\n6\n3 5\n1 1\nL 4 0 360\nLX 2 0 360\n"  # line 6: a path with a letter other than L and R


def tree(edges: int) -> str:
    """A scenario text: the first ``edges`` edge paths of a full binary tree, breadth first."""
    paths = ["L", "R"]
    i = 0
    while len(paths) < edges:
        paths += [paths[i] + "L", paths[i] + "R"]
        i += 1
    paths = paths[:edges]
    inner = {p[:-1] for p in paths}
    leaves = sum(p not in inner for p in paths)
    lines = ["1000", "1000", "500 500"] + ["500 600"] * leaves + [f"{p} 1 -10 10" for p in paths]
    return "\n".join(lines) + "\n"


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


@pytest.fixture
def client() -> Iterator[TestClient]:
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        yield c


@pytest.fixture
def sock(client: TestClient) -> Iterator[Socket]:
    with client.websocket_connect(WS, headers=ORIGIN) as ws:
        s = Socket(ws)
        hello = s.recv()
        assert hello["type"] == "hello" and hello["limits"]["max_upload_bytes"] == P.MAX_UPLOAD_BYTES
        yield s


# ---------------------------------------------------------------- HTTP
def test_page_static_files_and_security_headers(client: TestClient) -> None:
    r = client.get("/")
    assert r.status_code == 200 and '<canvas id="board"' in r.text
    assert "frame-ancestors 'none'" in r.headers["content-security-policy"]
    assert r.headers["x-content-type-options"] == "nosniff"
    assert client.get("/static/app.js").status_code == 200
    js = client.get("/vendor/plotly.min.js")
    assert js.status_code == 200 and "plotly.js" in js.text[:200]
    assert client.get("/static/../server.py").status_code == 404


def test_scenarios_lists_the_bundled_ones(client: TestClient) -> None:
    doc = client.get("/api/scenarios").json()
    names = [s["name"] for s in doc["scenarios"] if s["source"] == "bundled"]
    assert names == treeik.bundled_scenarios()
    assert doc["default"] == {"source": "bundled", "name": "report-example"}


def test_scenarios_include_the_command_line_file(tmp_path: Path) -> None:
    f = tmp_path / "mine.txt"
    f.write_text(bundled_path("narrow-passage").read_text())
    with TestClient(create_app(str(f)), base_url=BASE) as c:
        doc = c.get("/api/scenarios").json()
        assert doc["default"] == {"source": "cli", "name": "mine.txt"}
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            s = Socket(ws)
            s.send("load", scenario={"source": "cli"})
            loaded = s.until("loaded")
            assert loaded["scenario"]["label"] == "mine.txt"
            assert loaded["scenario"]["dof"] == treeik.load_scenario("narrow-passage").dof


def test_a_bundled_name_on_the_command_line_opens_that_scenario() -> None:
    with TestClient(create_app("deep-tree"), base_url=BASE) as c:
        doc = c.get("/api/scenarios").json()
        assert doc["default"] == {"source": "bundled", "name": "deep-tree"}
        assert not [s for s in doc["scenarios"] if s["source"] == "cli"]


def test_defaults_come_from_the_parameter_table(client: TestClient) -> None:
    doc = client.get("/api/defaults").json()
    rows = {p["name"]: p for p in doc["params"]}
    offered = [p.name for p in schema.parameters() if p.name not in P.HIDDEN]
    assert list(rows) == ["preset", *offered]  # the table's order, nothing added but the preset
    assert doc["default_preset"] == schema.DEFAULT_PRESET
    for p in schema.parameters():
        if p.name in P.HIDDEN:
            continue
        row = rows[p.name]
        assert row["type"] == p.type and row["help"] == p.help and row["defaults"] == dict(p.defaults)
        assert row["default"] == p.default(schema.DEFAULT_PRESET)
        assert row["minimum"] == p.minimum and row["exclusive_minimum"] == p.exclusive_minimum
        assert row["maximum"] == (min(p.maximum, P.CAPS[p.name]) if p.name in P.CAPS else p.maximum)
    assert sorted(doc["presets"]) == sorted(x["name"] for x in schema.presets())
    assert doc["names"]["mutations"] == list(treeik.MUTATIONS)
    assert doc["names"]["crossovers"] == list(treeik.CROSSOVERS)
    assert doc["names"]["objectives"] == list(treeik.OBJECTIVES)
    assert doc["view"]["visible"] == 50
    for name, values in doc["presets"].items():  # every preset's values pass the protocol's own checks
        assert values == {k: v for k, v in schema.preset_defaults(name).items() if k in offered}
        P.check_params({"preset": name, **values})


def test_parse_accepts_a_good_file(client: TestClient) -> None:
    text = bundled_path("report-example").read_bytes()
    r = client.post("/api/scenarios/parse?name=report.txt", content=text, headers={"content-type": "text/plain"})
    assert r.status_code == 200
    doc = r.json()
    assert doc["ok"] and doc["scenario"]["dof"] == 6 and len(doc["scenario"]["targets"]) == 4


def test_parse_reports_the_line_and_never_uses_the_name_as_a_path(client: TestClient) -> None:
    r = client.post("/api/scenarios/parse?name=../../etc/broken.txt", content=BROKEN.encode())
    assert r.status_code == 422
    err = r.json()["error"]
    assert err["line"] == 6
    assert err["message"].startswith("broken.txt:6:")


def test_parse_refuses_oversized_uploads(client: TestClient) -> None:
    big = b"# " + b"x" * P.MAX_UPLOAD_BYTES + b"\n"
    r = client.post("/api/scenarios/parse", content=big)
    assert r.status_code == 413 and "limit" in r.json()["error"]["message"]

    def chunks() -> Iterator[bytes]:  # no Content-Length: the stream is cut at the limit
        for _ in range(P.MAX_UPLOAD_BYTES // 65536 + 2):
            yield b"#" * 65536

    r = client.post("/api/scenarios/parse", content=chunks())
    assert r.status_code == 413


# ---------------------------------------------------------------- Host and Origin
@pytest.mark.parametrize("host", ["evil.example", "evil.example:8000", "127.0.0.1:9999", "localhost.evil.example:8000"])
def test_foreign_host_header_is_refused(client: TestClient, host: str) -> None:
    r = client.get("/api/scenarios", headers={"host": host})
    assert r.status_code == 400
    with pytest.raises(WebSocketDenialResponse) as e:  # refused before the handshake completes (docs/gui.md)
        with client.websocket_connect(WS, headers={"host": host}):
            pass
    assert e.value.status_code == 400 and "is not this server" in e.value.text


@pytest.mark.parametrize("host", ["127.0.0.1:8000", "localhost:8000", "[::1]:8000"])
def test_own_host_forms_are_accepted(client: TestClient, host: str) -> None:
    assert client.get("/api/scenarios", headers={"host": host}).status_code == 200


@pytest.mark.parametrize("origin", ["http://evil.example", "http://127.0.0.1:9999", "null", "file://", "ws://x"])
def test_foreign_origin_is_refused(client: TestClient, origin: str) -> None:
    with pytest.raises(WebSocketDenialResponse) as e:
        with client.websocket_connect(WS, headers={"origin": origin}):
            pass
    assert e.value.status_code == 403 and "may not use this server" in e.value.text
    r = client.post("/api/scenarios/parse", content=BROKEN.encode(), headers={"origin": origin})
    assert r.status_code == 403


def test_own_origin_forms_are_accepted(client: TestClient) -> None:
    for origin in ("http://localhost:8000", "http://127.0.0.1:8000"):
        with client.websocket_connect(WS, headers={"origin": origin}) as ws:
            assert ws.receive_json()["type"] == "hello"


# ---------------------------------------------------------------- the protocol
def test_load_streams_the_scenario_and_generation_zero(sock: Socket) -> None:
    # The seed preset draws its whole population at generation 0 (fast draws a few).
    loaded, frame = sock.load(visible=7, seed=12345, params={"preset": "report"})
    sc = treeik.load_scenario("report-example")
    assert loaded["scenario"]["obstacles"] == [list(o) for o in sc.obstacles]
    assert loaded["scenario"]["start"] == list(sc.start) and loaded["seed"] == "12345"
    assert loaded["visible"] == 7
    assert frame["generation"] == 0 and [s["generation"] for s in frame["stats"]] == [0]
    assert len(frame["individuals"]) == 7
    ind = frame["individuals"][0]
    assert set(ind) == {"rank", "score", "violations", "feasible", "segments"}
    assert len(ind["segments"]) == sc.dof and len(ind["segments"][0]) == 4
    assert ind["feasible"] == (ind["violations"] == 0)
    scores = [i["score"] for i in frame["individuals"]]
    assert frame["stats"][0]["best_score"] == pytest.approx(scores[0])


def test_step_evolve_and_speed(sock: Socket) -> None:
    sock.load()
    sock.send("step")
    frame = sock.until("frame")
    assert frame["generation"] == 1 and [s["generation"] for s in frame["stats"]] == [1]
    sock.send("speed", generations_per_frame=3)
    assert sock.until("state")["generations_per_frame"] == 3
    sock.send("evolve", generations=7, continue_after_exact=True)
    assert sock.until("state")["state"] == "running"
    gens = []
    while True:
        msg = sock.recv()
        assert msg["type"] != "error", msg
        if msg["type"] == "frame":
            gens += [s["generation"] for s in msg["stats"]]
        if msg["type"] == "state" and msg["state"] == "idle":
            assert msg["reason"] == "finished" and msg["generation"] == 8
            break
    assert gens == list(range(2, 9))  # every generation's statistics arrive, in frames of 3, 3, 1


def test_pause_step_resume_and_stop(sock: Socket) -> None:
    sock.load()
    sock.send("evolve", generations=P.MAX_GENERATIONS, continue_after_exact=True)
    sock.until("state", state="running")
    sock.until("frame")
    sock.send("pause")
    paused = sock.until("state", state="paused")
    # frames already under way may still arrive; then nothing more is evolved until resume
    sock.send("ping", id=1)
    sock.until("pong")
    sock.send("step")
    frame = sock.until("frame")
    time.sleep(0.2)
    sock.send("ping", id=2)
    while (m := sock.recv())["type"] != "pong":
        assert m["type"] != "frame", "a paused run must not evolve"
    assert frame["generation"] >= paused["generation"] + 1
    sock.send("evolve", generations=5, continue_after_exact=True)
    assert "already evolving" in sock.error()["message"]
    sock.send("resume")
    sock.until("state", state="running")
    later = sock.until("frame")
    assert later["generation"] > frame["generation"]
    sock.send("stop")
    stopped = sock.until("state", state="idle")
    assert stopped["reason"] == "stopped" and stopped["remaining"] == 0
    sock.send("stop")  # stopping an idle run is harmless
    assert sock.until("state")["reason"] == "not evolving"
    sock.send("pause")
    assert sock.until("state")["state"] == "idle"
    sock.send("resume")
    assert sock.until("state")["state"] == "idle"


def test_step_is_refused_while_running(sock: Socket) -> None:
    sock.load()
    sock.send("evolve", generations=P.MAX_GENERATIONS, continue_after_exact=True)
    sock.until("state", state="running")
    sock.send("step")
    assert "pause it" in sock.error()["message"]
    sock.send("stop")
    sock.until("state", state="idle")


def test_replay_and_its_bounded_memory(sock: Socket) -> None:
    # deep-tree (62 edges), 200 visible: 200 * 62 * 4 floats per generation -> keeps 80 generations
    loaded, _ = sock.load("deep-tree", visible=200, params={"population": 200}, seed=3)
    keep = P.MAX_REPLAY_FLOATS // (200 * 62 * 4)
    assert loaded["replay_generations"] == keep == 80
    sock.send("speed", generations_per_frame=10)
    sock.until("state")
    sock.send("evolve", generations=90, continue_after_exact=True)
    done = sock.until("state", state="idle")
    assert done["generation"] == 90
    sock.send("replay", generation=90)
    r = sock.until("replay")
    assert r["generation"] == 90 and len(r["individuals"]) == 200 and r["kept"] == [11, 90]
    sock.send("replay", generation=11)
    assert sock.until("replay")["generation"] == 11
    sock.send("replay", generation=0)
    err = sock.error()
    assert err["field"] == "generation" and "no longer kept" in err["message"]
    sock.send("replay", generation=91)
    assert sock.error()["field"] == "generation"


def test_replay_shows_the_recorded_board(sock: Socket) -> None:
    sock.load(seed=5)
    frames = []
    for _ in range(3):
        sock.send("step")
        frames.append(sock.until("frame"))
    sock.send("replay", generation=2)
    assert sock.until("replay")["individuals"] == frames[1]["individuals"]


def test_exports(sock: Socket) -> None:
    sock.load(seed=9)
    sock.send("evolve", generations=4, continue_after_exact=True)
    sock.until("state", state="idle")
    sc = treeik.load_scenario("report-example")

    sock.send("export", what="statistics-csv")
    e = sock.until("export")
    rows = list(csv.DictReader(io.StringIO(e["text"])))
    assert e["filename"] == "report-example-statistics.csv" and e["mime"] == "text/csv"
    assert [int(r["generation"]) for r in rows] == [0, 1, 2, 3, 4]
    assert {"best_score", "originality", "mean_violations"} <= set(rows[0])

    sock.send("export", what="statistics-json")
    doc = json.loads(sock.until("export")["text"])
    assert len(doc["statistics"]) == 5
    assert doc["config"]["population"] == treeik.Engine(sc, seed=9).config["population"]  # the preset's

    sock.send("export", what="board-svg")
    e = sock.until("export")
    assert e["text"].startswith("<svg") and e["filename"].endswith("generation-4.svg")
    assert e["text"].count('class="limb"') == 50
    sock.send("export", what="board-svg", generation=2)
    assert "generation-2" in sock.until("export")["filename"]

    sock.send("export", what="solution")
    doc = json.loads(sock.until("export")["text"])
    angles = parse_solution(doc, sc)
    assert len(angles) == sc.dof and doc["scenario"] == "report-example"


def test_config_export_loads_again_identically(sock: Socket) -> None:
    params = {"population": 120, "tournament": 7, "mutation_chance": 0.25, "objective": "squared"}
    sock.load(params=params, visible=9)
    sock.send("speed", generations_per_frame=4)
    sock.until("state")
    sock.send("step")
    first = sock.until("frame")["stats"][0]
    sock.send("export", what="config")
    cfg = json.loads(sock.until("export")["text"])
    assert cfg["treeik"] == "gui-config" and cfg["visible"] == 9 and cfg["generations_per_frame"] == 4
    assert cfg["params"]["population"] == 120 and cfg["params"]["objective"] == "squared"
    assert isinstance(cfg["seed"], str)
    # load it again: same configuration, same seed, the same first generation
    sock.send("load", scenario=cfg["scenario"], params=cfg["params"], seed=cfg["seed"], visible=cfg["visible"])
    again = sock.until("loaded")
    assert again["seed"] == cfg["seed"] and again["config"] == cfg["params"]
    sock.until("frame")
    sock.send("step")
    second = sock.until("frame")["stats"][0]
    assert second["best_score"] == first["best_score"] and second["mean_score"] == first["mean_score"]


def test_configure_restarts_on_the_same_scenario(sock: Socket) -> None:
    sock.load("narrow-passage")
    sock.send("step")
    sock.until("frame")
    sock.send("configure", params={"population": 60, "preset": "report", "tournament": 20}, visible=5)
    loaded = sock.until("loaded")
    frame = sock.until("frame")
    assert loaded["scenario"]["label"] == "narrow-passage" and loaded["config"]["population"] == 60
    assert frame["generation"] == 0 and len(frame["individuals"]) == 5


def test_load_uploaded_text(sock: Socket) -> None:
    text = bundled_path("joint-limits").read_text()
    sock.send("load", scenario={"source": "upload", "name": "C:\\Users\\me\\limits.txt", "text": text})
    loaded = sock.until("loaded")
    assert loaded["scenario"]["label"] == "limits.txt" and loaded["scenario"]["source"] == "upload"
    sock.send("export", what="config")
    cfg = json.loads(sock.until("export")["text"])
    assert cfg["scenario"] == {"source": "upload", "name": "limits.txt", "text": text}


def test_ping(sock: Socket) -> None:
    sock.send("ping", id=42)
    assert sock.until("pong") == {"type": "pong", "id": 42}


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
    sock.send("load", scenario={"source": "upload", "name": "wide.txt", "text": tree(P.MAX_EDGES + 1)})
    assert "at most" in sock.error()["message"]
    sock.send(
        "load",
        scenario={"source": "upload", "name": "long.txt", "text": tree(300)},
        params={"population": P.MAX_POPULATION},
    )
    assert sock.error()["field"] == "params.population"  # 20000 x 300 genes is over the limit
    sock.send("load", scenario={"source": "upload", "name": "long.txt", "text": tree(300)}, visible=200)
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

"""The workbench server's HTTP API and WebSocket protocol (docs/gui.md), through FastAPI's TestClient:
the pages and static files, Host and Origin checks, upload limits and every message type of a run
(bad messages, the run cap, freeing and the command line: test_gui_api_errors.py)."""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import treeik
from fastapi.testclient import TestClient
from gui_client import BASE, ORIGIN, WS, Socket
from starlette.testclient import WebSocketDenialResponse
from treeik import schema
from treeik.bundled import bundled_path
from treeik.gui import protocol as P
from treeik.gui.server import create_app
from treeik.solution import parse_solution

pytestmark = pytest.mark.timeout(120)

BROKEN = "8\n6\n3 5\n1 1\nL 4 0 360\nLX 2 0 360\n"  # line 6: a path with a letter other than L and R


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

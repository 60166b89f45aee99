"""The workbench's Track mode over the WebSocket (docs/gui.md, "Track mode"): the bundled motions,
loading a tracker, playing and pausing, dragging a target or the start point (coalesced), the
exports, and malformed messages (answered with an error naming the field; the socket stays usable)."""

from __future__ import annotations

import asyncio
import json
import math
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient
from gui_client import Socket as ApiSocket
from treeik import driver, schema
from treeik._core import Motion, Scenario
from treeik.bundled import bundled_motion_path, bundled_motions, bundled_path
from treeik.gui import protocol as P
from treeik.gui import track as T
from treeik.gui.app import Workbench
from treeik.gui.server import create_app

pytestmark = pytest.mark.timeout(120)

BASE = "http://127.0.0.1:8000"
ORIGIN = {"origin": BASE}
WS = "ws://127.0.0.1:8000/ws"
#: In the report example, leaf RR (target 3) can reach (6, 4) exactly: the report's pose with RR turned.
EXACT_DROP = (6.0, 4.0)


class Socket(ApiSocket):
    """test_gui_api's session helper, for Track mode's messages."""

    STREAMING = ("track_frame", "track_state")

    def load(self, **fields: Any) -> tuple[dict[str, Any], dict[str, Any]]:
        fields.setdefault("seed", 1)
        self.send("track_load", **fields)
        loaded = self.until("track_loaded")
        frame = self.until("track_frame", source="load")
        return loaded, frame


@pytest.fixture
def sock() -> Iterator[Socket]:
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            s = Socket(ws)
            assert s.recv()["type"] == "hello"
            yield s


def leaf_end(frame: dict[str, Any], scenario: dict[str, Any], target: int) -> tuple[float, float]:
    """The drawn end point of the leaf matched to ``target``."""
    edge = scenario["paths"].index(scenario["leaves"][target])
    x1, y1, x2, y2 = frame["segments"][edge]
    return x2, y2


def settle(sock: Socket, frame: dict[str, Any]) -> dict[str, Any]:
    """After a drag frame: the frames the limb steps towards the dragged point, up to the ``settled``
    state; the newest frame."""
    while (msg := sock.recv())["type"] != "track_state" or msg.get("reason") != "settled":
        assert msg["type"] != "error", msg
        if msg["type"] == "track_frame":
            assert msg["source"] in ("drag", "settle"), msg
            frame = msg
    return frame


def test_motions_are_listed_with_their_scenarios(sock: Socket) -> None:
    sock.send("track_motions")
    msg = sock.until("track_motions")
    names = [m["name"] for m in msg["motions"]]
    assert names == bundled_motions() and {"circle", "figure-eight", "behind-obstacle"} <= set(names)
    for m in msg["motions"]:
        assert m["scenario"] in msg["scenarios"] and m["duration"] > 0 and m["parts"] and m["about"]
    assert msg["limits"]["planners"] == ["restart", "warm", "predict"] and msg["limits"]["default_motion"] == "circle"
    # the fields' bounds are the tracking parameter table's rows (threads is the server's to choose)
    rows = {r["name"]: r for r in msg["limits"]["params"]}
    table = {p.name: p for p in schema.track_parameters()}
    assert set(rows) == set(table) - {"threads"}
    for name, row in rows.items():
        want = T.CAPS.get(name, table[name].maximum)
        assert (row["minimum"], row["maximum"], row["exclusive_minimum"]) == (
            table[name].minimum,
            want,
            table[name].exclusive_minimum,
        )
        assert row["default"] == table[name].defaults["track"]


def test_load_a_motion_sends_its_scenario_and_frame_zero(sock: Socket) -> None:
    loaded, frame = sock.load(motion="circle", strategy="warm", budget_evals=50)  # strategy: the older name of planner
    assert loaded["scenario"]["label"] == "report-example" and loaded["motion"]["name"] == "circle"
    assert (loaded["planner"], loaded["budget_evals"], loaded["budget_ms"], loaded["seed"]) == ("warm", 50, None, "1")
    assert loaded["params"]["planner"] == "warm" and loaded["max_step"] == 10.0 and loaded["max_joint_speed"] is None
    assert loaded["frames"] == 120  # 4 s at 30 fps
    assert frame["frame"] == 0 and frame["kept"] == 1 and len(frame["segments"]) == loaded["scenario"]["dof"]
    assert frame["segments"][0][:2] == frame["start"]
    assert frame["evaluations"] <= 50
    if frame["feasible"] and frame["max_distance"] < 1e-9:
        for i, t in enumerate(frame["targets"]):
            assert math.dist(leaf_end(frame, loaded["scenario"], i), t) < 1e-4


def test_play_tracks_the_motion_and_the_rows_recheck(sock: Socket) -> None:
    loaded, _ = sock.load(motion="circle", budget_evals=100)
    sock.send("track_play", frames=12)
    assert sock.until("track_state")["state"] == "playing"
    frames = [sock.until("track_frame", source="play") for _ in range(12)]
    assert [f["frame"] for f in frames] == list(range(1, 13))
    end = sock.until("track_state")
    assert (end["state"], end["reason"], end["frame"]) == ("idle", "finished", 12)
    # target 3 (RR) circles: the frames' targets move, the others stay
    assert frames[0]["targets"][3] != frames[-1]["targets"][3]
    # every row carries the continuity contract's fields
    for f in frames:
        assert isinstance(f["swept"], bool) and isinstance(f["transition"], bool)
        assert 0 <= f["step"] <= loaded["max_step"] + 1e-9 and f["pinned"] == []
    assert all(f["targets"][:3] == loaded["scenario"]["targets"][:3] for f in frames)
    sock.send("track_export", what="frames-jsonl")
    exp = sock.until("export", what="frames-jsonl")
    assert exp["filename"] == "report-example-circle-predict-frames.jsonl"
    rows = [json.loads(line) for line in exp["text"].splitlines()]
    assert [r["frame"] for r in rows] == list(range(13))
    sc = Scenario.load(bundled_path("report-example"))
    motion = Motion.load(bundled_motion_path("circle"))
    for r in rows:  # every row re-checks with the scenario at that frame's time
        ev = motion.scenario_at(sc, r["time"]).evaluate(r["angles"], objective="squared")
        assert ev.violations == r["violations"] and ev.max_distance == pytest.approx(r["max_distance"], abs=1e-9)
    sock.send("track_export", what="animation-svg")
    svg = sock.until("export", what="animation-svg")
    assert svg["mime"] == "image/svg+xml" and svg["text"].startswith("<svg") and "<animate" in svg["text"]


def test_pause_stops_playing_and_play_again_continues(sock: Socket) -> None:
    sock.load(motion="figure-eight", budget_evals=40)
    sock.send("track_play", frames=100_000)
    assert sock.until("track_state")["state"] == "playing"
    sock.until("track_frame", source="play")
    sock.send("track_play")  # refused while playing; the playback goes on
    assert "already playing" in sock.error()["message"]
    sock.send("track_pause")
    end = sock.until("track_state", state="idle")
    assert end["reason"] == "paused"
    sock.send("track_play", frames=2)
    sock.until("track_state", state="playing")
    first = sock.until("track_frame", source="play")
    assert first["frame"] == end["frame"] + 1
    assert sock.until("track_state", state="idle")["reason"] == "finished"


def test_dragging_a_target_moves_the_matching_leaf(sock: Socket) -> None:
    loaded, frame = sock.load(scenario={"source": "bundled", "name": "report-example"}, budget_evals=100)
    assert loaded["motion"] is None
    x0, y0 = frame["targets"][3]
    steps = 10
    for k in range(1, steps + 1):
        x, y = x0 + (EXACT_DROP[0] - x0) * k / steps, y0 + (EXACT_DROP[1] - y0) * k / steps
        sock.send("track_drag", target=3, x=x, y=y)
        f = sock.until("track_frame", source="drag")
    f = settle(sock, f)
    assert f["targets"][3] == list(EXACT_DROP) and f["pinned"] == [3]
    assert f["feasible"] and f["max_distance"] < 1e-6
    assert math.dist(leaf_end(f, loaded["scenario"], 3), EXACT_DROP) < 1e-4
    # the start point too: the limb's first joint follows it
    sock.send("track_drag", target="start", x=3.2, y=5.0)
    f = settle(sock, sock.until("track_frame", source="drag"))
    assert f["start"] == [3.2, 5.0] and f["segments"][0][:2] == [3.2, 5.0] and f["pinned"] == [3, "start"]
    # release gives the points back to the scenario
    sock.send("track_release")
    f = sock.until("track_frame", source="release")
    assert f["targets"] == loaded["scenario"]["targets"] and f["start"] == loaded["scenario"]["start"] and f["pinned"] == []


def test_a_drag_pauses_playing(sock: Socket) -> None:
    sock.load(motion="circle", budget_evals=30)
    sock.send("track_play", frames=100_000)
    sock.until("track_frame", source="play")
    sock.send("track_drag", target=0, x=1.5, y=1.0)
    assert sock.until("track_state", state="idle")["reason"] == "drag"
    assert sock.until("track_frame", source="drag")["targets"][0] == [1.5, 1.0]


class FakeRun:
    """What TrackSession needs of a session.Run, recording what it sends."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.bench = Workbench(None, 4, 1800.0)
        self.bench.runs.add(self)  # type: ignore[arg-type]
        self.loop = loop
        self.sent: list[dict[str, Any]] = []
        self.last_activity = 0.0

    async def send(self, msg: dict[str, Any]) -> None:
        self.sent.append(msg)

    async def error(self, message: str, request: str | None = None, field: str | None = None, **extra: Any) -> None:
        self.sent.append({"type": "error", "message": message, "request": request, "field": field})


def test_drags_are_coalesced_to_the_newest_position() -> None:
    async def scenario() -> None:
        run = FakeRun(asyncio.get_running_loop())
        session = T.TrackSession(run)  # type: ignore[arg-type]
        await session.on_load(P.decode(json.dumps({"type": "track_load", "motion": "circle", "seed": 3})))  # type: ignore[arg-type]
        run.sent.clear()
        # 50 positions arrive before the event loop runs the drag task: only the newest is solved
        for k in range(50):
            await session.on_drag(P.decode(json.dumps({"type": "track_drag", "target": 3, "x": 7 - k / 50, "y": 5.0})))  # type: ignore[arg-type]
        assert session.drag_task is not None
        await session.drag_task
        frames = [m for m in run.sent if m["type"] == "track_frame" and m["source"] == "drag"]
        assert len(frames) == 1 and frames[0]["targets"][3] == [7 - 49 / 50, 5.0]
        assert (session.drags, session.solved_drags) == (50, 1)
        run.bench.executor.shutdown()

    asyncio.run(scenario())


def test_a_new_load_drops_the_old_trackers_work(sock: Socket) -> None:
    sock.load(motion="circle", budget_evals=30)
    sock.send("track_play", frames=100_000)
    sock.until("track_frame", source="play")
    loaded, frame = sock.load(motion="figure-eight", budget_evals=30)
    assert loaded["scenario"]["label"] == "chain-and-unbalanced" and frame["frame"] == 0
    sock.usable()


# ---------------------------------------------------------------- bad messages
def _msg(kind: str, **fields: Any) -> str:
    return json.dumps({"type": kind, **fields})


BAD_BEFORE_LOAD: list[tuple[str, str | None]] = [
    (_msg("track_play"), None),
    (_msg("track_pause"), None),
    (_msg("track_release"), None),
    (_msg("track_drag", target=0, x=1, y=1), None),
    (_msg("track_export", what="frames-jsonl"), None),
    (_msg("track_motions", extra=1), "extra"),
    (_msg("track_load", motion="moonwalk"), "motion"),
    (_msg("track_load", motion="../../etc/passwd"), "motion"),
    (_msg("track_load", motion=7), "motion"),
    (_msg("track_load", motion="circle", scenario={"source": "bundled", "name": "chain-and-unbalanced"}), "motion"),
    (_msg("track_load", scenario={"source": "bundled", "name": "nowhere"}), "scenario.name"),
    (_msg("track_load", scenario={"source": "disk", "name": "/etc/passwd"}), "scenario.source"),
    (_msg("track_load"), "scenario"),
    (_msg("track_load", motion="circle", strategy="teleport"), "planner"),
    (_msg("track_load", motion="circle", planner="teleport"), "planner"),
    (_msg("track_load", motion="circle", planner="warm", strategy="restart"), "strategy"),
    (_msg("track_load", motion="circle", threads=2), "threads"),
    (_msg("track_load", motion="circle", budget_evals=0), "budget_evals"),
    (_msg("track_load", motion="circle", budget_evals=int(T.CAPS["budget_evals"]) + 1), "budget_evals"),
    (_msg("track_load", motion="circle", budget_evals="100"), "budget_evals"),
    (_msg("track_load", motion="circle", budget_evals=2.5), "budget_evals"),
    (_msg("track_load", motion="circle", budget_ms=0), "budget_ms"),
    (_msg("track_load", motion="circle", budget_ms=T.CAPS["budget_ms"] * 2), "budget_ms"),
    (_msg("track_load", motion="circle", max_joint_speed=0), "max_joint_speed"),
    (_msg("track_load", motion="circle", max_joint_speed="fast"), "max_joint_speed"),
    (_msg("track_load", motion="circle", walls=1), "walls"),
    (_msg("track_load", motion="circle", objective="cubic"), "objective"),
    ('{"type": "track_load", "motion": "circle", "budget_ms": NaN}', "budget_ms"),
    (_msg("track_load", motion="circle", budget_ms=5, budget_evals=5), "budget_ms"),
    (_msg("track_load", motion="circle", fps=0), "fps"),
    (_msg("track_load", motion="circle", fps=1e4), "fps"),
    (_msg("track_load", motion="circle", population=1), "population"),
    (_msg("track_load", motion="circle", population=10**6), "population"),
    (_msg("track_load", motion="circle", seed=-1), "seed"),
    (_msg("track_load", motion="circle", seed=2**64), "seed"),
    (_msg("track_load", motion="circle", frames=10), "frames"),
    (_msg("track_play", frames=0), "frames"),
    (_msg("track_play", frames=T.MAX_PLAY_FRAMES + 1), "frames"),
    (_msg("track_play", frames=1.5), "frames"),
    (_msg("track_drag", target=0, x=1), "y"),
    (_msg("track_drag", x=1, y=1), "target"),
    (_msg("track_drag", target="end", x=1, y=1), "target"),
    (_msg("track_drag", target=-1, x=1, y=1), "target"),
    (_msg("track_drag", target=True, x=1, y=1), "target"),
    (_msg("track_drag", target=0, x="1", y=1), "x"),
    (_msg("track_drag", target=0, x=1e9, y=1), "x"),
    ('{"type": "track_drag", "target": 0, "x": 1, "y": Infinity}', "y"),
    (_msg("track_export", what="gif"), "what"),
]


@pytest.mark.parametrize(("text", "field"), BAD_BEFORE_LOAD)
def test_bad_message_before_load_is_answered(sock: Socket, text: str, field: str | None) -> None:
    sock.ws.send_text(text)
    err = sock.error()
    assert err.get("field") == field, err
    assert "/work" not in err["message"] and "site-packages" not in err["message"]  # no server path is shown
    sock.usable()
    sock.load(motion="circle")  # and it can still track


BAD_AFTER_LOAD: list[tuple[str, str | None]] = [
    (_msg("track_drag", target=4, x=1, y=1), "target"),
    (_msg("track_drag", target=P.MAX_EDGES + 1, x=1, y=1), "target"),
    (_msg("track_drag", target=0, x=8.5, y=1), "x"),
    (_msg("track_drag", target=0, x=-0.1, y=1), "x"),
    (_msg("track_drag", target="start", x=1, y=6.01), "y"),
    (_msg("track_drag", target=0, x=1, y=1, z=0), "z"),
]


@pytest.mark.parametrize(("text", "field"), BAD_AFTER_LOAD)
def test_bad_message_after_load_leaves_the_tracker_untouched(sock: Socket, text: str, field: str | None) -> None:
    _, first = sock.load(motion="circle")
    sock.ws.send_text(text)
    err = sock.error()
    assert err.get("field") == field, err
    sock.usable()
    sock.send("track_play", frames=1)
    f = sock.until("track_frame", source="play")
    assert f["frame"] == first["frame"] + 1 and f["targets"][:3] == first["targets"][:3]


def test_track_messages_are_in_the_protocol_table() -> None:
    assert set(T.TRACK_TYPES) <= set(P.CLIENT_TYPES) and all(P.MESSAGES[t] is T.MESSAGES[t] for t in T.TRACK_TYPES)


# ---------------------------------------------------------------- one set of bounds
def _edges(p: schema.Parameter) -> list[Any]:
    """Values just inside and just outside a tracking parameter's bounds (the core's), or its choices and a wrong one."""
    if p.type == "choice":
        return [*p.choices, "nonsense"]
    if p.type == "bool":
        return [True, False, 1]
    lo, hi = p.minimum, p.maximum
    assert lo is not None and hi is not None, p
    if p.type == "int":
        return [int(lo) - 1, int(lo), int(lo) + 1, int(hi) - 1, int(hi), int(hi) + 1]
    low = [float(lo), math.nextafter(lo, math.inf)] if p.exclusive_minimum else [math.nextafter(lo, -math.inf), float(lo)]
    return [*low, math.nextafter(hi, -math.inf), float(hi), math.nextafter(hi, math.inf)]


BOUNDS = [(p.name, v) for p in T.parameters() for v in _edges(next(q for q in schema.track_parameters() if q.name == p.name))]


def _workbench(fields: dict[str, Any]) -> tuple[bool, str | None, str]:
    """The workbench's check of a track_load (the message model, then the core): (accepted, field, message)."""
    try:
        T.tracking_params(P.decode(json.dumps({"type": "track_load", "motion": "circle", **fields})))
    except P.ProtocolError as e:
        return False, e.field, str(e)
    return True, None, ""


def _core(fields: dict[str, Any]) -> bool:
    try:
        schema.core().check_track_config(fields)
    except schema.ConfigError:
        return False
    return True


@pytest.mark.parametrize(("name", "value"), BOUNDS)
def test_track_bounds_agree_with_the_core(name: str, value: Any) -> None:
    """Each tracking parameter's bounds, just inside and just outside, through the workbench's message
    check and the core's check_track_config: the same answer (the workbench's caps aside, below)."""
    ok, field, message = _workbench({name: value})
    cap = T.CAPS.get(name)
    if cap is not None and value > cap:
        assert not ok and field == name and f"{cap:g}" in message, message  # the workbench's deliberate cap
        return
    assert ok == _core({name: value}), (name, value, message)
    if not ok:
        assert field == name, (field, message)


def test_the_workbench_caps_are_stated_and_lower_than_the_core() -> None:
    caps = T.limits()["caps"]
    rows = {r["name"]: r for r in T.limits()["params"]}
    for name, cap in T.CAPS.items():
        core_max = next(p.maximum for p in schema.track_parameters() if p.name == name)
        assert caps[name] == {"workbench": cap, "core": core_max} and cap < core_max
        assert rows[name]["maximum"] == cap and rows[name]["core_maximum"] == core_max
        assert _core({name: core_max}) and _workbench({name: cap})[0] and not _workbench({name: core_max})[0]
    # every other offered row has exactly the core's bounds
    for p in schema.track_parameters():
        if p.name in rows and p.name not in T.CAPS:
            assert (rows[p.name]["minimum"], rows[p.name]["maximum"]) == (p.minimum, p.maximum)
            assert "core_maximum" not in rows[p.name]


def test_population_times_edges_is_bounded(monkeypatch: pytest.MonkeyPatch, sock: Socket) -> None:
    dof = Scenario.load(bundled_path("report-example")).dof
    monkeypatch.setattr(P, "MAX_ANGLES", 20 * dof)  # population 20 is then the most on report-example
    sock.send("track_load", motion="circle", population=21)
    err = sock.error()
    assert err["field"] == "population" and "at most 20 here" in err["message"]
    loaded, _ = sock.load(motion="circle", population=20)
    assert loaded["params"]["population"] == 20


# ---------------------------------------------------------------- through the driver
@pytest.fixture
def driven(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """Every driver.run call: the engine's type, the frames asked for, the observers and the outcome."""
    calls: list[dict[str, Any]] = []
    real = driver.run

    def run(engine: Any, stop: Any, observers: Any = (), cancel: Any = None, **kw: Any) -> Any:
        call = {
            "engine": type(engine).__name__,
            "frames": stop.max_generations - engine.generation,
            "observers": [type(o).__name__ for o in observers],
            "cancel": cancel,
        }
        calls.append(call)
        call["outcome"] = real(engine, stop, observers, cancel, **kw)
        return call["outcome"]

    monkeypatch.setattr(driver, "run", run)
    return calls


def test_every_frame_goes_through_the_driver(sock: Socket, driven: list[dict[str, Any]]) -> None:
    sock.load(motion="circle", budget_evals=30)
    sock.send("track_play", frames=5)
    play = [sock.until("track_frame", source="play") for _ in range(5)]
    assert sock.until("track_state", state="idle")["reason"] == "finished"
    sock.send("track_drag", target=3, x=6.5, y=4.5)
    settle(sock, sock.until("track_frame", source="drag"))
    sock.send("track_release")
    sock.until("track_frame", source="release")
    assert all(c["engine"] == "Tracker" and c["observers"] == ["Deliver"] for c in driven)
    load, playing, *drags = driven
    assert load["frames"] == 1 and playing["frames"] == 5 and playing["outcome"].reason == "max-generations"
    assert playing["cancel"] is not None  # the playback's token, which a pause fires
    assert all(c["frames"] == 1 for c in drags) and len(drags) >= 2
    assert [f["frame"] for f in play] == [1, 2, 3, 4, 5]


def test_pause_fires_the_playbacks_token(driven: list[dict[str, Any]]) -> None:
    async def scenario() -> None:
        run = FakeRun(asyncio.get_running_loop())
        session = T.TrackSession(run)  # type: ignore[arg-type]
        await session.on_load(P.decode(_msg("track_load", motion="circle", seed=2, budget_evals=20)))
        await session.on_play(P.decode(_msg("track_play", frames=100_000)))  # type: ignore[arg-type]
        while sum(m["type"] == "track_frame" and m["source"] == "play" for m in run.sent) < 3:
            await asyncio.sleep(0.01)
        await session.on_pause(P.decode(_msg("track_pause")))  # type: ignore[arg-type]
        assert session.token.cancelled and session.play_task is None and session.state == "idle"
        played = [m for m in run.sent if m["type"] == "track_frame" and m["source"] == "play"]
        states = [m for m in run.sent if m["type"] == "track_state"]
        assert states[-1]["reason"] == "paused" and states[-1]["frame"] == played[-1]["frame"]
        assert driven[-1]["cancel"] is session.token and driven[-1]["outcome"].reason == "cancelled"
        assert 3 <= len(played) < 100_000 and [m["frame"] for m in played] == list(range(1, len(played) + 1))
        # playing again continues from the next frame, with the token reset
        await session.on_play(P.decode(_msg("track_play", frames=2)))  # type: ignore[arg-type]
        assert session.play_task is not None
        await session.play_task
        again = [m for m in run.sent if m["type"] == "track_frame" and m["source"] == "play"][len(played) :]
        assert [m["frame"] for m in again] == [played[-1]["frame"] + 1, played[-1]["frame"] + 2]
        assert driven[-1]["outcome"].reason == "max-generations"
        run.bench.executor.shutdown()

    asyncio.run(scenario())


# ---------------------------------------------------------------- the motion's path, continuity
def test_loaded_carries_the_motions_path(sock: Socket) -> None:
    loaded, frame = sock.load(motion="circle")
    path = loaded["path"]
    assert path["start"] is None and [p is None for p in path["targets"]] == [True, True, True, False]
    circle = path["targets"][3]
    assert len(circle) == loaded["frames"] + 1  # one loop at the tracker's frame times, closed
    assert circle[0] == pytest.approx(frame["targets"][3]) and circle[-1] == pytest.approx(circle[0], abs=1e-6)
    sc = Scenario.load(bundled_path("report-example"))
    motion = Motion.load(bundled_motion_path("circle"))
    k = 17
    assert circle[k] == pytest.approx(list(motion.scenario_at(sc, k / loaded["fps"]).targets[3]), abs=1e-5)
    still, _ = sock.load(scenario={"source": "bundled", "name": "report-example"})
    assert still["path"] is None


@pytest.mark.parametrize("speed", [None, 45.0])
def test_a_far_drag_moves_the_limb_within_its_step_limit(sock: Socket, speed: float | None) -> None:
    """Dropping target 3 far away at once: the limb goes there over several frames, every step within
    max_step (speed / fps with a joint-speed limit), every move passing the swept test; it never jumps."""
    loaded, _ = sock.load(scenario={"source": "bundled", "name": "report-example"}, budget_evals=100, max_joint_speed=speed)
    limit = loaded["max_step"]
    assert limit == (10.0 if speed is None else speed / 30.0)
    sock.send("track_drag", target=3, x=6.0, y=4.0)
    frames = [sock.until("track_frame", source="drag")]
    while (msg := sock.recv())["type"] != "track_state":
        assert msg["type"] == "track_frame" and msg["source"] == "settle", msg
        frames.append(msg)
    assert msg["reason"] == "settled"
    assert len(frames) > 1  # one frame could not get there: the limb moved over several
    for f in frames:
        assert f["step"] <= limit + 1e-9 and f["swept"] and f["feasible"], f
    assert frames[-1]["max_distance"] < 1e-6 and frames[-1]["pinned"] == [3]
    assert [f["frame"] for f in frames] == list(range(1, len(frames) + 1))

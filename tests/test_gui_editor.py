"""The scenario editor's WebSocket messages (docs/gui.md, "Edit mode"), through FastAPI's TestClient:
opening a scenario as parts, the core's validation shown at the element it concerns, the live solve and
its bounds, the save text's round trip, and malformed edits answered with an error naming the field."""

from __future__ import annotations

import copy
import json
import re
from collections.abc import Iterator
from typing import Any

import pytest
import treeik
from fastapi.testclient import TestClient
from treeik import Scenario
from treeik.gui import editor as E
from treeik.gui.server import create_app

pytestmark = pytest.mark.timeout(120)

BASE = "http://127.0.0.1:8000"
ORIGIN = {"origin": BASE}
WS = "ws://127.0.0.1:8000/ws"

# the report example's tree with two of its obstacles
REPORT: dict[str, Any] = {
    "width": 8,
    "height": 6,
    "start": [3, 5],
    "targets": [[1, 1], [5, 1], [6, 1], [7, 5]],
    "edges": [
        {"path": "L", "length": 4, "min": 0, "max": 360},
        {"path": "LL", "length": 2, "min": 0, "max": 360},
        {"path": "LR", "length": 2, "min": 0, "max": 360},
        {"path": "R", "length": 3, "min": 0, "max": 360},
        {"path": "RL", "length": 4, "min": 0, "max": 360},
        {"path": "RR", "length": 1, "min": 0, "max": 360},
    ],
    "obstacles": [[1, 2, 2, 2], [4, 2, 4, 4]],
}


class Socket:
    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.seq = 0

    def send(self, kind: str, **fields: Any) -> None:
        self.ws.send_text(json.dumps({"type": kind, **fields}))

    def recv(self) -> dict[str, Any]:
        return self.ws.receive_json()

    def until(self, kind: str, **match: Any) -> dict[str, Any]:
        for _ in range(1000):
            msg = self.recv()
            if msg["type"] == "error" and kind != "error":
                raise AssertionError(f"unexpected error: {msg}")
            if msg["type"] == kind and all(msg.get(k) == v for k, v in match.items()):
                return msg
        raise AssertionError(f"no {kind} message")

    def check(self, parts: dict[str, Any], **fields: Any) -> dict[str, Any]:
        self.seq += 1
        self.send("editor_check", seq=self.seq, scenario=parts, **fields)
        return self.until("editor_checked", seq=self.seq)

    def solved(self) -> dict[str, Any]:
        return self.until("editor_solved", seq=self.seq)


@pytest.fixture
def sock() -> Iterator[Socket]:
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            s = Socket(ws)
            assert s.recv()["type"] == "hello"
            yield s


def edited(**changes: Any) -> dict[str, Any]:
    parts = copy.deepcopy(REPORT)
    parts.update(changes)
    return parts


# ---------------------------------------------------------------- open, check, save
@pytest.mark.parametrize("name", treeik.bundled_scenarios())
def test_open_then_save_round_trips_every_bundled_scenario(sock: Socket, name: str) -> None:
    sock.send("editor_open", scenario={"source": "bundled", "name": name})
    opened = sock.until("editor_opened")
    assert opened["label"] == f"{name}.txt"
    original = treeik.load_scenario(name)
    assert opened["scenario"]["edges"][0]["path"] == original.paths[0]
    checked = sock.check(opened["scenario"], solve=False)
    assert checked["ok"] is True and checked["problems"] == []
    saved = Scenario.parse(checked["text"], name="saved.txt")
    assert saved.to_text().splitlines()[1:] == original.to_text().splitlines()[1:]
    assert checked["text"].startswith("# ")  # the core's writer: with comments
    # and the saved text, opened again, gives the same parts
    assert E.parts_of(saved) == opened["scenario"]


def test_an_upload_opens_too(sock: Socket) -> None:
    text = treeik.bundled_path("joint-limits").read_text()
    sock.send("editor_open", scenario={"source": "upload", "name": "../x/mine.txt", "text": text})
    opened = sock.until("editor_opened")
    assert opened["label"] == "mine.txt"
    assert len(opened["scenario"]["edges"]) == treeik.load_scenario("joint-limits").dof


def test_a_valid_edit_is_solved_live_to_an_exact_pose(sock: Socket) -> None:
    checked = sock.check(REPORT)
    assert checked["ok"] and checked["summary"]["leaves"] == ["LL", "LR", "RL", "RR"]
    solved = sock.solved()
    assert solved["status"] == "exact" and solved["reason"] == "target-distance"
    assert solved["violations"] == 0 and solved["max_distance"] <= E.EXACT_DISTANCE
    assert solved["paths"] == ["L", "LL", "LR", "R", "RL", "RR"] and len(solved["segments"]) == 6
    assert solved["evaluations"] <= E.LIVE_EVALUATIONS
    # the same edit gives the same pose (the live solve has a fixed seed)
    assert sock.check(REPORT)["pose"]["angles"] == solved["angles"]
    assert sock.solved()["angles"] == solved["angles"]


def test_the_kept_pose_is_evaluated_on_the_next_edit(sock: Socket) -> None:
    sock.check(REPORT)
    solved = sock.solved()
    # an obstacle across the start point: the kept pose's root edges now both meet it
    x, y = REPORT["start"]
    blocked = edited(obstacles=[*REPORT["obstacles"], [x - 0.5, y, x + 0.5, y]])
    checked = sock.check(blocked, solve=False)
    pose = checked["pose"]
    assert pose["angles"] == solved["angles"]
    assert pose["violations"] >= 2 and not pose["feasible"] and not pose["exact"]
    first_r = pose["paths"].index("R")
    assert pose["edge_violations"][0] >= 1 and pose["edge_violations"][first_r] >= 1
    # solved live, no pose avoids it: the best pose is reported with its violations
    sock.check(blocked)
    again = sock.solved()
    assert again["status"] == "best" and again["violations"] >= 2
    assert again["reason"] in ("max-evaluations", "time-limit")


def test_a_changed_tree_drops_the_kept_pose(sock: Socket) -> None:
    sock.check(REPORT)
    sock.solved()
    chain = edited(edges=REPORT["edges"][:3], targets=REPORT["targets"][:2])
    checked = sock.check(chain, solve=False)
    assert checked["ok"] and "pose" not in checked


def test_a_joint_limit_that_rules_out_the_kept_pose_is_said_not_clamped(sock: Socket) -> None:
    sock.check(REPORT)
    solved = sock.solved()
    a = solved["angles"][0]
    edges = copy.deepcopy(REPORT["edges"])
    edges[0].update(min=a + 10, max=a + 20)
    checked = sock.check(edited(edges=edges), solve=False)
    assert checked["ok"] and "pose" not in checked
    assert "L" in checked["pose_problem"]


@pytest.mark.parametrize(
    ("change", "element", "words"),
    [
        ({"width": 0}, {"kind": "board", "field": "width"}, "width"),
        ({"height": -3}, {"kind": "board", "field": "height"}, "height"),
        ({"start": [9, 5]}, {"kind": "start"}, "outside"),
        ({"targets": REPORT["targets"][:3]}, {"kind": "targets"}, "3 target(s) but the tree has 4 leaves"),
        ({"edges": []}, {"kind": "tree"}, "no edge lines"),
    ],
)
def test_a_problem_is_shown_at_the_element_it_concerns(
    sock: Socket, change: dict[str, Any], element: dict[str, Any], words: str
) -> None:
    checked = sock.check(edited(**change))
    assert checked["ok"] is False and "text" not in checked
    (problem,) = checked["problems"]
    assert problem["element"] == element
    assert words in problem["message"]
    # an invalid scenario is not solved: the next message answers the next request
    sock.send("ping", id="after")
    assert sock.recv() == {"type": "pong", "id": "after"}


@pytest.mark.parametrize(
    ("index", "change", "words"),
    [
        (2, {"length": 0}, 'edge "LR": length must be > 0'),
        (4, {"min": 90, "max": 10}, "RL"),
        (5, {"path": "RX"}, "may contain only L and R"),
        (5, {"path": "RRL"}, "parent"),
        (5, {"path": "RL"}, "duplicate"),
    ],
)
def test_an_edge_problem_names_the_edge(sock: Socket, index: int, change: dict[str, Any], words: str) -> None:
    edges = copy.deepcopy(REPORT["edges"])
    edges[index].update(change)
    checked = sock.check(edited(edges=edges))
    (problem,) = checked["problems"]
    assert problem["element"] == {"kind": "edge", "path": edges[index]["path"]}
    assert words.lower() in problem["message"].lower()


def test_warnings_name_unreachable_and_off_board_targets(sock: Socket) -> None:
    targets = copy.deepcopy(REPORT["targets"])
    targets[3] = [7.5, -20]  # off the board and out of reach of leaf RR
    checked = sock.check(edited(targets=targets), solve=False)
    assert checked["ok"]
    kinds = {(w["element"]["kind"], w["element"].get("index")) for w in checked["warnings"]}
    assert kinds == {("target", 3)}
    assert any("reach of leaf RR" in w["message"] for w in checked["warnings"])
    assert any("outside the board" in w["message"] for w in checked["warnings"])


def test_a_tree_too_large_for_the_live_solve_says_so(sock: Socket) -> None:
    n = E.LIVE_MAX_EDGES + 1
    edges = [{"path": "L" * (i + 1), "length": 0.01, "min": -10, "max": 10} for i in range(min(n, E.MAX_PATH))]
    # a chain is at most MAX_PATH deep: hang the rest as right children along it
    i = 0
    while len(edges) < n:
        edges.append({"path": "L" * (i + 1) + "R", "length": 0.01, "min": -10, "max": 10})
        i += 1
    paths = {e["path"] for e in edges}
    leaves = [p for p in paths if p + "L" not in paths and p + "R" not in paths]
    parts = {
        "width": 100,
        "height": 100,
        "start": [50, 50],
        "targets": [[50, 51]] * len(leaves),
        "edges": edges,
        "obstacles": [],
    }
    checked = sock.check(parts)
    assert checked["ok"] and checked["summary"]["edges"] == n
    solved = sock.solved()
    assert solved["status"] == "too-large" and f"at most {E.LIVE_MAX_EDGES}" in solved["message"]


def test_a_newer_edit_supersedes_an_older_solve(sock: Socket) -> None:
    # an unsolvable edit (the solve runs to its budget), then at once a solvable one
    x, y = REPORT["start"]
    blocked = edited(obstacles=[[x - 0.5, y, x + 0.5, y]])
    sock.seq += 1
    sock.send("editor_check", seq=sock.seq, scenario=blocked)
    sock.check(REPORT)
    solved = sock.solved()
    assert solved["status"] == "exact"


def test_the_draft_writes_numbers_that_read_back_exactly() -> None:
    for v in (0.1, 1 / 3, 1e-7, 123456789.125, -0.0, 8.0, 2.5e-300):
        assert float(E.number(v)) == v
        assert "e" not in E.number(8.0) and E.number(-0.0) == "0"
    parts = E.ScenarioParts.model_validate(edited(start=[1 / 3, 2 / 7]))
    sc = Scenario.parse(E.write_draft(parts).text)
    assert sc.start == (1 / 3, 2 / 7)


# ---------------------------------------------------------------- malformed edits
MALFORMED: list[tuple[dict[str, Any], str]] = [
    ({"seq": 1}, "scenario"),
    ({"scenario": REPORT}, "seq"),
    ({"seq": -1, "scenario": REPORT}, "seq"),
    ({"seq": 2**60, "scenario": REPORT}, "seq"),
    ({"seq": "1", "scenario": REPORT}, "seq"),
    ({"seq": True, "scenario": REPORT}, "seq"),
    ({"seq": 1, "scenario": REPORT, "extra": 1}, "extra"),
    ({"seq": 1, "scenario": REPORT, "solve": "yes"}, "solve"),
    ({"seq": 1, "scenario": REPORT, "objective": "cubic"}, "objective"),
    ({"seq": 1, "scenario": REPORT, "label": "x" * 500}, "label"),
    ({"seq": 1, "scenario": [1, 2]}, "scenario"),
    ({"seq": 1, "scenario": edited(width="8")}, "scenario.width"),
    ({"seq": 1, "scenario": edited(width=1e9)}, "scenario.width"),
    ({"seq": 1, "scenario": edited(depth=3)}, "scenario.depth"),
    ({"seq": 1, "scenario": edited(start=[1])}, "scenario.start"),
    ({"seq": 1, "scenario": edited(start=[1, 2, 3])}, "scenario.start"),
    ({"seq": 1, "scenario": edited(start=[1, None])}, "scenario.start[1]"),
    ({"seq": 1, "scenario": edited(targets=[[1, 1]] * (E.MAX_TARGETS + 1))}, "scenario.targets"),
    ({"seq": 1, "scenario": edited(targets=[[1, 1e300]])}, "scenario.targets[0][1]"),
    ({"seq": 1, "scenario": edited(obstacles=[[1, 2, 3]])}, "scenario.obstacles[0]"),
    ({"seq": 1, "scenario": edited(obstacles=[[0, 0, 1, 1]] * (E.MAX_OBSTACLES + 1))}, "scenario.obstacles"),
    ({"seq": 1, "scenario": edited(edges=[{"path": "L", "length": 1, "min": 0}])}, "scenario.edges[0].max"),
    ({"seq": 1, "scenario": edited(edges=[{"path": "L", "length": 1, "min": 0, "max": 1e9}])}, "scenario.edges[0].max"),
    ({"seq": 1, "scenario": edited(edges=[{"path": "L\n1 1", "length": 1, "min": 0, "max": 1}])}, "scenario.edges[0].path"),
    ({"seq": 1, "scenario": edited(edges=[{"path": "", "length": 1, "min": 0, "max": 1}])}, "scenario.edges[0].path"),
    ({"seq": 1, "scenario": edited(edges=[{"path": "L" * 65, "length": 1, "min": 0, "max": 1}])}, "scenario.edges[0].path"),
    ({"seq": 1, "scenario": edited(edges=[{"path": "L", "length": 1, "min": 0, "max": 1, "x": 0}])}, "scenario.edges[0].x"),
    ({"seq": 1, "scenario": edited(edges=[{"path": 7, "length": 1, "min": 0, "max": 1}])}, "scenario.edges[0].path"),
]


@pytest.mark.parametrize(("fields", "field"), MALFORMED)
def test_a_malformed_check_is_answered_with_an_error_naming_the_field(sock: Socket, fields: dict[str, Any], field: str) -> None:
    sock.send("editor_check", **fields)
    err = sock.recv()
    assert err["type"] == "error" and err.get("request", "editor_check") == "editor_check"
    # the field names the list, the message the item: "scenario.targets[0][1]: ..."
    assert err["field"] == re.sub(r"(\[\d+\])+$", "", field) and err["message"].startswith(field)
    sock.send("ping", id="still")
    assert sock.recv() == {"type": "pong", "id": "still"}


def test_non_finite_numbers_are_refused(sock: Socket) -> None:
    # JSON has no NaN, but Python's json (and some clients) write it: the socket must refuse it by field
    sock.ws.send_text('{"type": "editor_check", "seq": 1, "scenario": ' + json.dumps(edited(width=float("nan"))) + "}")
    err = sock.recv()
    assert err["type"] == "error" and err["field"] == "scenario.width"


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({}, "scenario"),
        ({"scenario": {"source": "bundled", "name": "nope"}}, "scenario.name"),
        ({"scenario": {"source": "disk", "name": "/etc/passwd"}}, "scenario.source"),
        ({"scenario": {"source": "cli"}}, "scenario.source"),
        ({"scenario": {"source": "upload", "name": "x.txt", "text": "8\n6\n3 5\nL 0 0 1\n"}}, "scenario"),
        ({"scenario": "report-example"}, "scenario"),
        ({"scenario": {"source": "bundled", "name": "report-example"}, "more": 1}, "more"),
    ],
)
def test_a_malformed_open_is_answered_with_an_error_naming_the_field(sock: Socket, fields: dict[str, Any], field: str) -> None:
    sock.send("editor_open", **fields)
    err = sock.recv()
    assert err["type"] == "error" and err.get("request", "editor_open") == "editor_open" and err["field"] == field
    sock.send("ping", id="still")
    assert sock.recv() == {"type": "pong", "id": "still"}


def test_the_command_line_file_opens_and_the_run_is_untouched(tmp_path: Any) -> None:
    f = tmp_path / "mine.txt"
    f.write_text(treeik.bundled_path("narrow-passage").read_text())
    with TestClient(create_app(str(f), host="127.0.0.1", port=8000), base_url=BASE) as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            s = Socket(ws)
            assert s.recv()["type"] == "hello"
            s.send("load", scenario={"source": "cli"}, seed=3)
            s.until("loaded")
            s.until("frame")
            s.send("editor_open", scenario={"source": "cli"})
            opened = s.until("editor_opened")
            assert opened["label"] == "mine.txt"
            assert s.check(opened["scenario"])["ok"]
            assert s.solved()["status"] == "exact"
            # the run goes on where it was
            s.send("step")
            assert s.until("frame")["generation"] == 1

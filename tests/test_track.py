"""Tracking moving targets: ``treeik track`` rows re-checked against each frame's
own scenario, refusals with their line, reproducibility across thread counts,
and the Python stepping API."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import treeik

SVG = "{http://www.w3.org/2000/svg}"


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def _recheck(rows: list[dict], scenario: str, motion: str, budget: int) -> None:
    sc = treeik.load_scenario(scenario)
    m = treeik.Motion.load(motion)
    fields = ["frame", "time", "max_distance", "score", "violations", "feasible", "evaluations", "milliseconds"]
    for k, r in enumerate(rows):
        assert list(r)[: len(fields)] == fields
        assert r["frame"] == k and r["time"] == pytest.approx(k / 30)
        at = m.scenario_at(sc, r["time"])
        assert r["targets"] == [list(t) for t in at.targets]
        assert r["start"] == list(at.start)
        ev = at.evaluate(r["angles"], objective="squared")  # raises if an angle is outside its limits
        assert (ev.score, ev.violations, ev.max_distance) == (r["score"], r["violations"], r["max_distance"])
        assert r["feasible"] == (ev.violations == 0)
        assert 1 <= r["evaluations"] <= budget
        assert r["milliseconds"] >= 0


def test_the_issues_command_writes_one_recheckable_row_per_frame(cli, tmp_path: Path) -> None:
    r = cli("track", "report-example", "circle", "--strategy", "predict", "--frames", "200", "-o", "f.jsonl")
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "f.jsonl")
    assert len(rows) == 200
    _recheck(rows, "report-example", "circle", 100)
    assert all(row["feasible"] for row in rows)
    # The summary: mean and 95th-percentile tracking error, frames feasible and exact.
    assert "planner predict" in r.stderr and "200 frames at 30 fps, budget 100 evaluations per frame" in r.stderr
    assert "mean " in r.stderr and "95th percentile" in r.stderr
    assert "frames feasible 200/200" in r.stderr and "exact (<= 1e-06)" in r.stderr
    # Most frames of the circle are exact (one target runs round at its leaf's length).
    assert sum(row["max_distance"] <= 1e-6 for row in rows) >= 190


@pytest.mark.parametrize("motion", ["figure-eight", "behind-obstacle"])
@pytest.mark.parametrize("strategy", treeik.TRACK_STRATEGIES)
def test_every_bundled_pair_and_strategy_tracks(cli, tmp_path: Path, motion: str, strategy: str) -> None:
    scenario = treeik.Motion.load(motion).scenario
    assert scenario is not None
    args = ["--strategy", strategy, "--frames", "30", "--budget-evals", "40", "--seed", "3", "-o", "f.jsonl"]
    r = cli("track", scenario, motion, *args)
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "f.jsonl")
    assert len(rows) == 30
    _recheck(rows, scenario, motion, 40)


def test_default_frames_cover_the_motion_once_and_rows_go_to_stdout(cli) -> None:
    r = cli("track", "report-example", "circle", "--fps", "10", "--budget-evals", "20")
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert len(rows) == 40  # 4 seconds at 10 frames per second
    assert rows[-1]["time"] == pytest.approx(3.9)


def test_rows_do_not_depend_on_the_thread_count(cli, tmp_path: Path) -> None:
    out = []
    for threads in ["1", "2"]:
        r = cli(
            "track", "chain-and-unbalanced", "behind-obstacle", "--frames", "40", "--budget-evals", "120",
            "--seed", "11", "--threads", threads, "-o", f"t{threads}.jsonl",
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        rows = _rows(tmp_path / f"t{threads}.jsonl")
        for row in rows:
            row.pop("milliseconds")
        out.append(rows)
    assert out[0] == out[1]


MALFORMED = [
    ("duration 2\ntarget 1 circle 1 1 x 2\n", 2, 'circle radius: "x" is not a number'),
    ("duration 2\n# fine so far\ntarget 1 spiral\n", 3, 'unknown path kind "spiral"'),
    ("target 1 circle 1 1 1 2\n", 1, "no `duration SECONDS` line"),
    ("duration 2\ntarget 1 keys linear\n0 1 1\n1 2\n", 4, "keyframe line (t x y) needs 3 fields, found 2"),
    ("duration 2\ntarget 1 keys linear\n1 1 1\n0.5 2 2\n", 4, "does not come after the previous keyframe's time 1"),
    ("duration 2\ntarget 9 circle 1 1 1 2\n", 2, "target 9: the scenario has 4 targets"),
    ("duration 2\nstart circle 4 3 5 2\n", 2, "start point's path spans"),
    (b"duration 2\ntarget 1 circle 1 1 1 \xff\n", 2, "line is not valid UTF-8 text"),
]


@pytest.mark.parametrize(("text", "line", "message"), MALFORMED)
def test_malformed_motions_are_refused_with_their_line(cli, tmp_path: Path, text: str | bytes, line: int, message: str) -> None:
    p = tmp_path / "m.txt"
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    r = cli("track", "report-example", "m.txt", "-o", "f.jsonl")
    assert r.returncode == 2
    assert r.stderr.startswith(f"treeik: m.txt:{line}: ")
    assert message in r.stderr
    assert "Traceback" not in r.stderr and "panicked" not in r.stderr
    assert not (tmp_path / "f.jsonl").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--budget-evals", "10", "--budget-ms", "1"], "not allowed with argument"),
        (["--budget-evals", "0"], "--budget-evals: must be between 1 and 1000000000, got 0"),
        (["--strategy", "spiral"], 'unknown tracking planner "spiral"; choose one of: restart, warm, predict'),
        (["--planner", "spiral"], 'unknown tracking planner "spiral"'),
        (["--fps", "0"], "--fps: must be in (0, 1000], got 0"),
        (["--fps", "1001"], "--fps: must be in (0, 1000]"),
        (["--max-joint-speed", "0"], "--max-joint-speed: must be in (0, "),
        (["--population", "1"], "--population: must be between 2 and"),
    ],
)
def test_bad_options_exit_2(cli, args: list[str], message: str) -> None:
    r = cli("track", "report-example", "circle", *args)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr


def test_a_milliseconds_budget_runs(cli, tmp_path: Path) -> None:
    # What each frame reaches depends on the machine's speed; only its shape is checked.
    r = cli("track", "report-example", "circle", "--budget-ms", "0.5", "--frames", "20", "-o", "f.jsonl")
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "f.jsonl")
    assert len(rows) == 20 and all(row["evaluations"] >= 1 for row in rows)
    assert "budget 0.5 ms per frame" in r.stderr


def test_track_then_render_animates_every_frame(cli, tmp_path: Path) -> None:
    assert cli("track", "report-example", "circle", "--frames", "24", "-o", "f.jsonl").returncode == 0
    r = cli("render", "report-example", "--frames", "f.jsonl", "-o", "anim.svg")
    assert r.returncode == 0, r.stderr
    root = ET.parse(tmp_path / "anim.svg").getroot()
    limb = root.find(f"{SVG}path[@class='limb']")
    assert limb is not None
    (d,) = [a for a in limb.findall(f"{SVG}animate") if a.get("attributeName") == "d"]
    assert len(d.get("values", "").split(";")) == 24
    assert d.get("dur") == "0.8s"


# ---------------------------------------------------------------- Python API


def test_the_tracker_steps_while_the_caller_loops() -> None:
    sc = treeik.load_scenario("report-example")
    m = treeik.Motion.load("circle")
    t = treeik.Tracker(sc, m, strategy="warm", budget_evals=30, seed=4)
    assert (t.strategy, t.seed, t.frame, t.fps, t.budget_evals, t.budget_ms) == ("warm", 4, 0, 30.0, 30, None)
    frames = []
    while t.frame < 10:
        frames.append(t.step())
    assert [f.frame for f in frames] == list(range(10))
    assert t.time == pytest.approx(10 / 30)
    assert t.evaluations == sum(f.evaluations for f in frames)
    f = frames[-1]
    assert f.targets == m.scenario_at(sc, f.time).targets
    assert f.feasible and f.max_distance <= 1e-6
    assert f.to_dict()["angles"] == f.angles.tolist()
    assert t.frame_scenario().targets == m.scenario_at(sc, 10 / 30).targets


def test_targets_and_start_set_by_the_caller() -> None:
    sc = treeik.load_scenario("report-example")
    t = treeik.Tracker(sc, budget_evals=60, seed=1)  # no motion: the scenario stays still
    assert t.step().max_distance <= 1e-6
    t.set_target(3, (6.0, 4.0))  # RR pointing up from the end of R
    # the limb moves to the new target over frames, never by more than max_step a frame
    for _ in range(40):
        f = t.step()
        assert f.targets[3] == (6.0, 4.0) and f.targets[:3] == sc.targets[:3]
        assert f.feasible and f.swept and f.step <= t.max_step + 1e-9
        if f.max_distance <= 1e-6:
            break
    assert f.max_distance <= 1e-6
    ev = t.frame_scenario().evaluate(f.angles.tolist(), objective="squared")
    assert ev.max_distance == f.max_distance
    t.set_targets([(1, 1), (5, 1), (6, 1), (7, 5)])
    t.set_start((3.0, 4.9))
    assert t.step().start == (3.0, 4.9)
    t.clear_overrides()
    assert t.step().start == sc.start
    with pytest.raises(treeik.ConfigError) as e:
        t.set_targets([(1, 1)])
    assert e.value.field == "targets"  # type: ignore[attr-defined]
    with pytest.raises(treeik.ConfigError) as e:
        t.set_start((99, 1))
    assert e.value.field == "start"  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"planner": "spiral"}, "planner"),
        ({"strategy": "spiral"}, "planner"),  # the older name of the planner
        ({"planner": "warm", "strategy": "warm"}, "planner"),
        ({"max_joint_speed": 0.0}, "max_joint_speed"),
        ({"max_joint_speed": float("nan")}, "max_joint_speed"),
        ({"budget_evals": 0}, "budget_evals"),
        ({"budget_evals": 5, "budget_ms": 1.0}, "budget"),
        ({"budget_ms": 0.0}, "budget_ms"),
        ({"fps": -1.0}, "fps"),
        ({"population": 1}, "population"),
    ],
)
def test_bad_tracker_parameters_name_their_field(kwargs: dict, field: str) -> None:
    with pytest.raises(treeik.ConfigError) as e:
        treeik.Tracker(treeik.load_scenario("report-example"), **kwargs)
    assert e.value.field == field  # type: ignore[attr-defined]


def test_a_cancelled_tracker_still_answers_each_frame() -> None:
    token = treeik._core.CancelToken()
    token.cancel()
    t = treeik.Tracker(treeik.load_scenario("chain-and-unbalanced"), treeik.Motion.load("figure-eight"), cancel=token)
    f = t.step()
    assert f.interrupted and f.evaluations >= 1 and len(f.angles) == 10

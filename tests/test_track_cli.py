"""``treeik track`` as its users meet it: the tracking flags and their bounds come from the core's
tracking parameter table, the run goes through the driver, a motion written for another scenario
is refused, frames reach a terminal only when asked, Ctrl+C keeps the frames tracked so far, and
the joint-speed limit holds in every row."""

from __future__ import annotations

import json
import math
import os
import pty
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import treeik
from treeik import cli, schema, tracking
from treeik._core import check_track_config

NUMERIC = [p for p in schema.track_parameters() if p.type in ("int", "float")]


def _rows(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def _core_accepts(name: str, value: float) -> bool:
    try:
        check_track_config({name: value})
    except treeik.ConfigError:
        return False
    return True


def _cli_accepts(name: str, value: float) -> bool:
    parser = cli.build_parser()
    flag = "--" + name.replace("_", "-")
    try:
        parser.parse_args(["track", "report-example", "circle", flag, repr(value)])
    except SystemExit as e:
        return e.code == 0
    return True


def _edges(p: schema.Parameter) -> list[float]:
    """Values at and just past each end of the parameter's range."""
    assert p.minimum is not None and p.maximum is not None
    if p.type == "int":
        return [p.minimum - 1, p.minimum, p.minimum + 1, p.maximum - 1, p.maximum, p.maximum + 1]
    lo, hi = float(p.minimum), float(p.maximum)
    return [math.nextafter(lo, -math.inf), lo, math.nextafter(lo, math.inf), hi, math.nextafter(hi, math.inf)]


@pytest.mark.parametrize("p", NUMERIC, ids=[p.name for p in NUMERIC])
def test_every_tracking_flag_accepts_exactly_what_the_core_accepts(
    p: schema.Parameter, capsys: pytest.CaptureFixture[str]
) -> None:
    for v in _edges(p):
        value = int(v) if p.type == "int" else v
        assert _cli_accepts(p.name, value) == _core_accepts(p.name, value), (p.name, value)
    capsys.readouterr()


@pytest.mark.parametrize("p", NUMERIC, ids=[p.name for p in NUMERIC])
def test_the_api_accepts_exactly_what_the_core_accepts(p: schema.Parameter) -> None:
    sc = treeik.load_scenario("report-example")
    for v in _edges(p):
        value = int(v) if p.type == "int" else v
        try:
            treeik.Tracker(sc, **{p.name: value}, seed=1)
            api = True
        except treeik.ConfigError as e:
            assert e.field == p.name  # type: ignore[attr-defined]
            api = False
        assert api == _core_accepts(p.name, value), (p.name, value)


def test_the_flags_and_their_help_come_from_the_table(cli: Any) -> None:
    r = cli("track", "--help")
    for p in schema.track_parameters():
        if p.name != "walls":
            assert "--" + p.name.replace("_", "-") in r.stdout, p.name
    assert "--strategy" in r.stdout and "older name" in r.stdout
    assert "--max-joint-speed" in r.stdout and "--time-limit" in r.stdout


def test_a_motion_written_for_another_scenario_is_refused_unless_asked(cli: Any, tmp_path: Path) -> None:
    r = cli("track", "report-example", "figure-eight", "-o", "f.jsonl")
    assert r.returncode == 2
    assert "written for scenario chain-and-unbalanced" in r.stderr and "--any-scenario" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "f.jsonl").exists()
    # circle names report-example: a copy of the scenario under its own stem is the same scenario
    (tmp_path / "report-example.txt").write_bytes(treeik.bundled.bundled_path("report-example").read_bytes())
    ok = cli("track", "report-example.txt", "circle", "--frames", "3", "-o", "g.jsonl")
    assert ok.returncode == 0, ok.stderr


def test_any_scenario_tracks_a_motion_that_fits(cli: Any, tmp_path: Path) -> None:
    # figure-eight moves two targets of chain-and-unbalanced; deep-tree has more, so it fits
    r = cli("track", "deep-tree", "figure-eight", "--any-scenario", "--frames", "4", "-o", "f.jsonl")
    assert r.returncode == 0, r.stderr
    assert len(_rows(tmp_path / "f.jsonl")) == 4


def test_a_terminal_gets_the_summary_and_no_frames_unless_asked(tmp_path: Path) -> None:
    def run(*extra: str) -> tuple[int, str]:
        leader, follower = pty.openpty()
        try:
            p = subprocess.run(
                [sys.executable, "-m", "treeik.cli", "track", "report-example", "circle", "--frames", "5", *extra],
                stdout=follower,
                stderr=subprocess.PIPE,
                stdin=subprocess.DEVNULL,
                cwd=tmp_path,
                timeout=120,
            )
        finally:
            os.close(follower)
        out = b""
        try:
            while chunk := os.read(leader, 65536):
                out += chunk
        except OSError:  # the terminal's other end is closed: everything was read
            pass
        os.close(leader)
        assert p.returncode == 0, p.stderr
        return p.returncode, out.decode() + p.stderr.decode()

    _, quiet = run()
    assert '"frame"' not in quiet and "frames not written: give -o FRAMES.jsonl (or -o - for the terminal)" in quiet
    _, loud = run("-o", "-")
    assert loud.count('"frame":') == 5


def test_the_summary_reports_the_motions_continuity(cli: Any, tmp_path: Path) -> None:
    r = cli("track", "report-example", "circle", "--frames", "40", "--budget-evals", "60", "--seed", "2", "-o", "f.jsonl")
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "f.jsonl")
    s = tracking.summarise(treeik.load_scenario("report-example"), rows)
    assert f"largest step {s['largest_step']:.3g} degrees" in r.stderr
    assert f"{int(s['jumps'])} jumps over 20, {int(s['swept_crossings'])} swept crossings" in r.stderr
    assert "forced transitions" in r.stderr and "offline (mean over frames)" in r.stderr
    assert s["largest_step"] == max(row["step"] for row in rows[1:])


@pytest.mark.parametrize("speed", [15.0, 60.0])
def test_with_a_joint_speed_limit_every_step_is_within_it_and_clear(cli: Any, tmp_path: Path, speed: float) -> None:
    # behind-obstacle asks for a change of configuration: the limb must go round, slowly
    r = cli(
        "track", "chain-and-unbalanced", "behind-obstacle", "--max-joint-speed", str(speed),
        "--frames", "150", "--seed", "1", "-o", "f.jsonl",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "f.jsonl")
    assert len(rows) == 150
    limit = speed / 30.0
    assert all(row["step"] <= limit + 1e-9 for row in rows)
    assert all(row["swept"] and row["feasible"] for row in rows)
    # the rows' own step is the largest joint change (free joints the short way round)
    changes = tracking.joint_changes(treeik.load_scenario("chain-and-unbalanced"), [row["angles"] for row in rows])
    assert max(abs(c - row["step"]) for c, row in zip(changes, rows[1:], strict=True)) <= 1e-9


def test_ctrl_c_keeps_the_frames_tracked_so_far(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    seen = {"n": 0}
    original = tracking.Frames.on_step

    def on_step(self: tracking.Frames, engine: Any, frame: Any) -> None:
        original(self, engine, frame)
        seen["n"] += 1
        if seen["n"] == 7:
            raise KeyboardInterrupt  # Ctrl+C as the seventh frame is kept

    monkeypatch.setattr(tracking.Frames, "on_step", on_step)
    out = tmp_path / "f.jsonl"
    code = cli.main(["track", "report-example", "circle", "--frames", "50", "--seed", "1", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 130
    assert f"interrupted after 7 of 50 frames; the 7 frames tracked are in {out}" in err
    assert [r["frame"] for r in _rows(out)] == list(range(7))


def test_a_time_limit_stops_the_run_and_keeps_its_frames(cli: Any, tmp_path: Path) -> None:
    r = cli("track", "deep-tree", "circle", "--any-scenario", "--frames", "100000", "--time-limit", "0.5", "-o", "f.jsonl")
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "f.jsonl")
    assert 1 <= len(rows) < 100000
    assert f"stopped at the time limit after {len(rows)} of 100000 frames" in r.stderr


def test_rows_carry_the_documented_fields_in_order() -> None:
    from treeik.frames import FRAME_FIELDS

    t = treeik.Tracker(treeik.load_scenario("report-example"), treeik.Motion.load("circle"), seed=1)
    rows = [t.step().to_dict() for _ in range(3)]
    assert all(list(r) == FRAME_FIELDS for r in rows)
    assert rows[0]["step"] == 0 and rows[0]["swept"] is True and rows[0]["transition"] is False
    assert rows[2]["step"] == pytest.approx(3.0)  # the circle turns RR by 3 degrees a frame


def test_a_known_initial_pose_is_followed_from_the_first_frame(cli: Any, tmp_path: Path) -> None:
    sc = treeik.load_scenario("report-example")
    solved = cli("solve", "report-example", "--seed", "1", "-o", "sol.json")
    assert solved.returncode == 0, solved.stderr
    start = [e["angle"] for e in json.loads((tmp_path / "sol.json").read_text())["edges"]]
    t = treeik.Tracker(sc, treeik.Motion.load("circle"), seed=1, initial_pose=start)
    first = t.step()
    # the first frame moves from the given pose under the contract, within the step limit
    assert first.swept and first.step <= t.max_step + 1e-9 and first.feasible
    r = cli("track", "report-example", "circle", "--initial-pose", "sol.json", "--frames", "5", "--seed", "1", "-o", "f.jsonl")
    assert r.returncode == 0, r.stderr
    assert _rows(tmp_path / "f.jsonl")[0]["step"] == pytest.approx(first.step)


@pytest.mark.parametrize(
    ("pose", "message"),
    [
        ([0.0] * 5, "needs 6 angles (one per edge), got 5"),
        ([float("nan")] + [0.0] * 5, "is not a finite number"),
    ],
)
def test_a_bad_initial_pose_is_refused_naming_the_field(pose: list[float], message: str) -> None:
    with pytest.raises(treeik.ConfigError) as e:
        treeik.Tracker(treeik.load_scenario("report-example"), initial_pose=pose)
    assert e.value.field == "initial_pose" and message in str(e.value)  # type: ignore[attr-defined]


def test_an_initial_pose_is_refused_after_the_first_frame_or_when_infeasible() -> None:
    sc = treeik.load_scenario("report-example")
    t = treeik.Tracker(sc, seed=1)
    t.step()
    with pytest.raises(treeik.ConfigError, match="initial_pose: only before the first frame"):
        t.set_initial_pose([0.0] * sc.dof)
    blocked = next(  # a pose of the fan of straight poses that meets an obstacle
        [float(a)] * sc.dof for a in range(0, 360, 5) if sc.evaluate([float(a)] * sc.dof).violations > 0
    )
    with pytest.raises(treeik.ConfigError, match="infeasible in the first frame"):
        treeik.Tracker(sc, initial_pose=blocked)

"""Round three, numbers (issue 25, failure 2): angles beyond ±1e6 degrees and coordinates beyond
±1e9 are refused at their field by every reader (solution, frames, checkpoint, the Python API, the
shared check for strategy output), and no NaN or infinity reaches a score, a verdict or an SVG."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import treeik
from treeik import Engine, PoseError
from treeik.poses import check_poses

CHAIN = treeik.Scenario.from_parts(10, 10, (5, 5), [(5, 9)], [("L", 2, 0, 360), ("LL", 2, 0, 360)])
HUGE = (9e307, 1e308, 2e6, -1e7, float("inf"), float("nan"))


@pytest.mark.parametrize("huge", HUGE)
def test_the_api_refuses_a_huge_angle_with_the_edge_named(huge: float) -> None:
    with pytest.raises(PoseError, match='angle of edge "L"'):
        CHAIN.evaluate([huge, huge])
    with pytest.raises(PoseError, match='angle of edge "L"'):
        CHAIN.evaluate({"L": huge, "LL": 0.0})
    with pytest.raises(PoseError, match='angle of edge "LL"'):
        CHAIN.evaluate_many(np.array([[0.0, 0.0], [0.0, huge]]))
    with pytest.raises(PoseError, match='angle of edge "L"'):
        CHAIN.statistics(np.array([[huge, 0.0]]))
    with pytest.raises(PoseError, match=r"strategy output\[1\]\[0\] \(edge L\)"):
        check_poses(CHAIN, [[0.0, 0.0], [huge, 0.0]], "strategy output")


def test_angles_within_the_range_are_evaluated_as_before() -> None:
    """The control: at the bound and inside it, poses evaluate, with finite figures."""
    for pose in ([1e6, -1e6], [359.0, 1.0], [-720.0, 720.0]):
        ev = CHAIN.evaluate(pose)
        assert np.isfinite(ev.score) and np.isfinite(ev.segments).all()
        scores, _ = CHAIN.evaluate_many(np.array([pose]))
        assert scores[0] == ev.score
        assert check_poses(CHAIN, pose).shape == (1, 2)
    wide = treeik.Scenario.from_parts(10, 10, (5, 5), [(5, 9)], [("L", 2, -1e9, 1e9)])  # free, limits beyond 1e6
    assert np.isfinite(wide.evaluate([-999_999_675.0]).score)
    with pytest.raises(PoseError, match=r"outside the range of a pose's angles, \[-1000000000, 1000000000\]"):
        wide.evaluate([2e9])
    limited = treeik.Scenario.from_parts(10, 10, (5, 5), [(5, 9)], [("L", 2, 2e6, 2e6 + 10)])
    assert np.isfinite(limited.evaluate([2e6 + 5]).score)  # a limited joint's angle: within its limits
    scores, _ = limited.evaluate_many(np.array([[2e6 + 5]]))
    assert np.isfinite(scores[0])


def test_check_poses_refuses_garbage_with_what_was_expected() -> None:
    with pytest.raises(PoseError, match=r"must hold numbers .* got dtype object"):
        check_poses(CHAIN, np.array([[0, "x"]], dtype=object))
    with pytest.raises(PoseError, match=r"must have shape \(n, 2\), one angle per edge, got 3x3"):
        check_poses(CHAIN, np.zeros((3, 3)))
    with pytest.raises(PoseError, match="must have shape"):
        check_poses(CHAIN, 5.0)
    limited = treeik.Scenario.from_parts(10, 10, (5, 5), [(5, 9)], [("L", 2, 0, 90)])
    with pytest.raises(PoseError, match=r"poses\[0\]\[0\] \(edge L\): 100 is outside the joint's limits \[0, 90\]"):
        check_poses(limited, [100.0])


def test_render_refuses_a_solution_with_huge_angles_and_writes_no_svg(cli, tmp_path: Path) -> None:
    sol = tmp_path / "s.json"
    for huge in (1e308, 9e307, 1e7):
        sol.write_text(json.dumps({"edges": [{"path": p, "angle": huge} for p in ("L", "LL", "LR", "R", "RL", "RR")]}))
        r = cli("render", "report-example", "--solution", sol, "-o", "b.svg")
        assert r.returncode == 2, r.stderr
        assert 'angle of edge "L"' in r.stderr and "Traceback" not in r.stderr, r.stderr
        assert not (tmp_path / "b.svg").exists()
    # The control: the same document with ordinary angles is drawn, without nan or inf.
    angles = {"L": 180, "LL": 90, "LR": 270, "R": 90, "RL": 90, "RR": 0}
    sol.write_text(json.dumps({"edges": [{"path": p, "angle": a} for p, a in angles.items()]}))
    r = cli("render", "report-example", "--solution", sol, "-o", "b.svg")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "b.svg").read_text()
    assert "nan" not in text and "inf" not in text


def _checkpoint(tmp_path: Path) -> tuple[Path, dict]:
    e = Engine(treeik.load_scenario("report-example"), preset="report", seed=1, population=8, tournament=2)
    e.step(2)
    path = tmp_path / "ck.json"
    e.save(path)
    return path, json.loads(path.read_text())


@pytest.mark.parametrize("huge", [1e308, 9e307, 2e6])
def test_a_checkpoint_with_a_huge_angle_is_refused(tmp_path: Path, huge: float) -> None:
    path, doc = _checkpoint(tmp_path)
    doc["population"][3][0] = huge
    path.write_text(json.dumps(doc))
    with pytest.raises(treeik.DocumentError, match=r'individual 3: angle of edge "L": .* is outside the range'):
        Engine.load(path)


def test_the_control_checkpoint_loads(tmp_path: Path) -> None:
    path, doc = _checkpoint(tmp_path)
    doc["population"][3][0] = 1e6  # at the bound: accepted
    path.write_text(json.dumps(doc))
    assert Engine.load(path).generation == 2


def test_no_reader_accepts_huge_coordinates_as_feasible(tmp_path: Path) -> None:
    """Scenario text (and from_parts, which writes it) refuses coordinates beyond ±1e9 at their line;
    the frames reader refuses them at theirs (tests/test_reliability3_frames.py)."""
    with pytest.raises(treeik.ScenarioError, match="1e9|1e\\+09|magnitude"):
        treeik.Scenario.from_parts(10, 10, (5, 5), [(1e308, 9)], [("L", 2, 0, 360)])
    with pytest.raises(treeik.ScenarioError):
        treeik.Scenario.from_parts(10, 10, (5, 5), [(5, 9)], [("L", 2, 0, 360)], [(0, 0, 9e307, 1)])


def test_numbers_in_messages_are_bounded(cli, tmp_path: Path) -> None:
    r = cli("track", "report-example", "circle", "--fps", "1e308")
    assert r.returncode == 2 and "got 1e308" in r.stderr and len(r.stderr.splitlines()[0]) < 120, r.stderr[:400]
    with pytest.raises(treeik.ConfigError) as e:
        Engine(treeik.load_scenario("report-example"), preset="report", infeasible_share=1e308)
    assert "1e308" in str(e.value) and len(str(e.value)) < 120
    (tmp_path / "m.txt").write_text("duration 1e300\n")
    r = cli("track", "report-example", "m.txt")
    assert r.returncode == 2 and len(r.stderr) < 300 and "Traceback" not in r.stderr, r.stderr[:400]

"""Pose evaluation through the Python API: hand-computed poses, walls, pose
errors, the bundled reference solutions, and property tests."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import treeik
from conftest import REPORT_SOLUTION
from hypothesis import given, settings
from hypothesis import strategies as st
from treeik import PoseError, Scenario, TreeikError
from treeik.solution import parse_solution, solution_document


@pytest.fixture(scope="module")
def report() -> Scenario:
    return treeik.load_scenario("report-example")


def test_report_exact_solution(report: Scenario) -> None:
    for objective in ("linear", "squared"):
        ev = report.evaluate(REPORT_SOLUTION, objective=objective)
        assert ev.score == 0.0
        assert ev.violations == 0
        assert ev.feasible
        assert ev.max_distance == 0.0
        assert ev.objective == objective
        assert ev.leaves == ["LL", "LR", "RL", "RR"]
        assert ev.leaf_distances.tolist() == [0.0, 0.0, 0.0, 0.0]
        assert ev.segments.shape == (6, 4)
        assert ev.segments.tolist() == [
            [3.0, 5.0, 3.0, 1.0],  # L
            [3.0, 1.0, 1.0, 1.0],  # LL
            [3.0, 1.0, 5.0, 1.0],  # LR
            [3.0, 5.0, 6.0, 5.0],  # R
            [6.0, 5.0, 6.0, 1.0],  # RL
            [6.0, 5.0, 7.0, 5.0],  # RR
        ]
        assert ev.edge_violations.tolist() == [0] * 6
        assert ev.subtree_scores == dict.fromkeys(report.paths, 0.0)
        assert ev.subtree_violations == dict.fromkeys(report.paths, 0)
    # The same pose as a sequence in depth-first order, and as a numpy vector.
    angles = [REPORT_SOLUTION[p] for p in report.paths]
    assert report.evaluate(angles).score == 0.0
    assert report.evaluate(np.array(angles)).score == 0.0


def test_report_pose_off_by_one_joint(report: Scenario) -> None:
    # RR turned to 90 (direction 180): from (6, 5) up to (6, 4), between the second
    # and third boxes (x 4..5 and 7..8); its target (7, 5) is then sqrt(2) away.
    pose = dict(REPORT_SOLUTION, RR=90.0)
    ev = report.evaluate(pose)
    assert ev.segments[5].tolist() == [6.0, 5.0, 6.0, 4.0]
    assert ev.leaf_distances[3] == pytest.approx(math.sqrt(2), abs=1e-15)
    assert ev.score == pytest.approx(math.sqrt(2), abs=1e-15)
    # RR overlaps RL's first stretch, but edges are not checked against each other.
    assert ev.violations == 0
    sq = report.evaluate(pose, objective="squared")
    assert sq.score == pytest.approx(2.0, abs=1e-14)
    assert sq.subtree_scores["R"] == pytest.approx(2.0, abs=1e-14)
    assert sq.subtree_scores["L"] == 0.0


def test_report_pose_through_a_box(report: Scenario) -> None:
    # L at 180 passes x = 3 between the boxes; turned to 135 it heads up-right
    # from (3, 5) along y = 8 - x: through the corner (4, 4) of the second box
    # (x 4..5, y 2..4), meeting its bottom and left sides, then across its right
    # side at (5, 3): three violations.
    pose = dict(REPORT_SOLUTION, L=135.0)
    ev = report.evaluate(pose)
    x1, y1, x2, y2 = ev.segments[0].tolist()
    assert (x1, y1) == (3.0, 5.0)
    assert (x2, y2) == pytest.approx(
        (3 + 4 * math.sin(math.radians(135)), 5 + 4 * math.cos(math.radians(135)))
    )
    assert ev.edge_violations[0] == 3
    assert ev.subtree_violations["L"] == ev.violations - ev.subtree_violations["R"]
    assert not ev.feasible


def test_limited_joint_chain() -> None:
    sc = Scenario.parse("10\n10\n5 5\n7,8 3,2\nL 2 -90 90\nLL 1 0 90\nLLL 1 -45 45\n")
    ev = sc.evaluate({"L": 90, "LL": 90, "LLL": -45}, objective="squared")
    r = math.sqrt(0.5)
    seg = ev.segments
    assert seg[0].tolist() == [5.0, 5.0, 7.0, 5.0]
    assert seg[1].tolist() == [7.0, 5.0, 7.0, 4.0]
    assert seg[2].tolist() == pytest.approx([7.0, 4.0, 7.0 + r, 4.0 - r], abs=1e-12)
    d = math.hypot(7 + r - 7.8, 4 - r - 3.2)
    assert ev.score == pytest.approx(d * d, abs=1e-12)
    for bad in ({"L": 91, "LL": 0, "LLL": 0}, {"L": 0, "LL": -1, "LLL": 0}, [0, 0, 45.5]):
        with pytest.raises(PoseError, match="outside the joint's limits"):
            sc.evaluate(bad)
    assert sc.evaluate([-90, 90, 45]).violations == 0


def test_unbalanced_tree() -> None:
    sc = Scenario.parse(
        "10\n10\n5 2\n7 4\n7 9\n0 6\n"
        "R 2 0 360\nLRR 1 -180 180\nLRL 1 -180 180\nLR 2 -180 180\nL 3 0 360\n6 4 6 6\n"
    )
    assert sc.paths == ["L", "LR", "LRL", "LRR", "R"]
    assert sc.leaves == ["LRL", "LRR", "R"]
    assert [e.leaf for e in sc.edges] == [False, False, True, True, True]
    ev = sc.evaluate({"L": 0, "LR": 90, "LRL": 90, "LRR": -90, "R": 270})
    assert ev.segments.tolist() == [
        [5.0, 2.0, 5.0, 5.0],
        [5.0, 5.0, 7.0, 5.0],
        [7.0, 5.0, 7.0, 4.0],
        [7.0, 5.0, 7.0, 6.0],
        [5.0, 2.0, 3.0, 2.0],
    ]
    assert ev.leaf_distances.tolist() == [0.0, 3.0, 5.0]
    assert ev.score == 8.0
    assert ev.subtree_scores == {"L": 3.0, "LR": 3.0, "LRL": 0.0, "LRR": 3.0, "R": 5.0}
    assert ev.violations == 1
    assert ev.edge_violations.tolist() == [0, 1, 0, 0, 0]
    assert ev.subtree_violations == {"L": 1, "LR": 1, "LRL": 0, "LRR": 0, "R": 0}
    assert sc.evaluate({"L": 0, "LR": 90, "LRL": 90, "LRR": -90, "R": 270}, objective="squared").score == 34.0


@pytest.mark.parametrize("angle", [0.0, 90.0, 180.0, 270.0])
def test_walls_on_and_off(angle: float) -> None:
    # One edge from the centre of a 4 x 4 board reaching a border.
    sc = Scenario.parse("4\n4\n2 2\n0 0\nL 2 0 360\n")
    assert sc.evaluate([angle]).violations == 1
    assert sc.evaluate([angle], walls=False).violations == 0
    scores, violations = sc.evaluate_many(np.array([[angle]]), walls=True)
    assert violations.tolist() == [1]
    assert sc.evaluate_many(np.array([[angle]]), walls=False)[1].tolist() == [0]


def test_corner_meets_two_walls() -> None:
    sc = Scenario.parse(f"4\n4\n2 2\n0 0\nL {2 * math.sqrt(2)!r} 0 360\n")
    assert sc.evaluate([45.0]).violations == 2
    assert sc.evaluate([45.0], walls=False).violations == 0


def test_pose_errors(report: Scenario) -> None:
    with pytest.raises(PoseError, match="needs 6 angles"):
        report.evaluate([0.0] * 5)
    with pytest.raises(PoseError, match='no edge has the path "X"'):
        report.evaluate(dict(REPORT_SOLUTION, X=1.0))
    partial = dict(REPORT_SOLUTION)
    del partial["RR"]
    with pytest.raises(PoseError, match='no angle given for edge "RR"'):
        report.evaluate(partial)
    with pytest.raises(PoseError, match="not a finite number"):
        report.evaluate([0.0, 0.0, 0.0, math.inf, 0.0, 0.0])
    with pytest.raises(PoseError):
        report.evaluate("not angles")
    with pytest.raises(treeik.ConfigError, match="unknown objective") as info:
        report.evaluate(REPORT_SOLUTION, objective="cubic")
    assert info.value.field == "objective"
    with pytest.raises(PoseError):
        report.evaluate_many(np.zeros((3, 5)))
    with pytest.raises(PoseError, match="not a finite number"):
        report.evaluate_many(np.full((2, 6), np.nan))
    assert issubclass(PoseError, TreeikError)


def test_evaluate_many_shapes_and_types(report: Scenario) -> None:
    scores, violations = report.evaluate_many(np.zeros((0, 6)))
    assert scores.shape == (0,) and violations.shape == (0,)
    poses = np.array([[REPORT_SOLUTION[p] for p in report.paths]] * 3)
    scores, violations = report.evaluate_many(poses)
    assert scores.dtype == np.float64 and violations.dtype == np.uint32
    assert scores.tolist() == [0.0] * 3 and violations.tolist() == [0] * 3
    # A non-contiguous view gives the same answers.
    wide = np.zeros((3, 12))
    wide[:, ::2] = poses
    assert report.evaluate_many(wide[:, ::2])[0].tolist() == [0.0] * 3


# --- the bundled reference solutions ----------------------------------------------------------

SOLVABLE = [
    n for n in treeik.bundled_scenarios() if treeik.bundled_path(n).with_suffix(".solution.json").exists()
]


def test_every_solvable_scenario_has_a_reference() -> None:
    assert SOLVABLE == [n for n in treeik.bundled_scenarios() if n != "unreachable"]


@pytest.mark.parametrize("name", SOLVABLE)
def test_reference_solutions(name: str) -> None:
    sc = treeik.load_scenario(name)
    doc = json.loads(treeik.bundled_path(name).with_suffix(".solution.json").read_text())
    angles = parse_solution(doc, sc)
    ev = sc.evaluate(angles)  # raises PoseError if an angle is outside its limits
    assert ev.max_distance <= 1e-6
    assert ev.violations == 0
    for edge, a in zip(sc.edges, angles, strict=True):
        if edge.free:
            assert 0.0 <= a < 360.0, edge.path
        else:
            assert edge.min <= a <= edge.max, edge.path
    # The recorded figures are those of exactly these angles.
    assert doc["violations"] == 0 and doc["feasible"] is True
    assert doc["max_distance"] == pytest.approx(ev.max_distance, abs=1e-12)
    assert doc["score"] == pytest.approx(ev.score, abs=1e-12)
    for e, seg in zip(doc["edges"], ev.segments.tolist(), strict=True):
        assert e["start"] + e["end"] == pytest.approx(seg, abs=1e-9)


def test_solution_document_round_trip(report: Scenario) -> None:
    angles = [REPORT_SOLUTION[p] for p in report.paths]
    doc = solution_document(report, angles)
    assert json.loads(json.dumps(doc)) == doc
    assert parse_solution(doc, report) == angles
    assert doc["score"] == 0.0 and doc["feasible"] is True


# --- property tests -----------------------------------------------------------------------------


@st.composite
def scenario_and_poses(draw: st.DrawFn, margin: float = 0.0) -> tuple[str, list[list[float]], dict]:
    """A random valid scenario in a 40 x 40 region around (20, 20), and poses within its limits."""
    paths: list[str] = [draw(st.sampled_from(["L", "R"]))]
    for _ in range(draw(st.integers(0, 14))):
        child = draw(st.sampled_from(["", *paths])) + draw(st.sampled_from("LR"))
        if child not in paths:
            paths.append(child)
    leaves = [p for p in paths if p + "L" not in paths and p + "R" not in paths]
    coord = st.floats(min_value=0.0, max_value=40.0)
    edges = []
    for p in paths:
        length = draw(st.floats(min_value=0.1, max_value=3.0))
        if draw(st.booleans()):
            lo, hi = 0.0, 360.0
        else:
            lo = draw(st.floats(min_value=-180, max_value=180))
            hi = lo + draw(st.floats(min_value=0, max_value=300))
        edges.append((p, length, lo, hi))
    parts = {
        "start": (draw(st.floats(15, 25)), draw(st.floats(15, 25))),
        "targets": [(draw(coord), draw(coord)) for _ in leaves],
        "edges": edges,
        "obstacles": [tuple(draw(coord) for _ in range(4)) for _ in range(draw(st.integers(0, 40)))],
    }
    n_poses = draw(st.integers(1, 6))
    order = sorted(paths)
    limits = {p: (lo, hi) for p, _, lo, hi in edges}
    poses = [[draw(st.floats(*limits[p])) for p in order] for _ in range(n_poses)]
    return parts, poses, limits


def text_of(parts: dict, dx: float, dy: float, board: float) -> str:
    lines = [repr(board), repr(board), f"{parts['start'][0] + dx!r} {parts['start'][1] + dy!r}"]
    lines += [f"{x + dx!r} {y + dy!r}" for x, y in parts["targets"]]
    lines += [f"{p} {length!r} {lo!r} {hi!r}" for p, length, lo, hi in parts["edges"]]
    lines += [f"{a + dx!r} {b + dy!r} {c + dx!r} {d + dy!r}" for a, b, c, d in parts["obstacles"]]
    return "\n".join(lines) + "\n"


@settings(max_examples=100, deadline=None)
@given(scenario_and_poses(), st.floats(-500, 500), st.floats(-500, 500))
def test_translation_invariance_with_walls_off(case, dx: float, dy: float) -> None:
    parts, poses, _ = case
    # The board only has to hold the start point; the walls are off.
    a = Scenario.parse(text_of(parts, 600.0, 600.0, 1200.0))
    b = Scenario.parse(text_of(parts, 600.0 + dx, 600.0 + dy, 1200.0))
    for pose in poses:
        ea, eb = a.evaluate(pose, walls=False), b.evaluate(pose, walls=False)
        assert eb.score == pytest.approx(ea.score, rel=1e-9, abs=1e-9)
        assert eb.violations == ea.violations
        assert eb.edge_violations.tolist() == ea.edge_violations.tolist()
        moved = ea.segments + np.array([dx, dy, dx, dy])
        np.testing.assert_allclose(eb.segments, moved, rtol=0, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(scenario_and_poses(), st.floats(-100, 100), st.floats(-100, 100))
def test_translation_invariance_within_a_large_board_walls_on(case, dx: float, dy: float) -> None:
    # Everything lies within 100 of (220, 220) on a 500 x 500 board: the walls are never met.
    parts, poses, _ = case
    a = Scenario.parse(text_of(parts, 200.0, 200.0, 500.0))
    b = Scenario.parse(text_of(parts, 200.0 + dx, 200.0 + dy, 500.0))
    for pose in poses:
        ea, eb = a.evaluate(pose, objective="squared"), b.evaluate(pose, objective="squared")
        assert eb.score == pytest.approx(ea.score, rel=1e-9, abs=1e-9)
        assert eb.violations == ea.violations


@settings(max_examples=100, deadline=None)
@given(scenario_and_poses(), st.booleans(), st.sampled_from(["linear", "squared"]))
def test_evaluate_many_equals_one_by_one(case, walls: bool, objective: str) -> None:
    parts, poses, _ = case
    sc = Scenario.parse(text_of(parts, 0.0, 0.0, 40.0))
    scores, violations = sc.evaluate_many(np.array(poses), objective=objective, walls=walls)
    for i, pose in enumerate(poses):
        ev = sc.evaluate(pose, objective=objective, walls=walls)
        assert scores[i] == ev.score
        assert violations[i] == ev.violations


@settings(max_examples=100, deadline=None)
@given(scenario_and_poses(), st.booleans())
def test_linear_and_squared_agree(case, walls: bool) -> None:
    parts, poses, _ = case
    sc = Scenario.parse(text_of(parts, 0.0, 0.0, 40.0))
    for pose in poses:
        lin = sc.evaluate(pose, objective="linear", walls=walls)
        sq = sc.evaluate(pose, objective="squared", walls=walls)
        assert lin.leaf_distances.tolist() == sq.leaf_distances.tolist()
        assert lin.violations == sq.violations
        assert lin.score == pytest.approx(float(np.sum(lin.leaf_distances)), rel=1e-12, abs=1e-12)
        assert sq.score == pytest.approx(float(np.sum(sq.leaf_distances**2)), rel=1e-12, abs=1e-12)
        # Each node's subtree score sums its leaves'; the roots' sum is the score.
        roots = [p for p in sc.paths if len(p) == 1]
        assert sum(sq.subtree_scores[r] for r in roots) == pytest.approx(sq.score, rel=1e-12, abs=1e-12)
        assert sum(lin.subtree_violations[r] for r in roots) == lin.violations
        assert sum(lin.edge_violations.tolist()) == lin.violations

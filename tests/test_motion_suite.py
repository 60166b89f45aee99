"""The motion benchmark's generator (treeik.bench.motions) and its re-checks: small instances only."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import treeik
from treeik.bench import motions

FRAMES = 24
SMALL = ["depth3", "chain30", "moving"]


@pytest.fixture(scope="module", params=SMALL)
def inst(request: pytest.FixtureRequest) -> motions.Instance:
    return motions.instance(request.param, 0, frames=FRAMES)


def test_the_generator_is_deterministic_from_its_seed() -> None:
    a, b = motions.instance("depth3", 3, frames=FRAMES), motions.instance("depth3", 3, frames=FRAMES)
    assert a.scenario_text == b.scenario_text and a.motion_text == b.motion_text
    assert np.array_equal(a.reference, b.reference)
    c = motions.instance("depth3", 4, frames=FRAMES)
    assert c.motion_text != a.motion_text and not np.array_equal(c.reference, a.reference)


def test_the_reference_pose_is_exact_and_feasible_at_every_frame(inst: motions.Instance) -> None:
    assert inst.frames == FRAMES
    for k, t in enumerate(inst.times()):
        at = inst.motion.scenario_at(inst.scenario, float(t))
        e = at.evaluate(inst.reference[k])
        assert e.violations == 0, k
        assert np.all(e.leaf_distances <= 1e-9), (k, e.leaf_distances.max())
    assert motions.verify(inst) is None


def test_the_moving_obstacle_moves_and_stays_clear() -> None:
    inst = motions.instance("moving", 0, frames=FRAMES)
    assert any(p.startswith("obstacle") for p in inst.motion.parts)
    first = inst.motion.scenario_at(inst.scenario, 0.0).obstacles[-1]
    later = inst.motion.scenario_at(inst.scenario, 5 / inst.fps).obstacles[-1]
    assert first != later
    rows = [{"time": float(t), "angles": a} for t, a in zip(inst.times(), inst.reference, strict=True)]
    r = motions.recheck(inst.scenario, inst.motion, rows)
    assert r.exact.all() and not r.swept.any() and r.jumps == 0


def test_the_reference_step_bound_holds_and_limits_are_kept(inst: motions.Instance) -> None:
    cls = motions.CLASSES[inst.name.split("-")[0]]
    steps = motions.joint_steps(inst.scenario, np.vstack([inst.reference, inst.reference[:1]]))
    assert steps.max() <= cls.max_step + 1e-9
    assert inst.reference_step == pytest.approx(steps.max())
    free = motions.free_joints(inst.scenario)
    lo = np.array([e.min for e in inst.scenario.edges])
    hi = np.array([e.max for e in inst.scenario.edges])
    assert np.all((inst.reference >= lo) & (inst.reference <= hi) | free)


def test_limited_joints_stay_inside_their_limits() -> None:
    c = dataclasses.replace(motions.CLASSES["limits"], size=5, obstacles=5)
    inst = motions.instance(c, 0, frames=FRAMES)
    edges = inst.scenario.edges
    assert not any(e.free for e in edges)
    lo, hi = np.array([e.min for e in edges]), np.array([e.max for e in edges])
    assert np.all((inst.reference > lo) & (inst.reference < hi))
    assert motions.verify(inst) is None


def test_the_files_parse_and_fit_their_scenario(inst: motions.Instance, tmp_path: Path) -> None:
    scen, mot, ref = inst.save(tmp_path)
    sc = treeik.Scenario.load(scen)
    m = treeik.Motion.load(mot)
    m.check(sc)
    assert m.looping and m.duration == pytest.approx(inst.frames / inst.fps)
    assert sorted(m.parts) == sorted(inst.motion.parts)
    t = 7 / inst.fps
    assert m.scenario_at(sc, t).targets == inst.motion.scenario_at(inst.scenario, t).targets
    assert np.allclose(json.loads(ref.read_text())["angles"], inst.reference)


def test_verify_flags_a_reference_that_misses() -> None:
    inst = motions.instance("depth3", 0, frames=FRAMES)
    bad = dataclasses.replace(inst, reference=inst.reference + 1.0)
    assert "misses" in (motions.verify(bad) or "")


def _quadrant() -> treeik.Scenario:
    # One free edge of length 2 from (5, 5); a short obstacle across the 45-degree ray at (6, 6):
    # clear at 0 degrees (the edge along +y) and at 90 (along +x), met half way between.
    return treeik.Scenario.from_parts(10, 10, (5, 5), [(5, 7)], [("L", 2, 0, 360)], [(6.2, 5.8, 5.8, 6.2)])


def test_a_crafted_swept_crossing_and_jump_are_flagged() -> None:
    sc = _quadrant()
    rows = [{"time": 0.0, "angles": [0.0]}, {"time": 1 / 30, "angles": [90.0]}]
    r = motions.recheck(sc, None, rows)
    assert list(r.swept) == [True]
    assert r.jumps == 1 and r.steps[0] == pytest.approx(90.0)
    assert (r.violations == 0).all()  # both ends are feasible: only the move between them meets the obstacle


def test_free_joints_move_the_short_way_round() -> None:
    sc = _quadrant()
    # 0 -> 270 is a 90-degree turn the other way: it sweeps the empty quadrant.
    r = motions.recheck(sc, None, [{"time": 0.0, "angles": [0.0]}, {"time": 1 / 30, "angles": [270.0]}])
    assert list(r.swept) == [False] and r.steps[0] == pytest.approx(90.0)
    small = motions.recheck(sc, None, [{"time": 0.0, "angles": [359.0]}, {"time": 1 / 30, "angles": [1.0]}])
    assert small.steps[0] == pytest.approx(2.0) and small.jumps == 0 and not small.swept.any()


def test_an_obstacle_moving_through_a_still_limb_is_a_swept_crossing() -> None:
    sc = treeik.Scenario.from_parts(10, 10, (5, 5), [(5, 7)], [("L", 2, 0, 360)], [(3, 6, 3.5, 6)])
    text = "duration 1\nobstacle 1 1 keys linear\n0 3 6\n0.1 6.5 6\nobstacle 1 2 keys linear\n0 3.5 6\n0.1 7 6\n"
    m = treeik.Motion.parse(text)
    m.check(sc)
    rows = [{"time": 0.0, "angles": [0.0]}, {"time": 0.1, "angles": [0.0]}]
    r = motions.recheck(sc, m, rows)
    assert (r.violations == 0).all() and r.steps[0] == 0.0
    assert list(r.swept) == [True]
    assert not motions.recheck(sc, None, rows).swept.any()  # the same poses among still obstacles


def test_recheck_counts_rows_that_misreport() -> None:
    sc = _quadrant()
    rows = [
        {"time": 0.0, "angles": [0.0], "feasible": True, "max_distance": 0.0},
        {"time": 0.0, "angles": [45.0], "feasible": True, "max_distance": 0.0},  # it meets the obstacle
    ]
    assert motions.recheck(sc, None, rows).mismatches == 1


def _bench():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "track_bench.py"
    spec = importlib.util.spec_from_file_location("track_bench", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def test_tracked_rows_agree_with_the_recheck() -> None:
    bench = _bench()
    inst = motions.instance("depth3", 0, frames=FRAMES)
    case = bench.Case("depth3", inst.scenario, inst.motion, 5, inst.reference_step, True)
    assert bench.default_planner() in bench.planners()
    for planner in bench.planners():
        run = bench.run(case, planner, 0, 30, motions.SUBSTEPS)
        assert run["mismatches"] == 0 and len(run["error"]) == 5

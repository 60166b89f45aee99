"""The Python Engine API: stepping, population order, best and best feasible, segments,
solution documents, determinism, the GIL, checkpoints, cancellation and the fast preset's
correctness (presets, parameters and their errors: test_engine_params.py)."""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import treeik
from engine_cases import same_run, small, stats_key
from treeik import ConfigError, DocumentError, Engine, Scenario, Statistics, load_scenario
from treeik.generate import generate


@pytest.fixture(scope="module")
def report() -> Scenario:
    """The report's example scenario."""
    return load_scenario("report-example")


# --- stepping, history, population -----------------------------------------------------------


@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_step_counts_generations(report: Scenario, preset: str) -> None:
    e = Engine(report, preset=preset, seed=5, population=30, tournament=4)
    assert e.generation == 0
    assert len(e.history) == 1 and e.history[0].generation == 0
    # fast draws only a few individuals before its construction (docs/algorithm.md).
    initial = 30 if preset == "report" else len(e.population)
    assert e.history[0].evaluations == initial == e.evaluations
    assert e.step(0) == []
    stats = e.step(3)
    assert len(stats) == 3 and all(isinstance(s, Statistics) for s in stats)
    assert [s.generation for s in stats] == [1, 2, 3]
    assert e.generation == 3
    assert len(e.history) == e.generation + 1
    assert [s.generation for s in e.history] == [0, 1, 2, 3]
    assert [stats_key(s) for s in e.history[1:]] == [stats_key(s) for s in stats]
    assert stats_key(e.statistics()) == stats_key(stats[-1])
    assert e.history[-1].evaluations == e.evaluations
    evals = [s.evaluations for s in e.history]
    assert all(b > a for a, b in zip(evals, evals[1:], strict=False))
    secs = [s.seconds for s in e.history]
    assert all(b >= a >= 0 for a, b in zip(secs, secs[1:], strict=False))
    e.step()
    assert e.generation == 4


@pytest.mark.parametrize("n", [-1, 1.5, True, "2"])
def test_step_refuses_bad_counts(report: Scenario, n: Any) -> None:
    with pytest.raises(ConfigError, match="n:"):
        small(report).step(n)


def test_statistics_match_the_population(report: Scenario) -> None:
    e = small(report, population=50)
    e.step(4)
    st = e.statistics()
    assert set(st.to_dict()) == set(treeik.STATISTICS_FIELDS)
    pop = e.population
    scores = pop.scores
    viol = pop.violations.astype(float)
    assert st.best_score == scores[0]
    assert st.best_violations == pop.violations[0]
    assert st.mean_score == pytest.approx(scores.mean(), rel=1e-12)
    assert st.mean_violations == pytest.approx(viol.mean(), rel=1e-12)
    assert st.var_score == pytest.approx(scores.var(), rel=1e-9, abs=1e-15)
    assert st.var_violations == pytest.approx(viol.var(), rel=1e-9, abs=1e-15)
    # Originality: distinct angle vectors after rounding to 1e-9 degrees.
    distinct = {tuple(np.round(row / 1e-9).astype(np.int64)) for row in pop.angles}
    assert st.originality == pytest.approx(len(distinct) / len(pop))
    assert 0 < st.originality <= 1
    # Diversity: mean over joints of 1 - mean resultant length.
    rad = np.radians(pop.angles)
    resultant = np.hypot(np.sin(rad).mean(axis=0), np.cos(rad).mean(axis=0))
    assert st.diversity == pytest.approx(float(np.mean(1 - resultant)), abs=1e-12)
    bf = e.best_feasible
    if bf is None:
        assert st.best_feasible_score is None
        assert st.best_max_distance == e.best.max_distance
    else:
        assert st.best_feasible_score == bf.score
        assert st.best_max_distance == bf.max_distance


def test_initial_population_is_uniform_within_the_limits() -> None:
    sc = load_scenario("joint-limits")
    e = Engine(sc, preset="report", seed=4, population=400, tournament=4)
    a = e.population.angles
    for j, edge in enumerate(sc.edges):
        if edge.free:
            assert np.all((a[:, j] >= edge.min) & (a[:, j] < edge.min + 360))
        else:
            assert np.all((a[:, j] >= edge.min) & (a[:, j] <= edge.max))
            if edge.max > edge.min:
                # Spread over the range, not pinned to a bound.
                assert np.ptp(a[:, j]) > 0.8 * (edge.max - edge.min)


@pytest.mark.parametrize("preset", treeik.PRESETS)
@pytest.mark.parametrize("objective, walls", [("linear", True), ("squared", True), ("linear", False)])
def test_population_best_and_evaluate_agree(report: Scenario, preset: str, objective: str, walls: bool) -> None:
    e = Engine(report, preset=preset, seed=8, population=40, tournament=5, objective=objective, walls=walls)
    e.step(3)
    pop = e.population
    n, dof = pop.angles.shape
    assert (n, dof) == (40, report.dof)
    assert pop.scores.shape == (n,) and pop.violations.shape == (n,)
    # Best first: score ascending, then fewer violations.
    keys = list(zip(pop.scores.tolist(), pop.violations.tolist(), strict=True))
    assert keys == sorted(keys)
    for i in range(n):
        ev = report.evaluate(pop.angles[i], objective=objective, walls=walls)
        assert abs(ev.score - pop.scores[i]) <= 1e-12
        assert ev.violations == pop.violations[i]
    best = e.best
    np.testing.assert_array_equal(best.angles, pop.angles[0])
    assert best.score == pop.scores[0] and best.violations == pop.violations[0]
    assert best.feasible == (best.violations == 0)
    ev = report.evaluate(best.angles, objective=objective, walls=walls)
    assert abs(ev.score - best.score) <= 1e-12
    assert ev.violations == best.violations
    assert best.max_distance == pytest.approx(ev.max_distance, abs=1e-12)
    feasible = np.flatnonzero(pop.violations == 0)
    bf = e.best_feasible
    if feasible.size == 0:
        assert bf is None
    else:
        assert bf is not None and bf.feasible and bf.violations == 0
        np.testing.assert_array_equal(bf.angles, pop.angles[feasible[0]])
        assert bf.score == pop.scores[feasible[0]] == pop.scores[feasible].min()
        assert bf.score >= best.score


def test_no_walls_changes_violations_not_scores(report: Scenario) -> None:
    # With walls off, a pose sticking out of the board may be feasible; scores do not change.
    on = small(report, walls=True)
    off = small(report, walls=False)
    # Same seed, same initial angles: only the violation counts differ.
    np.testing.assert_array_equal(np.sort(on.population.scores), np.sort(off.population.scores))
    assert off.population.violations.sum() <= on.population.violations.sum()


def test_segments_match_evaluate(report: Scenario) -> None:
    e = small(report)
    e.step(2)
    segs = e.segments(5)
    assert segs.shape == (5, report.dof, 4)
    for i in range(5):
        np.testing.assert_allclose(segs[i], report.evaluate(e.population.angles[i]).segments, rtol=0, atol=1e-12)
    assert e.segments(0).shape == (0, report.dof, 4)
    # More than the population: the whole population.
    assert e.segments(1000).shape == (40, report.dof, 4)


@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_solution_document(report: Scenario, preset: str) -> None:
    e = Engine(report, preset=preset, seed=21, population=40, tournament=5)
    e.step(3)
    cfg = e.config
    doc = e.solution()
    assert doc["scenario"] == report.name
    assert e.solution("my-name")["scenario"] == "my-name"
    assert doc["seed"] == 21 and doc["preset"] == preset
    assert doc["objective"] == cfg["objective"]
    assert doc["generations"] == e.generation == 3
    assert doc["evaluations"] == e.evaluations
    assert doc["seconds"] == e.seconds >= 0
    chosen = e.best_feasible or e.best
    angles = [edge["angle"] for edge in doc["edges"]]
    np.testing.assert_array_equal(angles, chosen.angles)
    ev = report.evaluate(angles, objective=cfg["objective"])
    assert doc["score"] == ev.score
    assert abs(doc["score"] - chosen.score) <= 1e-12
    assert doc["violations"] == ev.violations == chosen.violations
    assert doc["feasible"] == (doc["violations"] == 0)
    assert doc["max_distance"] == ev.max_distance
    assert [edge["path"] for edge in doc["edges"]] == report.paths
    ends = {edge["path"]: edge["end"] for edge in doc["edges"]}
    for edge, seg in zip(doc["edges"], ev.segments, strict=True):
        parent = edge["path"][:-1]
        assert edge["start"] == (list(report.start) if not parent else ends[parent])
        assert edge["start"] + edge["end"] == pytest.approx(seg.tolist(), abs=1e-12)
        lim = report.edges[report.paths.index(edge["path"])]
        assert lim.min <= edge["angle"] <= lim.max
    assert [leaf["path"] for leaf in doc["leaves"]] == report.leaves
    for leaf, target in zip(doc["leaves"], report.targets, strict=True):
        assert leaf["target"] == list(target)
        end = ends[leaf["path"]]
        assert leaf["distance"] == pytest.approx(math.dist(end, target), abs=1e-12)
    assert doc["max_distance"] == pytest.approx(max(leaf["distance"] for leaf in doc["leaves"]), abs=1e-15)


# --- determinism -------------------------------------------------------------------------------


@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_same_seed_same_run_whatever_the_threads(preset: str) -> None:
    sc = load_scenario("narrow-passage")
    runs = []
    for threads in (1, 2, None):
        e = Engine(sc, preset=preset, seed=2024, population=60, tournament=6, threads=threads)
        e.step(8)
        runs.append(e)
    same_run(runs[0], runs[1])
    same_run(runs[0], runs[2])
    assert runs[0].history == runs[1].history  # Statistics equality ignores seconds


def test_different_seeds_differ(report: Scenario) -> None:
    a, b = small(report, seed=1), small(report, seed=2)
    assert not np.array_equal(a.population.angles, b.population.angles)


# --- the GIL ------------------------------------------------------------------------------------


def test_step_releases_the_gil() -> None:
    # With a long switch interval the interpreter never takes the GIL from a thread by
    # force, so the counting thread can run while the main thread is inside step()
    # only if step() releases the GIL.
    sc = load_scenario("deep-tree")
    e = Engine(sc, preset="report", seed=3, population=3000, tournament=10, threads=1)
    count = [0]
    running = threading.Event()
    done = threading.Event()

    def counter() -> None:
        running.set()
        while not done.is_set():
            count[0] += 1
            time.sleep(0)  # releases the GIL, so the main thread gets it back promptly

    old = sys.getswitchinterval()
    sys.setswitchinterval(100.0)
    t = threading.Thread(target=counter)
    try:
        t.start()
        running.wait()
        before = count[0]
        e.step(2)
        after = count[0]
    finally:
        done.set()
        t.join()
        sys.setswitchinterval(old)
    assert after > before


# --- checkpoints ------------------------------------------------------------------------------


@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_save_load_continues_bit_identically(tmp_path: Path, preset: str) -> None:
    sc = load_scenario("narrow-passage")
    e = Engine(sc, preset=preset, seed=77, population=40, tournament=5)
    e.step(3)
    path = tmp_path / "run.json"
    e.save(path)
    with_scenario = Engine.load(path, sc)
    without = Engine.load(path)
    for resumed in (with_scenario, without):
        assert resumed.generation == 3
        assert resumed.config == e.config
        assert resumed.seed == 77 and resumed.preset == preset
        assert resumed.seconds == e.seconds
    assert without.scenario.paths == sc.paths
    assert without.scenario.to_text().splitlines()[1:] == sc.to_text().splitlines()[1:]
    e.step(5)
    with_scenario.step(5)
    without.step(5)
    same_run(e, with_scenario)
    same_run(e, without)
    assert e.solution()["edges"] == without.solution()["edges"]


def test_load_refuses_another_scenario_and_garbage(tmp_path: Path, report: Scenario) -> None:
    e = small(report)
    e.step(1)
    path = tmp_path / "run.json"
    e.save(path)
    with pytest.raises(DocumentError, match="another scenario"):
        Engine.load(path, load_scenario("narrow-passage"))
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(DocumentError):
        Engine.load(bad)
    with pytest.raises(DocumentError):
        Engine.load(tmp_path / "missing.json")


# --- solving --------------------------------------------------------------------------------------


def _solve(sc: Scenario, limit: int, **kw: Any) -> Engine:
    e = Engine(sc, **kw)
    while not e.solved() and e.generation < limit:
        e.step()
    return e


def _check_solved(e: Engine) -> None:
    sc = e.scenario
    bf = e.best_feasible
    assert bf is not None
    ev = sc.evaluate(bf.angles, objective=e.config["objective"])
    assert ev.violations == 0
    assert ev.max_distance <= 1e-6
    doc = e.solution()
    assert doc["feasible"] and doc["max_distance"] <= 1e-6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fast_solves_the_report_example(report: Scenario, seed: int) -> None:
    e = _solve(report, 200, seed=seed)
    assert e.solved()
    _check_solved(e)


@pytest.mark.parametrize(
    "depth, obstacles, limits, gen_seed",
    [(3, 0, None, 1), (3, 20, None, 2), (3, 15, 120.0, 3), (4, 0, None, 4), (4, 25, None, 5), (4, 20, 150.0, 6)],
)
def test_fast_solves_generated_trees(depth: int, obstacles: int, limits: float | None, gen_seed: int) -> None:
    text, ref = generate("depth", depth, obstacles=obstacles, seed=gen_seed, limits=limits)
    sc = Scenario.parse(text, name=f"depth{depth}-{gen_seed}")
    assert ref is not None and ref["max_distance"] <= 1e-9
    e = _solve(sc, 500, seed=gen_seed)
    assert e.solved()
    _check_solved(e)


@pytest.mark.parametrize("preset", ["report", "seed"])
def test_the_report_preset_is_bit_identical_to_the_original_release(preset: str, capsys: pytest.CaptureFixture[str]) -> None:
    # The figures of `treeik solve --preset seed --seed 1 --max-generations 300 --json` before the
    # strategies and the parameter table were introduced: any change to the report's algorithm shows here.
    from treeik.cli import main

    assert main(["solve", "--preset", preset, "--seed", "1", "--max-generations", "300", "--json"]) == 1  # not solved
    doc = json.loads(capsys.readouterr().out)
    assert (doc["preset"], doc["generations"], doc["evaluations"]) == ("report", 300, 278263)
    assert doc["score"] == 0.00015561737869657444


@pytest.mark.parametrize("name", ["report-example", "narrow-passage", "joint-limits", "chain-and-unbalanced"])
def test_seed_preset_never_claims_solved_falsely(name: str) -> None:
    sc = load_scenario(name)
    e = Engine(sc, preset="report", seed=5, population=100, tournament=10)
    for _ in range(30):
        e.step()
        bf = e.best_feasible
        truth = bf is not None and sc.evaluate(bf.angles).max_distance <= 1e-6
        assert e.solved() == truth
        assert e.solved(1e9) == (bf is not None)


@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_unreachable_is_never_solved(preset: str) -> None:
    sc = load_scenario("unreachable")
    e = Engine(sc, preset=preset, seed=1, population=60, tournament=5)
    e.step(25)
    assert not e.solved()
    bf = e.best_feasible
    assert bf is not None
    # The file's documented bound: every pose scores at least 3.570307 (linear).
    assert sc.evaluate(bf.angles).score >= 3.570307
    assert e.solution()["max_distance"] > 1e-6


# Regressions found in review: restarts keep the best feasible, type errors name their field.


def test_fast_restart_keeps_the_best_feasible() -> None:
    text, _ = generate("chain", 20, obstacles=40, seed=0, limits=90.0)
    e = Engine(Scenario.parse(text, name="chain20"), seed=2)
    best = None
    for _ in range(60):
        e.step()
        s = e.history[-1].best_feasible_score
        if best is not None:
            assert s is not None and s <= best, (e.generation, best, s)
        best = s


# --- cancellation and Python-side statistics ----------------------------------------------------


def test_cancel_from_another_thread_stops_the_running_step() -> None:
    sc = load_scenario("deep-tree")
    token = treeik._core.CancelToken()
    e = Engine(sc, preset="report", seed=3, population=2000, tournament=10, cancel=token)
    result: list[list[Statistics]] = []
    worker = threading.Thread(target=lambda: result.append(e.step(10_000)))
    worker.start()
    time.sleep(0.2)  # the step releases the GIL, so this thread runs while it steps
    token.cancel()
    worker.join(timeout=120)
    assert not worker.is_alive()
    assert token.cancelled and e.interrupted
    assert len(result[0]) < 10_000
    assert len(e.population) == 2000
    best = e.history[-2].best_score
    assert e.best.score <= best, "the best individuals are kept"
    token.reset()
    e.step()
    assert not e.interrupted


def test_set_cancel_and_a_token_fired_before_the_step(report: Scenario) -> None:
    e = small(report, population=1000, tournament=4)
    token = treeik._core.CancelToken()
    e.set_cancel(token)
    token.cancel()
    before = e.evaluations
    stats = e.step(5)
    assert len(stats) == 1 and e.interrupted and e.generation == 1
    assert e.evaluations - before < 1000, "one slice of children, not a whole generation"
    e.set_cancel(None)
    assert len(e.step(2)) == 2 and not e.interrupted


@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_a_fired_token_ends_step_n_after_one_short_generation(preset: str) -> None:
    # a generation too short to reach any slice boundary still reports the fired token,
    # so step(n) (and the driver) stop instead of running all n generations
    e = Engine(load_scenario("deep-tree"), preset=preset, seed=2, population=20, tournament=2)
    token = treeik._core.CancelToken()
    token.cancel()
    e.set_cancel(token)
    assert len(e.step(1_000)) == 1 and e.interrupted


@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_scenario_statistics_match_the_engines(report: Scenario, preset: str) -> None:
    e = Engine(report, preset=preset, seed=4, population=30, tournament=4)
    e.step(3)
    cfg = e.config
    angles = e.population.angles
    shuffled = angles[np.random.default_rng(0).permutation(len(angles))]
    st = report.statistics(shuffled, e.generation, e.evaluations, e.seconds, objective=cfg["objective"], walls=cfg["walls"])
    assert st == e.statistics()
    with pytest.raises(treeik.PoseError):
        report.statistics(np.zeros((2, 3)))

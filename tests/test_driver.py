"""The one driver (``treeik.driver.run``): every stopping rule, cancellation, the observers'
calls, Ctrl+C; Python strategies run through it (``PythonEngine``, ``treeik solve --strategy``,
examples/python_strategy.py); the one statistics writer's column order."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import treeik
from treeik import driver, schema
from treeik._core import CancelToken
from treeik.cli import main
from treeik.driver import REASONS, Outcome, Stop, Watcher
from treeik.statsio import COLUMNS, stats_text, write_stats
from treeik.strategy import Population, Problem, PythonEngine, load_strategy

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "python_strategy.py"
SC = treeik.load_scenario("report-example")


class Log(Watcher):
    """Records every call it gets."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, Any]] = []

    def on_start(self, engine: Any) -> None:
        self.calls.append(("start", engine.generation))

    def on_step(self, engine: Any, stats: Any) -> None:
        self.calls.append(("step", stats.generation))

    def on_end(self, engine: Any, outcome: Outcome) -> None:
        self.calls.append(("end", outcome.reason))


def _report_engine(**kw: Any) -> treeik.Engine:
    return treeik.Engine(SC, preset="seed", seed=3, population=40, tournament=4, **kw)


def test_max_generations_steps_exactly_that_many_and_tells_every_observer() -> None:
    log = Log()
    engine = _report_engine()
    out = driver.run(engine, Stop(max_generations=7), [log])
    assert out.reason == "max-generations" and out.steps == 7 and engine.generation == 7
    assert log.calls == [("start", 0), *[("step", g) for g in range(1, 8)], ("end", "max-generations")]
    assert out.evaluations == engine.evaluations


def test_the_driver_gives_the_same_run_as_stepping_by_hand() -> None:
    a, b = _report_engine(), _report_engine()
    driver.run(a, Stop(max_generations=12))
    for _ in range(12):
        b.step(1)
    assert [s.to_dict() | {"seconds": 0} for s in a.history] == [s.to_dict() | {"seconds": 0} for s in b.history]


def test_max_evaluations_stops_at_the_first_generation_over_the_budget() -> None:
    engine = _report_engine()
    per = engine.evaluations
    out = driver.run(engine, Stop(max_evaluations=per * 3 + 1))
    assert out.reason == "max-evaluations" and engine.evaluations >= per * 3 + 1
    assert engine.history[-2].evaluations < per * 3 + 1


def test_target_distance_is_checked_before_any_generation() -> None:
    engine = treeik.Engine(SC, seed=1)  # fast: solved within a few generations
    out = driver.run(engine, Stop(max_generations=500, target_distance=1e-6))
    assert out.reason == "target-distance" and out.solved and engine.solved(1e-6)
    again = driver.run(engine, Stop(max_generations=500, target_distance=1e-6))
    assert again.steps == 0 and again.reason == "target-distance"


def test_time_limit_counts_from_started() -> None:
    import time

    engine = _report_engine()
    out = driver.run(engine, Stop(max_generations=10**6, time_limit=1.0), started=time.perf_counter() - 2.0)
    assert out.reason == "time-limit" and out.steps == 0


def test_cancel_from_another_thread_stops_the_run() -> None:
    token = schema.core().CancelToken()
    engine = _report_engine()
    seen = threading.Event()
    stepper = driver.OnStep(lambda e, s: seen.set())

    def cancel_soon() -> None:
        seen.wait(30)
        token.cancel()

    t = threading.Thread(target=cancel_soon)
    t.start()
    out = driver.run(engine, Stop(max_generations=10**9), [stepper], cancel=token)
    t.join()
    assert out.reason == "cancelled" and 1 <= out.steps < 10**9
    assert token.cancelled
    token.reset()
    assert driver.run(engine, Stop(max_generations=engine.generation + 1), cancel=token).reason == "max-generations"


def test_sigint_during_a_step_stops_the_core_and_raises() -> None:
    import os
    import signal

    # SIGINT reaches Python only between steps; the driver's watchdog fires the engine's token.
    # Python's own handler, whatever this process inherited (a shell starts `pytest &` with SIGINT
    # ignored, and then the signal below would never arrive).
    signal.signal(signal.SIGINT, signal.default_int_handler)
    engine = _report_engine()
    seen = threading.Event()
    stepper = driver.OnStep(lambda e, s: seen.set())

    def interrupt_soon() -> None:
        seen.wait(30)
        os.kill(os.getpid(), signal.SIGINT)

    t = threading.Thread(target=interrupt_soon)
    t.start()
    with pytest.raises(KeyboardInterrupt):
        driver.run(engine, Stop(max_generations=10**9), [stepper])
    t.join()
    assert signal.set_wakeup_fd(-1) == -1, "the wake-up fd is given back"


def test_ctrl_c_still_ends_the_observers() -> None:
    log = Log()

    def interrupt(engine: Any, stats: Any) -> None:
        if stats.generation == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        driver.run(_report_engine(), Stop(max_generations=10), [driver.OnStep(interrupt), log])
    assert log.calls[-1] == ("end", "cancelled")


@pytest.mark.parametrize(
    "stop",
    [{"max_generations": -1}, {"max_evaluations": 1.5}, {"time_limit": float("inf")}, {"target_distance": float("nan")}],
)
def test_bad_stops_are_refused(stop: dict[str, Any]) -> None:
    with pytest.raises(treeik.ConfigError, match=next(iter(stop))):
        Stop(**stop)


def test_a_run_without_any_limit_is_refused() -> None:
    with pytest.raises(treeik.ConfigError, match="never end"):
        driver.run(_report_engine(), Stop(target_distance=1e-6))


def test_reasons_are_the_documented_ones() -> None:
    text = (ROOT / "docs" / "algorithm.md").read_text()
    for reason in REASONS:
        assert f"`{reason}`" in text


# ---------------------------------------------------------------- the statistics writer
@pytest.mark.parametrize("fmt", ["csv", "jsonl"])
def test_one_column_order_from_the_statistics_fields(fmt: str, tmp_path: Path) -> None:
    engine = _report_engine()
    driver.run(engine, Stop(max_generations=3))
    path = tmp_path / f"s.{fmt}"
    write_stats(path, engine.history, {"seed": engine.seed})
    assert COLUMNS == tuple(treeik.STATISTICS_FIELDS) == tuple(treeik.Statistics.FIELDS)
    if fmt == "csv":
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
        assert rows[0] == ["seed", *COLUMNS] and len(rows) == 5
    else:
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        assert [list(r) for r in rows] == [["seed", *COLUMNS]] * 4
    text = (ROOT / "docs" / "algorithm.md").read_text()
    assert ", ".join(f"`{c}`" for c in COLUMNS) in text


def test_the_writer_never_writes_non_finite_json() -> None:
    row = {c: 1 for c in COLUMNS} | {"best_score": float("inf"), "mean_score": float("nan")}
    (line,) = stats_text([row], "jsonl").splitlines()
    assert json.loads(line)["best_score"] is None and "Infinity" not in line and "NaN" not in line


# ---------------------------------------------------------------- Python strategies
class RandomSearch:
    """Draws ``k`` random poses per generation and keeps the best one seen."""

    def __init__(self, k: int = 8) -> None:
        self.k = k

    def start(self, problem: Problem, rng: np.random.Generator) -> Population:
        return problem.evaluate(problem.random(rng, self.k))

    def next(self, problem: Problem, population: Population, rng: np.random.Generator) -> Population:
        return (population.best(1) + problem.evaluate(problem.random(rng, self.k))).best(self.k)


def test_a_python_strategy_runs_through_the_driver_and_counts_every_evaluation() -> None:
    log = Log()
    engine = PythonEngine(SC, RandomSearch(), seed=5)
    out = driver.run(engine, Stop(max_generations=6), [log])
    assert out.reason == "max-generations" and engine.generation == 6
    assert engine.evaluations == 8 * 7  # start + 6 generations, counted by the Problem
    assert [s.generation for s in engine.history] == list(range(7))
    assert [s.evaluations for s in engine.history] == [8 * (g + 1) for g in range(7)]
    assert log.calls[0] == ("start", 0) and log.calls[-1] == ("end", "max-generations")
    scores = [s.best_feasible_score for s in engine.history if s.best_feasible_score is not None]
    assert scores and scores == sorted(scores, reverse=True)  # the best feasible pose is kept
    doc = engine.solution()
    assert doc["preset"] == "python:RandomSearch" and doc["evaluations"] == engine.evaluations


def test_a_python_strategy_repeats_from_its_seed() -> None:
    runs = []
    for _ in range(2):
        e = PythonEngine(SC, RandomSearch(), seed=11)
        driver.run(e, Stop(max_generations=5))
        runs.append(e.best.angles)
    assert np.array_equal(runs[0], runs[1])


def test_a_strategy_that_returns_nonsense_is_refused_by_name() -> None:
    class Bad:
        def start(self, problem: Problem, rng: np.random.Generator) -> Any:
            return [1, 2, 3]

        def next(self, problem: Problem, population: Population, rng: np.random.Generator) -> Any:
            return None

    from treeik.strategy_errors import StrategyFailed

    with pytest.raises(StrategyFailed, match=r"Bad: start\(\) at generation 0 returned list; expected a non-empty"):
        PythonEngine(SC, Bad())
    with pytest.raises(treeik.ConfigError, match="start"):
        PythonEngine(SC, object())


def test_the_example_runs_from_a_checkout_and_prints_its_result() -> None:
    r = subprocess.run([sys.executable, str(EXAMPLE)], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "OnePlusLambda" in r.stdout and "target-distance" in r.stdout and "0 violations" in r.stdout
    # what docs/extending.md says it prints, to the digit (the run repeats from its seed)
    docs = (ROOT / "docs" / "extending.md").read_text(encoding="utf-8")
    printed = docs.split("The first prints\n\n```\n", 1)[1].split("```", 1)[0]
    assert r.stdout == printed, "docs/extending.md quotes another output of examples/python_strategy.py"


@pytest.mark.parametrize("spec", [f"{EXAMPLE}:OnePlusLambda", "python_strategy:OnePlusLambda"])
def test_solve_runs_a_python_strategy(spec: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(EXAMPLE.parent))
    assert main(["solve", "--strategy", spec, "--seed", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["preset"].startswith("python:") and doc["feasible"] and doc["max_distance"] <= 1e-6


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--strategy", "no_such_module:X"], "cannot import"),
        (["--strategy", f"{EXAMPLE}:Nope"], "has no Nope"),
        (["--strategy", "nocolon"], "MODULE:CLASS"),
        (["--strategy", f"{EXAMPLE}:OnePlusLambda", "--population", "5"], "does not apply"),
    ],
)
def test_bad_strategies_exit_2_with_a_message(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["solve", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_load_strategy_names_module_and_class() -> None:
    name, cls = load_strategy(f"{EXAMPLE}:OnePlusLambda")
    assert name == "python_strategy:OnePlusLambda" and cls.__name__ == "OnePlusLambda"


# The rules docs/extending.md ("What a strategy is") states for a Python strategy's population.
def test_pose_batches_rank_feasible_first_then_by_score_and_join() -> None:
    from treeik.strategy import PoseBatch

    angles = np.arange(8.0).reshape(4, 2)
    batch = PoseBatch(angles, np.array([3.0, 1.0, 2.0, 0.5]), np.array([0, 2, 0, 1]))
    best = batch.best(4)
    assert best.scores.tolist() == [2.0, 3.0, 0.5, 1.0]  # the feasible by score, then the infeasible by score
    assert best.angles.tolist() == angles[[2, 0, 3, 1]].tolist() and best.violations.tolist() == [0, 0, 1, 2]
    assert batch.best(1).scores.tolist() == [2.0]
    joined = batch.best(1) + batch
    assert len(joined) == 5 and joined.scores.tolist() == [2.0, 3.0, 1.0, 2.0, 0.5]


class Given:
    """Starts from the scores and violations it is given (on random poses) and keeps them."""

    def __init__(self, scores: list[float], violations: list[int]) -> None:
        self.scores, self.violations = scores, violations

    def start(self, problem: Problem, rng: np.random.Generator) -> Population:
        angles = problem.random(rng, len(self.scores))
        return Population(angles, np.array(self.scores), np.array(self.violations))

    def next(self, problem: Problem, population: Population, rng: np.random.Generator) -> Population:
        return population


def test_best_is_the_lowest_score_and_best_feasible_the_lowest_scoring_feasible_pose() -> None:
    engine = PythonEngine(SC, Given([3.0, 1.0, 2.0, 0.5, 0.5], [0, 2, 0, 3, 1]), seed=1)
    assert (engine.best.score, engine.best.violations) == (0.5, 1)  # infeasible, lowest score; ties: fewer violations
    feasible = engine.best_feasible
    assert feasible is not None and (feasible.score, feasible.violations) == (2.0, 0)


@pytest.mark.parametrize("objective", ["linear", "squared"])
def test_a_python_strategys_statistics_mean_what_the_presets_mean(objective: str) -> None:
    engine = PythonEngine(SC, RandomSearch(), seed=2, objective=objective)
    engine.step(2)
    s, p = engine.statistics(), engine.population
    feasible = p.scores[p.violations == 0]
    assert (s.generation, s.evaluations) == (2, engine.evaluations)
    assert s.best_score == pytest.approx(p.scores.min(), rel=1e-12)
    assert s.mean_score == pytest.approx(p.scores.mean(), rel=1e-9)
    assert s.best_feasible_score == (pytest.approx(feasible.min(), rel=1e-12) if len(feasible) else None)


def test_a_python_strategy_has_no_checkpoints(tmp_path: Path) -> None:
    engine = PythonEngine(SC, RandomSearch(), seed=1)
    with pytest.raises(treeik.ConfigError, match="cannot be checkpointed"):
        engine.save(tmp_path / "run.json")
    assert not (tmp_path / "run.json").exists()


def test_the_older_names_are_aliases_and_not_the_cores_classes() -> None:
    from treeik.strategy import Individual, PoseBatch, ScoredPose

    assert Population is PoseBatch and Individual is ScoredPose
    assert Population is not treeik.Population and Individual is not treeik.Individual


# ---------------------------------------------------------------- the protocol the driver runs
def test_the_engine_a_python_strategy_and_the_tracker_are_one_protocol() -> None:
    engines = [
        treeik.Engine(SC, seed=1),
        PythonEngine(SC, RandomSearch(), seed=1),
        treeik.Tracker(SC, budget_evals=30, seed=1),
    ]
    for engine in engines:
        assert isinstance(engine, driver.Steppable), type(engine).__name__
        out = driver.run(engine, Stop(max_generations=2))
        assert out.generation == 2 and not engine.interrupted


def test_what_lacks_the_protocol_is_refused_by_the_members_it_lacks() -> None:
    class Half:
        generation = 0
        evaluations = 0

        def step(self, n: int) -> list[Any]:
            return []

    with pytest.raises(treeik.ConfigError, match="engine: Half cannot be driven: it has no interrupted, solved, set_cancel"):
        driver.run(Half(), Stop(max_generations=1))


def test_a_python_strategy_counts_the_evaluation_of_its_best_pose_once_a_generation() -> None:
    engine = PythonEngine(SC, RandomSearch(), seed=3)
    before = engine.evaluations
    best = engine.best
    assert engine.evaluations == before + 1  # its largest leaf distance: one evaluation, counted
    for _ in range(3):
        assert engine.best is best  # asked again: not evaluated again
    feasible = engine.best_feasible
    engine.solved(1e-6)
    assert engine.evaluations == before + 1 + (feasible is not None and feasible is not best)
    engine.step(1)
    counted = engine.evaluations
    assert engine.best is not best and engine.evaluations == counted + 1  # a new population: counted again
    p = engine.population
    lowest = min(range(len(p)), key=lambda i: (p.scores[i], p.violations[i]))
    assert engine.best.score == p.scores[lowest]  # best: the lowest score, feasible or not


def test_a_python_strategy_stops_between_generations_when_its_token_fires() -> None:
    engine = PythonEngine(SC, RandomSearch(), seed=3)
    token = CancelToken()
    engine.set_cancel(token)
    token.cancel()
    assert engine.step(5) == [] and engine.interrupted and engine.generation == 0
    out = driver.run(engine, Stop(max_generations=3), cancel=token)
    assert out.reason == "cancelled" and engine.generation == 0

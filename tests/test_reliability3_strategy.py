"""Issue 25, round three, Python strategies: an exception in the user's code (``__init__``, ``start``,
``next`` at once or at generation 6, a RecursionError) is one located line with exit status 3 and the
best pose so far written with ``-o``; the traceback only with ``--debug`` or ``TREEIK_DEBUG=1``;
garbage from a strategy (object-dtype scores, a wrong-size array, a negative evaluation count, 1e308
angles, too many poses for memory) is refused saying what was expected; ``SystemExit`` and
``KeyboardInterrupt`` are handled as Ctrl+C; a ``next()`` that never returns still stops at the time
limit, the evaluation budget and Ctrl+C (enforced inside ``problem.evaluate``)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import treeik
from treeik.strategy import PythonEngine
from treeik.strategy_errors import StrategyFailed

pytestmark = pytest.mark.timeout(120)

STRATEGIES = """\
import numpy as np
from treeik.strategy import PoseBatch


class Good:
    def start(self, problem, rng):
        return problem.evaluate(problem.random(rng, 20))

    def next(self, problem, pop, rng):
        kids = problem.clip(pop.angles + rng.normal(0, 5, pop.angles.shape))
        return (pop + problem.evaluate(kids)).best(20)


class BadInit(Good):
    def __init__(self):
        raise ValueError("no init today")  # line 16


class BadStart(Good):
    def start(self, problem, rng):
        raise RuntimeError("no start")  # line 21


class BadNext6(Good):
    n = 0

    def next(self, problem, pop, rng):
        self.n += 1
        if self.n == 6:
            return {}["missing"]  # line 30
        return super().next(problem, pop, rng)


class Recurse(Good):
    def next(self, problem, pop, rng):
        def f(x):
            return f(x + 1)  # line 37

        return f(0)


class ObjectScores(Good):
    def next(self, problem, pop, rng):
        return PoseBatch(pop.angles, np.array([object()] * len(pop), dtype=object), pop.violations).ranked()


class WrongSize(Good):
    def next(self, problem, pop, rng):
        return problem.evaluate(np.zeros((3, problem.dof + 1)))


class NegativeCount(Good):
    def next(self, problem, pop, rng):
        problem.evaluations = -5
        return pop


class HugeAngles(Good):
    def next(self, problem, pop, rng):
        return PoseBatch(np.full_like(pop.angles, 1e308), pop.scores, pop.violations)


class Exit0(Good):
    def next(self, problem, pop, rng):
        raise SystemExit(0)


class Interrupt(Good):
    def next(self, problem, pop, rng):
        raise KeyboardInterrupt


class Forever(Good):
    def next(self, problem, pop, rng):
        while True:
            try:
                problem.evaluate(pop.angles)
            except Exception:
                pass  # a strategy swallowing every error still stops

"""


@pytest.fixture
def strats(tmp_path: Path) -> Path:
    f = tmp_path / "strats.py"
    f.write_text(STRATEGIES)
    return f


def _solve(tmp_path: Path, cls: str, *extra: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    import os

    return subprocess.run(
        [sys.executable, "-m", "treeik.cli", "solve", "report-example", "--strategy", f"strats.py:{cls}", "--seed", "1",
         "--max-generations", "20", *extra],
        capture_output=True, text=True, cwd=tmp_path, timeout=100, env={**os.environ, **(env or {})},
    )  # fmt: skip


@pytest.mark.parametrize(
    ("cls", "head", "line"),
    [
        ("BadInit", "__init__() raised ValueError: no init today", 16),
        ("BadStart", "start() at generation 0 raised RuntimeError: no start", 21),
        ("BadNext6", "next() at generation 6 raised KeyError: 'missing'", 30),
        ("Recurse", "next() at generation 1 raised RecursionError: maximum recursion depth exceeded", 37),
    ],
)
def test_an_exception_in_the_users_code_is_one_located_line(strats: Path, cls: str, head: str, line: int) -> None:
    r = _solve(strats.parent, cls, "-o", "best.json")
    assert r.returncode == 3, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"treeik: strategy strats:{cls}: {head} ({strats}:{line})"), lines[0]
    best = strats.parent / "best.json"
    if cls.startswith("BadNext"):  # the best pose of generation 5 is kept
        assert "the best pose so far (generation 5) is written to best.json" in lines[0]
        doc = json.loads(best.read_text())
        assert len(doc["edges"]) == 6
    elif cls == "Recurse":
        assert "(generation 0) is written to best.json" in lines[0] and best.exists()
    else:  # no population yet: nothing to write
        assert not best.exists()
    debug = _solve(strats.parent, cls, env={"TREEIK_DEBUG": "1"})
    assert debug.returncode == 3 and "Traceback (most recent call last)" in debug.stderr
    assert f'{strats}", line {line}' in debug.stderr
    assert "Traceback" in _solve(strats.parent, cls, "--debug").stderr


@pytest.mark.parametrize(
    ("cls", "expected"),
    [
        ("ObjectScores", "PoseBatch.scores: expected 20 numbers (a 1-D float or integer array), got dtype object"),
        ("WrongSize", "problem.evaluate: expected angles of shape (k, 6) (one angle per edge, k >= 1), got shape (3, 7)"),
        ("NegativeCount", "problem.evaluations is counted by treeik; a strategy cannot set it"),
        ("HugeAngles", "pose 0, edge 0: 1e+308 degrees; expected finite angles within ±1e+06 degrees"),
    ],
)
def test_garbage_from_a_strategy_is_refused_saying_what_was_expected(strats: Path, cls: str, expected: str) -> None:
    r = _solve(strats.parent, cls, "-o", "best.json")
    assert r.returncode == 3, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0] and "Traceback" not in r.stderr, r.stderr
    doc = json.loads((strats.parent / "best.json").read_text())  # the last good population's best
    assert all(abs(e["angle"]) <= 360 for e in doc["edges"]) and doc["feasible"] in (True, False)


def test_a_population_beyond_the_memory_estimate_is_refused() -> None:
    sc = treeik.load_scenario("report-example")

    class Greedy:
        def start(self, problem: Any, rng: Any) -> Any:
            return problem.evaluate(problem.random(rng, 4))

        def next(self, problem: Any, pop: Any, rng: Any) -> Any:
            # 10^9 poses as a broadcast view (no memory): refused before anything is evaluated
            return problem.evaluate(np.broadcast_to(pop.angles[:1], (10**9, problem.dof)))

    e = PythonEngine(sc, Greedy(), seed=1)
    with pytest.raises(StrategyFailed, match=r"next\(\) at generation 1 raised ConfigError: problem.evaluate: population: "
                       r"a population of 1000000000 .* would need about"):  # fmt: skip
        e.step(1)
    assert e.generation == 0 and e.evaluations == 4


@pytest.mark.parametrize("cls", ["Exit0", "Interrupt"])
def test_system_exit_and_keyboard_interrupt_are_handled_like_ctrl_c(strats: Path, cls: str) -> None:
    r = _solve(strats.parent, cls, "-o", "best.json")
    assert r.returncode == 130, r.stderr
    assert "treeik: interrupted; the best pose so far (generation 0) is written to best.json" in r.stderr
    assert json.loads((strats.parent / "best.json").read_text())["edges"]


@pytest.mark.parametrize("limit", [["--time-limit", "2"], ["--max-evaluations", "1000"]])
def test_a_next_that_never_returns_stops_at_its_limits(strats: Path, limit: list[str]) -> None:
    r = _solve(strats.parent, "Forever", "--max-generations", "1000000", *limit, "-o", "best.json")
    assert r.returncode == 1, r.stderr  # stopped at a limit, not solved
    doc = json.loads((strats.parent / "best.json").read_text())
    assert doc["edges"] and "Traceback" not in r.stderr
    if limit[0] == "--max-evaluations":
        assert doc["evaluations"] <= 1000 + 20 + 1, "stopped once the budget was spent (one batch over at most)"


def test_ctrl_c_stops_a_next_that_never_returns(strats: Path) -> None:
    p = subprocess.Popen(
        [sys.executable, "-m", "treeik.cli", "solve", "report-example", "--strategy", "strats.py:Forever", "--seed", "1",
         "-o", "best.json"],
        cwd=strats.parent, start_new_session=True, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    try:
        time.sleep(3)
        assert p.poll() is None, "still in next()"
        p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=10)[1].decode()
    finally:
        if p.poll() is None:
            p.kill()
        p.communicate()
    assert p.returncode == 130, err
    assert "the best pose so far (generation 0) is written to best.json" in err
    assert json.loads((strats.parent / "best.json").read_text())["edges"]


def test_the_api_refuses_bad_poses_at_evaluate() -> None:
    from treeik.strategy import Problem

    p = Problem(treeik.load_scenario("report-example"))
    for bad, what in (
        (np.array([[object()] * 6]), "dtype object"),
        (np.zeros((2, 5)), "shape (2, 5)"),
        (np.full((1, 6), np.nan), "nan degrees"),
        (np.full((1, 6), -2e6), "-2000000.0 degrees"),
        ([[1, 2], [3]], "expected angles"),
    ):
        with pytest.raises(treeik.ConfigError, match=None) as e:
            p.evaluate(bad)
        assert what in str(e.value), str(e.value)
    assert p.evaluations == 0
    assert len(p.evaluate(np.zeros(12))) == 2  # a flat array of whole poses still works


def test_a_cancel_stops_a_next_inside_problem_evaluate() -> None:
    """The token (what Ctrl+C fires) is looked at inside ``problem.evaluate``, not only between generations:
    a ``next()`` that swallows every Exception still stops, without a signal."""
    from treeik._core import CancelToken

    token = CancelToken()

    class Swallows:
        def start(self, problem: Any, rng: Any) -> Any:
            return problem.evaluate(problem.random(rng, 4))

        def next(self, problem: Any, pop: Any, rng: Any) -> Any:
            for k in range(1000):
                try:
                    problem.evaluate(pop.angles)
                except Exception:
                    pass
                if k == 2:
                    token.cancel()  # fired during the generation
            raise RuntimeError("problem.evaluate did not stop at the cancel")

    e = PythonEngine(treeik.load_scenario("report-example"), Swallows(), seed=1)
    e.set_cancel(token)
    assert e.step(1) == [] and e.interrupted and e.stop_reason == "cancelled"
    assert e.generation == 0 and e.evaluations == 4 + 3 * 4  # the generation under way is dropped

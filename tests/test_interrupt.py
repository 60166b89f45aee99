"""Interrupting a run anywhere (issue 11, docs/performance.md "Interrupting"): a cancel or Ctrl+C while
the engine draws its initial population keeps what was drawn (``solve -o`` writes it, ``run`` checkpoints
it, and the run then goes on as if nothing had happened); a step cut short on a huge population leaves
originality and diversity empty instead of a wrong figure; a checkpoint written after an interrupted
step resumes the same way every time; a checkpoint's load cut short keeps nothing (``run --resume`` exits
130 with the checkpoint untouched, and resuming it again is the straight resume); the workbench builds a
tab's engine with the tab's closing token.
No test looks at a clock: tokens fire before the work, or Ctrl+C is raised before the construction."""

from __future__ import annotations

import csv
import json
import math
import shutil
import signal
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import treeik
from treeik import _core, cli, driver
from treeik._core import CancelToken, Scenario
from treeik.generate import breadth_first_tree as tree
from treeik.solution import Solution, read_solution, solution_document, solution_text

ROOT = Path(__file__).resolve().parents[1]
BIG = tree(2046)  # a full tree of depth 10: slices of 64 children (2^17 edges each)
SLICE = 64


@pytest.fixture(scope="module")
def big() -> Scenario:
    return Scenario.parse(BIG, "big.txt")


def fired() -> CancelToken:
    t = CancelToken()
    t.cancel()
    return t


def same_run(a: Any, b: Any) -> None:
    assert a.generation == b.generation and a.evaluations == b.evaluations
    assert a.history == b.history  # Statistics compare every figure but the seconds, bit for bit
    assert np.array_equal(a.population.angles, b.population.angles)


def test_a_cancel_while_the_engine_is_built_keeps_what_was_drawn_and_the_run_goes_on_the_same(big: Scenario) -> None:
    for preset, n in (("report", 300), ("fast", 4)):
        params: dict[str, Any] = {"preset": preset, "seed": 3, "population": 300}
        e = treeik.Engine(big, cancel=fired(), **params)
        if preset == "report":
            assert e.interrupted and len(e.population) == SLICE, "one slice drawn, then the token was seen"
            assert e.evaluations == SLICE and e.history[0].evaluations == SLICE
        else:
            assert len(e.population) == n  # the fast preset draws only 4 before its construction
        assert e.generation == 0
        scores = e.population.scores
        assert list(scores) == sorted(scores) and e.best.score == scores[0], "best first"
        top = e.top(2)  # what the workbench draws, without copying the rest of the population
        assert np.array_equal(top.angles, e.population.angles[:2]) and list(top.scores) == list(scores[:2])
        assert len(e.top(10**6)) == len(e.population)
        e.set_cancel(None)
        e.step(2)
        whole = treeik.Engine(big, **params)
        whole.step(2)
        same_run(whole, e)


def test_a_step_cut_short_on_a_huge_population_leaves_originality_and_diversity_empty(big: Scenario, tmp_path: Path) -> None:
    # 600 x 2,046 angles: beyond 2^20, so the statistics look at the token too
    e = treeik.Engine(big, preset="report", population=600, seed=5)
    e.step(1)
    assert not np.isnan(e.history[-1].originality)
    e.set_cancel(fired())
    st = e.step(1)[-1]
    assert e.interrupted and e.generation == 2
    assert np.isnan(st.originality) and np.isnan(st.diversity), "not computed, and said so"
    assert np.isfinite(st.best_score) and np.isfinite(st.mean_score), "the cheap figures are always there"
    stats = tmp_path / "stats.csv"
    driver.StatisticsFile(stats).write(e)
    with stats.open() as f:
        rows = list(csv.DictReader(f))
    assert rows[-1]["originality"] == "" and rows[-1]["diversity"] == "", "an empty cell, as for no feasible pose"
    assert rows[-1]["best_score"] != ""
    # The checkpoint after the cut step holds null there and resumes as the run goes on in memory.
    cp = tmp_path / "cp.json"
    e.save(cp)
    assert json.loads(cp.read_text())["history"][-1]["originality"] is None
    e.set_cancel(None)
    e.step(2)
    for _ in range(2):  # and the same every time it is resumed
        resumed = treeik.Engine.load(cp)
        assert np.isnan(resumed.history[-1].originality)
        resumed.step(2)
        same_run(e, resumed)


def test_build_raises_interrupted_with_the_engine_when_ctrl_c_comes_during_the_construction(big: Scenario) -> None:
    def make(token: Any) -> Any:
        signal.raise_signal(signal.SIGINT)  # Ctrl+C as the construction starts
        return treeik.Engine(big, preset="report", population=600, seed=1, cancel=token)

    with pytest.raises(driver.Interrupted) as caught:
        driver.build(make)
    e = caught.value.engine
    assert caught.value.token.cancelled
    assert e.interrupted and 1 <= len(e.population) < 600, "the construction stopped at a slice"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler, "Ctrl+C raises again afterwards"
    e.step(1)  # the engine no longer looks at the spent token: it completes and steps
    assert e.generation == 1 and len(e.population) == 600 and not e.interrupted


def test_build_cut_by_the_time_limit_returns_the_engine_and_the_run_ends_at_once(big: Scenario) -> None:
    e = driver.build(lambda token: treeik.Engine(big, preset="report", population=600, cancel=token), time_limit=0.0)
    assert e.interrupted and len(e.population) < 600
    outcome = driver.run(e, driver.Stop(time_limit=0.0))
    assert outcome.reason == "time-limit" and outcome.steps == 0


@pytest.fixture
def ctrl_c_in_construction(monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl+C arrives just as the core engine starts drawing its initial population."""
    real = treeik.Engine.__init__

    def init(self: Any, *args: Any, **kw: Any) -> None:
        signal.raise_signal(signal.SIGINT)
        real(self, *args, **kw)

    monkeypatch.setattr(treeik.Engine, "__init__", init)


def test_solve_writes_the_best_pose_when_ctrl_c_comes_during_the_construction(
    tmp_path: Path, ctrl_c_in_construction: None, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "big.txt"
    f.write_text(BIG)
    out, stats = tmp_path / "out.json", tmp_path / "stats.csv"
    rc = cli.main(["solve", str(f), "--preset", "report", "--population", "600", "-o", str(out), "--stats", str(stats)])
    assert rc == 130
    assert f"wrote {out}" in capsys.readouterr().err
    assert len(read_solution(out, Scenario.load(f))) == 2046, "a complete pose of the tree"
    assert json.loads(out.read_text())["generations"] == 0
    with stats.open() as fh:
        assert len(list(csv.DictReader(fh))) == 1, "the statistics file is written too (generation 0)"


def test_run_checkpoints_an_interrupted_construction_and_resumes_the_uninterrupted_run(
    tmp_path: Path, ctrl_c_in_construction: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    f = tmp_path / "big.txt"
    f.write_text(BIG)
    cp, whole = tmp_path / "cp.json", tmp_path / "whole.json"
    common = ["--preset", "report", "--population", "600", "--seed", "2"]
    assert cli.main(["run", str(f), *common, "--generations", "3", "--checkpoint", str(cp)]) == 130
    assert json.loads(cp.read_text())["initial_incomplete"] is True
    monkeypatch.undo()
    assert cli.main(["run", "--resume", str(cp), "--generations", "3"]) == 0
    assert cli.main(["run", str(f), *common, "--generations", "3", "--checkpoint", str(whole)]) == 0
    same_run(treeik.Engine.load(whole), treeik.Engine.load(cp))


def _loads_once_cancelled(monkeypatch: pytest.MonkeyPatch, signal_first: bool) -> None:
    """``Engine.load`` starts only once its token has fired: after a Ctrl+C raised as it is called
    (``signal_first``), or at the time limit, so that the load always sees the token fired."""
    real = treeik.Engine.load.__func__  # type: ignore[attr-defined]

    def load(cls: Any, path: Any, scenario: Any = None, *, cancel: Any = None) -> Any:
        if signal_first:
            signal.raise_signal(signal.SIGINT)
        while not cancel.cancelled:  # the driver's watchdog fires it
            threading.Event().wait(0.001)
        return real(cls, path, scenario, cancel=cancel)

    monkeypatch.setattr(treeik.Engine, "load", classmethod(load))


@pytest.fixture
def resumable(tmp_path: Path, big: Scenario) -> tuple[Path, Path]:
    """A checkpointed run of the report preset on the big tree and its statistics file."""
    f = tmp_path / "big.txt"
    f.write_text(BIG)
    cp, stats = tmp_path / "cp.json", tmp_path / "cp.csv"
    args = ["run", str(f), "--preset", "report", "--population", "300", "--seed", "4", "--generations", "2"]
    assert cli.main([*args, "--checkpoint", str(cp), "--stats", str(stats)]) == 0
    return cp, stats


def test_a_cancelled_load_keeps_nothing_and_the_checkpoint_resumes_the_straight_run(resumable: tuple[Path, Path]) -> None:
    cp, _ = resumable
    before = cp.read_bytes()
    assert treeik.Engine.load(cp, cancel=fired()) is None, "nothing kept"
    assert cp.read_bytes() == before
    with pytest.raises(driver.Interrupted) as caught:  # Ctrl+C while it loads, through the driver's watchdog
        driver.build(lambda token: (signal.raise_signal(signal.SIGINT), treeik.Engine.load(cp, cancel=token))[1])
    assert caught.value.engine is None or caught.value.engine.generation == 2, "nothing kept, or the whole load"
    token = CancelToken()
    a, b = treeik.Engine.load(cp, cancel=token), treeik.Engine.load(cp)
    assert a is not None and a.run_files == b.run_files and a.run_files is not None
    a.step(2)
    b.step(2)
    same_run(a, b)
    token.cancel()  # the engine looks at the load's token afterwards, as Engine(..., cancel=token) does
    assert len(a.step(1)) == 1 and a.interrupted


def test_run_resume_interrupted_while_loading_leaves_the_checkpoint_and_resumes_as_a_straight_resume(
    resumable: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    cp, stats = resumable
    straight = cp.with_name("straight.json")
    shutil.copy(cp, straight)
    assert cli.main(["run", "--resume", str(straight), "--generations", "3", "--no-stats"]) == 0
    before, stats_before, mtime = cp.read_bytes(), stats.read_bytes(), cp.stat().st_mtime_ns
    _loads_once_cancelled(monkeypatch, signal_first=True)
    capsys.readouterr()
    assert cli.main(["run", "--resume", str(cp), "--generations", "3"]) == 130
    err = capsys.readouterr().err
    assert f"interrupted while {cp} was loaded; nothing new was computed, {cp} is left as it was" in err
    assert "Traceback" not in err and err.rstrip().endswith("treeik: interrupted")
    assert cp.read_bytes() == before and cp.stat().st_mtime_ns == mtime and stats.read_bytes() == stats_before
    monkeypatch.undo()
    assert cli.main(["run", "--resume", str(cp), "--generations", "3"]) == 0  # the interrupted resume, again
    a, b = _timeless(cp), _timeless(straight)
    assert a.pop("treeik_run_files")["stats"] == str(stats) and b.pop("treeik_run_files")["stats"] is None
    assert a == b and a["generation"] == 5


def test_run_resume_whose_time_limit_ends_during_the_load_leaves_the_checkpoint(
    resumable: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    cp, _ = resumable
    before = cp.read_bytes()
    _loads_once_cancelled(monkeypatch, signal_first=False)
    assert cli.main(["run", "--resume", str(cp), "--generations", "3", "--time-limit", "0.05"]) == 0
    assert f"the time limit was reached while {cp} was loaded" in capsys.readouterr().err
    assert cp.read_bytes() == before


def _timeless(path: Path) -> dict[str, Any]:
    doc = json.loads(path.read_text())
    doc.pop("seconds")
    for row in doc["history"]:
        row.pop("seconds")
    return doc


def test_a_checkpoint_after_a_time_limit_resumes_the_same_way_every_time(tmp_path: Path) -> None:
    f = tmp_path / "big.txt"
    f.write_text(BIG)
    cp = tmp_path / "cp.json"
    # 600 x 2,046 angles per generation: the limit ends the run inside the construction or a generation
    rc = cli.main(
        ["run", str(f), "--preset", "report", "--population", "600", "--generations", "1000", "--checkpoint", str(cp)]
        + ["--time-limit", "0.5"]
    )
    assert rc == 0
    doc = json.loads(cp.read_text())
    assert doc["generation"] < 1000 and len(doc["history"]) == doc["generation"] + 1
    copies = [tmp_path / "a.json", tmp_path / "b.json"]
    for c in copies:
        shutil.copy(cp, c)
        assert cli.main(["run", "--resume", str(c), "--generations", "2"]) == 0
    a, b = (_timeless(c) for c in copies)
    assert a == b, "the same checkpoint gives the same continuation"
    assert a["generation"] == doc["generation"] + 2


def test_solution_text_is_what_json_writes() -> None:
    for name in ("report-example", "unreachable", "deep-tree"):
        sc = Scenario.load(ROOT / "python" / "treeik" / "scenarios" / f"{name}.txt")
        doc = solution_document(sc, np.linspace(-40, 40, sc.dof), scenario_name='ü "quoted"\n')
        assert solution_text(doc) == json.dumps(doc, indent=2, allow_nan=False) + "\n"
    doc["leaves"][0]["distance"] = None  # what solution_document makes of a non-finite number
    assert solution_text(doc) == json.dumps(doc, indent=2, allow_nan=False) + "\n"
    doc["edges"][0]["angle"] = float("nan")
    with pytest.raises(ValueError):
        solution_text(doc)


def test_solution_text_from_the_columns_is_what_json_writes(big: Scenario) -> None:
    bundled = [Scenario.load(ROOT / "python" / "treeik" / "scenarios" / f"{n}.txt") for n in ("report-example", "deep-tree")]
    for sc in [*bundled, big]:
        for angles in (np.linspace(-9, 9, sc.dof), np.random.default_rng(1).uniform(-9.9, 9.9, sc.dof), np.zeros(sc.dof)):
            sol = Solution(sc, angles, seed=3, scenario_name='ü "quoted"\n')
            doc = sol.document()
            assert doc == solution_document(sc, angles, seed=3, scenario_name='ü "quoted"\n')
            assert sol.text() == json.dumps(doc, indent=2, allow_nan=False) + "\n" == solution_text(doc)


def test_json_rows_writes_every_number_as_repr_does() -> None:
    rng = np.random.default_rng(5)
    bits = rng.integers(0, 2**63, 100_000, dtype=np.uint64) | rng.integers(0, 2, 100_000, dtype=np.uint64) << np.uint64(63)
    values = bits.view(np.float64)
    values = values[np.isfinite(values)]
    # short exact expansions, where two shortest forms can be as near (Python takes the even one, or the
    # one that reads back): halves and quarters of large integers, powers of two, and their neighbours
    ties = rng.integers(1, 10**17, 50_000) / 2.0 ** rng.integers(0, 12, 50_000)
    powers = 2.0 ** np.arange(-1074, 1024)
    special = np.array([0.0, -0.0, 1e16, 1e15, 1e-4, 1e-5, 5e-324, 1.7976931348623157e308, 0.1, 2.5, 100.0, -1113178120592002.25])
    values = np.concatenate([values, rng.uniform(-1000, 1000, 50_000), ties, powers, -powers, special])
    values = np.concatenate([values, np.nextafter(values, 0.0)])
    text = _core.json_rows(["L"] * len(values), values.reshape(-1, 1), ["", ":", ""])
    assert text.split(",\n") == ['"L":' + repr(float(v)) for v in values]
    name = 'é"\\\n\x01\U0001f600'
    assert _core.json_rows([name], np.zeros((1, 0)), ["[", "]"]) == "[" + json.dumps(name) + "]"
    with pytest.raises(ValueError, match="not finite"):
        _core.json_rows(["L"], np.array([[math.nan]]), ["", "", ""])
    with pytest.raises(ValueError, match="do not fit"):
        _core.json_rows(["L", "R"], np.zeros((1, 1)), ["", "", ""])


def test_a_tab_builds_its_engine_with_its_closing_token(monkeypatch: pytest.MonkeyPatch, big: Scenario) -> None:
    from fastapi.testclient import TestClient
    from treeik.gui import worker
    from treeik.gui.server import create_app

    seen: list[Any] = []
    real = worker.build

    def build(scenario: Any, params: Any, seed: Any, cancel: Any = None) -> Any:
        seen.append(cancel)
        return real(scenario, params, seed, cancel)

    monkeypatch.setattr(worker, "build", build)
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url="http://127.0.0.1:8000") as c:
        bench = c.app.state.bench  # type: ignore[attr-defined]
        with c.websocket_connect("ws://127.0.0.1:8000/ws", headers={"origin": "http://127.0.0.1:8000"}) as ws:
            assert ws.receive_json()["type"] == "hello"
            ws.send_json({"type": "load", "scenario": {"source": "bundled", "name": "report-example"}})
            while ws.receive_json()["type"] != "frame":
                pass
            run = next(iter(bench.runs))
            assert seen == [run.closing] and not run.closing.cancelled
            ws.send_json({"type": "stop"})  # a stop is not a closed tab
            assert ws.receive_json()["type"] == "state"
            assert not run.closing.cancelled
    assert run.closing.cancelled, "a closed tab cuts its engine's construction short"
    # what such a construction leaves: the engine with the individuals drawn so far
    e = real(big, {"preset": "report", "population": 300}, 1, fired())
    assert e.interrupted and len(e.population) == SLICE


def test_a_closed_tab_makes_no_snapshot_of_its_last_generation() -> None:
    from treeik.gui import worker

    sc = Scenario.load(ROOT / "python" / "treeik" / "scenarios" / "report-example.txt")
    e = treeik.Engine(sc, preset="report", seed=1)
    replay = worker.Replay(10)
    replay.add(worker.snapshot(e, 1))
    stats, snap, cut = worker.advance(e, 3, 1, replay, fired(), closing=fired())
    assert cut and snap is replay.last() and replay.kept() == [0, 0], "nothing drawn for a tab that is gone"
    stats, snap, cut = worker.advance(e, 2, 1, replay, None)
    assert not cut and snap.generation == e.generation and snap.json_text is not None, "encoded in the worker"

"""Nothing crashes, nothing is lost: hostile values at every binding entry point
raise the proper treeik exception, output files are written atomically (even
when the write fails or the process is killed), and checkpointed runs resume
bit-identically."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import treeik
from treeik import ConfigError, DocumentError, Engine, PoseError, Scenario, ScenarioError, TreeikError, _core
from treeik._atomic import write_atomic

REPORT = treeik.load_scenario("report-example")
LIMITED = treeik.load_scenario("joint-limits")

# ------------------------------------------------- panics and hostile inputs


def test_a_rust_panic_reaches_python_as_a_treeik_error() -> None:
    with pytest.raises(TreeikError, match="internal error.*boom"):
        _core._panic_for_tests("boom")


def _engine(**kw: Any) -> Engine:
    return Engine(REPORT, preset="seed", seed=1, population=8, tournament=2, **kw)


HOSTILE: list[tuple[str, Callable[[], object], type[TreeikError]]] = [
    ("evaluate NaN", lambda: REPORT.evaluate([math.nan] * 6), PoseError),
    ("evaluate inf", lambda: REPORT.evaluate([math.inf] * 6), PoseError),
    ("evaluate too few", lambda: REPORT.evaluate([0.0] * 5), PoseError),
    ("evaluate a string", lambda: REPORT.evaluate("LLRR"), PoseError),
    ("evaluate mapping with int keys", lambda: REPORT.evaluate({1: 2}), PoseError),
    ("evaluate mapping with str values", lambda: REPORT.evaluate({"L": "x"}), PoseError),
    ("evaluate unknown path", lambda: REPORT.evaluate({"X": 0.0}), PoseError),
    ("evaluate outside limits", lambda: LIMITED.evaluate([1000.0] * LIMITED.dof), PoseError),
    ("evaluate unknown objective", lambda: REPORT.evaluate([0.0] * 6, objective="cubic"), ConfigError),
    ("evaluate_many 1-D", lambda: REPORT.evaluate_many(np.zeros(6)), PoseError),
    ("evaluate_many 3-D", lambda: REPORT.evaluate_many(np.zeros((2, 6, 1))), PoseError),
    ("evaluate_many wrong width", lambda: REPORT.evaluate_many(np.zeros((2, 5))), PoseError),
    ("evaluate_many no columns", lambda: REPORT.evaluate_many(np.zeros((3, 0))), PoseError),
    ("evaluate_many NaN", lambda: REPORT.evaluate_many(np.full((2, 6), np.nan)), PoseError),
    ("evaluate_many ragged", lambda: REPORT.evaluate_many([[0.0] * 6, [0.0]]), PoseError),
    ("evaluate_many strings", lambda: REPORT.evaluate_many([["a"] * 6]), PoseError),
    ("parse an int", lambda: Scenario.parse(5), ScenarioError),
    ("parse None", lambda: Scenario.parse(None), ScenarioError),
    ("load a directory", lambda: Scenario.load(Path(treeik.__file__).parent), ScenarioError),
    ("load a missing file", lambda: Scenario.load("/nonexistent/x.txt"), ScenarioError),
    ("load a NUL path", lambda: Scenario.load("a\0b"), ScenarioError),
    ("population 0", lambda: Engine(REPORT, population=0), ConfigError),
    ("population -1", lambda: Engine(REPORT, population=-1), ConfigError),
    ("population 10**30", lambda: Engine(REPORT, population=10**30), ConfigError),
    ("population 2**62", lambda: Engine(REPORT, population=2**62), ConfigError),
    ("tournament > population", lambda: Engine(REPORT, population=10, tournament=11), ConfigError),
    ("tournament -1", lambda: Engine(REPORT, tournament=-1), ConfigError),
    ("crossover_paths unknown", lambda: Engine(REPORT, crossover_paths=["X"]), ConfigError),
    ("crossover_paths a string", lambda: Engine(REPORT, crossover_paths="LR"), ConfigError),
    ("crossover_paths empty", lambda: Engine(REPORT, crossover_paths=[]), ConfigError),
    ("crossover_paths twice", lambda: Engine(REPORT, crossover_paths=["L", "L"]), ConfigError),
    ("crossover_paths ints", lambda: Engine(REPORT, crossover_paths=[1]), ConfigError),
    ("threads 0", lambda: Engine(REPORT, threads=0), ConfigError),
    ("threads 10**6", lambda: Engine(REPORT, threads=10**6), ConfigError),
    ("seed -1", lambda: Engine(REPORT, seed=-1), ConfigError),
    ("seed 2**64", lambda: Engine(REPORT, seed=2**64), ConfigError),
    ("seed 1.5", lambda: Engine(REPORT, seed=1.5), ConfigError),  # type: ignore[arg-type]
    ("unknown preset", lambda: Engine(REPORT, preset="slow"), ConfigError),
    ("unknown parameter", lambda: Engine(REPORT, populaton=5), ConfigError),
    ("mutation_angle NaN", lambda: Engine(REPORT, mutation_angle=math.nan), ConfigError),
    ("mutation_angle 0", lambda: Engine(REPORT, mutation_angle=0.0), ConfigError),
    ("infeasible_share NaN", lambda: Engine(REPORT, infeasible_share=math.nan), ConfigError),
    ("mutation_chance 2", lambda: Engine(REPORT, mutation_chance=2.0), ConfigError),
    ("direct_inheritance a string", lambda: Engine(REPORT, direct_inheritance="a"), ConfigError),
    ("generations_per_level 0", lambda: Engine(REPORT, generations_per_level=0), ConfigError),
    ("generations_per_level 2**40", lambda: Engine(REPORT, generations_per_level=2**40), ConfigError),
    ("unknown mutation", lambda: Engine(REPORT, mutation="none"), ConfigError),
    ("unknown crossover", lambda: Engine(REPORT, crossover="none"), ConfigError),
    ("unknown selection", lambda: Engine(REPORT, selection="none"), ConfigError),
    ("unknown objective", lambda: Engine(REPORT, objective="none"), ConfigError),
    ("walls a string", lambda: Engine(REPORT, walls="no"), ConfigError),
    ("not a scenario", lambda: Engine("report-example"), ConfigError),  # type: ignore[arg-type]
    ("step -1", lambda: _engine().step(-1), ConfigError),
    ("step 1.5", lambda: _engine().step(1.5), ConfigError),  # type: ignore[arg-type]
    ("segments -1", lambda: _engine().segments(-1), ConfigError),
    ("segments a string", lambda: _engine().segments("3"), ConfigError),  # type: ignore[arg-type]
    ("solved a string", lambda: _engine().solved("x"), ConfigError),  # type: ignore[arg-type]
    ("resume empty text", lambda: _core.Engine.resume_json(""), DocumentError),
    ("resume deep nesting", lambda: _core.Engine.resume_json("[" * 100_000), DocumentError),
]


@pytest.mark.parametrize(("case", "call", "error"), HOSTILE, ids=[h[0] for h in HOSTILE])
def test_hostile_input_raises_the_proper_error(case: str, call: Callable[[], object], error: type) -> None:
    with pytest.raises(error) as info:
        call()
    assert str(info.value)


def test_huge_k_and_nan_distance_are_answered() -> None:
    e = _engine()
    assert e.segments(10**30).shape == (8, 6, 4)
    assert e.segments(0).shape == (0, 6, 4)
    assert e.solved(math.nan) is False


def _checkpoint(**changes: Any) -> str:
    e = _engine()
    e.step(2)
    doc = json.loads(e._core.checkpoint_json())
    for key, value in changes.items():
        target = doc
        *parents, last = key.split(".")
        for k in parents:
            target = target[int(k)] if isinstance(target, list) else target[k]
        if value is _DELETE:
            del target[int(last) if isinstance(target, list) else last]
        else:
            target[int(last) if isinstance(target, list) else last] = value
    return json.dumps(doc, allow_nan=True)


_DELETE = object()

BAD_CHECKPOINTS: list[tuple[str, dict[str, Any], str]] = [
    ("an individual too few", {"population.0": _DELETE}, "holds 7 individuals"),
    ("an angle too few", {"population.0.0": _DELETE}, "individual 0: a pose needs 6 angles"),
    ("a NaN angle", {"population.0.0": math.nan}, "not a valid checkpoint"),
    ("a string angle", {"population.0.0": "x"}, "not a valid checkpoint"),
    ("a negative population", {"config.population": -5}, "not a valid checkpoint"),
    ("population 0", {"config.population": 0}, "population"),
    ("threads 0", {"config.threads": 0}, "threads"),
    ("a negative generation", {"generation": -1}, "not a valid checkpoint"),
    ("the largest generation", {"generation": 2**64 - 1}, "generation"),
    ("history too short", {"history.0": _DELETE}, "history has 2 entries for generation 2"),
    ("negative seconds", {"seconds": -1.0}, "seconds"),
    ("too few evaluations", {"evaluations": 1}, "evaluations"),
    ("an unknown field", {"extra": 1}, "unknown field"),
    ("another format", {"format": "treeik-checkpoint-0"}, "unknown format"),
    ("a broken scenario", {"scenario_text": "8\n"}, "scenario does not parse"),
    ("a wrong fingerprint", {"scenario_fingerprint": "0" * 16}, "made for another scenario"),
]


@pytest.mark.parametrize(("case", "changes", "fragment"), BAD_CHECKPOINTS, ids=[b[0] for b in BAD_CHECKPOINTS])
def test_bad_checkpoint_is_refused(tmp_path: Path, case: str, changes: dict[str, Any], fragment: str) -> None:
    p = tmp_path / "bad.json"
    p.write_text(_checkpoint(**changes))
    with pytest.raises(TreeikError, match=fragment) as info:
        Engine.load(p)
    if isinstance(info.value, DocumentError):
        assert str(p) in str(info.value)


# --------------------------------------------------------------- atomic writes


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


@pytest.mark.parametrize("failing", ["fsync", "replace", "write"])
def test_failed_write_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, failing: str) -> None:
    p = tmp_path / "out.json"
    write_atomic(p, "old contents\n")

    def boom(*_: object, **__: object) -> None:
        raise OSError(28, "No space left on device")

    if failing == "write":
        real_fdopen = os.fdopen

        class Broken:
            def __init__(self, f: Any):
                self.f = f

            def __enter__(self) -> Broken:
                return self

            def __exit__(self, *exc: object) -> None:
                self.f.close()

            def write(self, data: bytes) -> None:
                self.f.write(data[: len(data) // 2])
                boom()

        monkeypatch.setattr(os, "fdopen", lambda fd, mode: Broken(real_fdopen(fd, mode)))
    else:
        monkeypatch.setattr(os, failing, boom)
    with pytest.raises(OSError, match="No space left"):
        write_atomic(p, "new contents that must not be half written\n" * 1000)
    monkeypatch.undo()
    assert p.read_text() == "old contents\n"
    assert _leftovers(tmp_path) == []


def test_interrupted_write_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = tmp_path / "c.json"
    e = _engine()
    e.save(p)
    before = p.read_bytes()

    def interrupt(*_: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupt)
    e.step(1)
    with pytest.raises(KeyboardInterrupt):
        e.save(p)
    monkeypatch.undo()
    assert p.read_bytes() == before
    assert Engine.load(p).generation == 0
    assert _leftovers(tmp_path) == []


def test_every_output_goes_through_write_atomic(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """solve -o, --stats, run --checkpoint and render -o all write by temp file and rename."""
    from treeik import cli

    renamed: list[str] = []
    real_replace = os.replace

    def spy(src: str, dst: Any) -> None:
        assert Path(src).name.endswith(".tmp") and Path(src).resolve().parent == Path(dst).resolve().parent
        renamed.append(Path(dst).name)
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", spy)
    monkeypatch.chdir(tmp_path)
    scenario = str(treeik.bundled_path("report-example"))
    common = ["--preset", "seed", "--population", "20", "--seed", "1"]
    assert cli.main(["solve", scenario, *common, "--max-generations", "2", "-o", "s.json", "--stats", "s.csv"]) in (0, 1)
    assert cli.main(["run", scenario, *common, "--generations", "2", "--checkpoint", "c.json", "--stats", "r.jsonl"]) == 0
    assert cli.main(["render", scenario, "--solution", "s.json", "-o", "b.svg"]) == 0
    assert {"s.json", "s.csv", "c.json", "r.jsonl", "b.svg"} <= set(renamed)
    assert _leftovers(tmp_path) == []


def test_unwritable_output_exits_2_naming_the_file(cli: Callable[..., Any], tmp_path: Path) -> None:
    scenario = treeik.bundled_path("report-example")
    for args in (
        ["run", scenario, "--generations", "1", "--checkpoint", tmp_path / "no" / "c.json"],
        ["run", scenario, "--generations", "1", "--stats", tmp_path / "no" / "s.csv"],
        ["solve", scenario, "--max-generations", "1", "-o", tmp_path / "no" / "s.json"],
    ):
        r = cli(*args, "--preset", "seed", "--population", "20")
        assert r.returncode == 2, r.stderr
        assert str(tmp_path / "no") in r.stderr
        assert "Traceback" not in r.stderr


def test_sigkill_while_checkpointing_never_leaves_a_broken_file(tmp_path: Path) -> None:
    """A run checkpointing every generation, killed at arbitrary moments: the
    checkpoint and the statistics always hold a complete earlier state."""
    ck, stats = tmp_path / "c.json", tmp_path / "s.csv"
    scenario = treeik.bundled_path("deep-tree")
    seen = -1
    for delay in (0.05, 0.2, 0.45):
        args = [
            "run",
            scenario,
            "--generations",
            "100000",
            "--checkpoint",
            ck,
            "--checkpoint-every",
            "1",
            "--stats",
            stats,
            "--preset",
            "seed",
            "--population",
            "200",
            "--seed",
            "9",
        ]
        if ck.exists():
            args = [
                "run",
                "--resume",
                ck,
                "--generations",
                "100000",
                "--checkpoint",
                ck,
                "--checkpoint-every",
                "1",
                "--stats",
                stats,
            ]
        proc = subprocess.Popen(
            [sys.executable, "-m", "treeik.cli", *map(str, args)],
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # wait until this process has written a checkpoint of its own
            if ck.exists() and Engine.load(ck).generation > seen + 1:
                break
            time.sleep(0.02)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        assert proc.returncode == -signal.SIGKILL
        e = Engine.load(ck)  # complete and valid, never half-written
        assert e.generation > seen
        seen = e.generation
        with stats.open() as f:
            rows = list(csv.DictReader(f))
        assert [int(r["generation"]) for r in rows] == list(range(len(rows)))
        assert len(rows) >= 1
    # The run continues from the last checkpoint.
    e = Engine.load(ck)
    e.step(1)
    assert e.generation == seen + 1


# ---------------------------------------------------------- checkpoint and resume


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return [{k: v for k, v in r.items() if k != "seconds"} for r in csv.DictReader(f)]


def _same_run(a: Engine, b: Engine) -> None:
    assert a.generation == b.generation and a.evaluations == b.evaluations
    assert a.history == b.history  # Statistics equality ignores the seconds
    pa, pb = a.population, b.population
    assert pa.angles.tobytes() == pb.angles.tobytes()
    assert pa.scores.tobytes() == pb.scores.tobytes()
    assert pa.violations.tobytes() == pb.violations.tobytes()


@pytest.mark.parametrize(
    ("scenario", "preset"),
    [("report-example", ["--preset", "seed", "--population", "60"]), ("unreachable", ["--preset", "fast"])],
)
def test_cli_resume_is_bit_identical(cli: Callable[..., Any], tmp_path: Path, scenario: str, preset: list[str]) -> None:
    path = treeik.bundled_path(scenario)
    r = cli("run", path, "--generations", "40", "--stats", "a.csv", "--seed", "5", "--checkpoint", "full.json", *preset)
    assert r.returncode == 0, r.stderr
    r = cli("run", path, "--generations", "20", "--checkpoint", "c.json", "--seed", "5", *preset)
    assert r.returncode == 0, r.stderr
    r = cli("run", "--resume", "c.json", "--generations", "20", "--stats", "b.csv", "--checkpoint", "end.json")
    assert r.returncode == 0, r.stderr
    a, b = _rows(tmp_path / "a.csv"), _rows(tmp_path / "b.csv")
    assert len(a) == 41
    assert a == b
    _same_run(Engine.load(tmp_path / "full.json"), Engine.load(tmp_path / "end.json"))


def test_api_save_load_is_bit_identical(tmp_path: Path) -> None:
    for preset in ("seed", "fast"):
        sc = treeik.load_scenario("narrow-passage")
        kw: dict[str, Any] = {"population": 40} if preset == "seed" else {}
        straight = Engine(sc, preset=preset, seed=11, **kw)
        straight.step(12)
        first = Engine(sc, preset=preset, seed=11, **kw)
        first.step(6)
        first.save(tmp_path / f"{preset}.json")
        for resumed in (Engine.load(tmp_path / f"{preset}.json"), Engine.load(tmp_path / f"{preset}.json", sc)):
            assert resumed.config == first.config
            resumed.step(6)
            _same_run(straight, resumed)


def test_checkpoint_of_another_scenario_is_refused(cli: Callable[..., Any], tmp_path: Path) -> None:
    r = cli(
        "run",
        treeik.bundled_path("report-example"),
        "--generations",
        "1",
        "--checkpoint",
        "c.json",
        "--preset",
        "seed",
        "--population",
        "20",
    )
    assert r.returncode == 0, r.stderr
    with pytest.raises(DocumentError, match="made for another scenario"):
        Engine.load(tmp_path / "c.json", treeik.load_scenario("narrow-passage"))
    r = cli("run", treeik.bundled_path("narrow-passage"), "--resume", "c.json", "--generations", "1")
    assert r.returncode == 2
    assert "c.json" in r.stderr and "another scenario" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("damage", ["truncated", "flipped", "empty", "binary", "missing"])
def test_corrupt_checkpoint_is_refused(cli: Callable[..., Any], tmp_path: Path, damage: str) -> None:
    e = _engine()
    e.save(tmp_path / "good.json")
    text = (tmp_path / "good.json").read_bytes()
    bad = tmp_path / "bad.json"
    if damage == "truncated":
        bad.write_bytes(text[: len(text) // 2])
    elif damage == "flipped":
        i = text.index(b'"population":[[') + 16
        bad.write_bytes(text[:i] + b"x" + text[i + 1 :])
    elif damage == "empty":
        bad.write_bytes(b"")
    elif damage == "binary":
        bad.write_bytes(b"\xff\xfe\x00" * 100)
    r = cli("run", "--resume", bad, "--generations", "1")
    assert r.returncode == 2
    assert str(bad) in r.stderr and "Traceback" not in r.stderr
    with pytest.raises(DocumentError, match="bad.json"):
        Engine.load(bad)

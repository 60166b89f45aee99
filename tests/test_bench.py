"""The benchmark harness: the baselines' objective, the runner's accounting with a fake engine,
and an end-to-end ``treeik bench --quick`` writing tables and a plot."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest
from treeik import Scenario, load_scenario
from treeik.bench import baselines, report
from treeik.bench.baselines import PenalisedObjective, _Stop
from treeik.bench.runner import SOLVERS, cmd_bench, engine_solver
from treeik.bench.suite import full_suite, quick_suite
from treeik.bundled import bundled_path
from treeik.cli import build_parser, main
from treeik.generate import generate
from treeik.solution import parse_solution, read_solution


def _encode(sc: Scenario, angles: list[float]) -> np.ndarray:
    lo = np.array([0.0 if e.free else e.min for e in sc.edges])
    span = np.array([360.0 if e.free else e.max - e.min for e in sc.edges])
    return (np.asarray(angles) - lo) / span


def test_objective_maps_into_the_limits_and_penalises_violations() -> None:
    sc = load_scenario("joint-limits")
    obj = PenalisedObjective(sc, budget=1000)
    x = np.random.default_rng(0).uniform(-3, 4, (50, sc.dof))  # also outside [0, 1]: reflected back
    a = obj.angles(x)
    lo, hi = np.array([e.min for e in sc.edges]), np.array([e.max for e in sc.edges])
    assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)
    values = obj(x)
    assert obj.evaluations == 50
    for row, v in zip(a, values, strict=True):
        ev = sc.evaluate(row.tolist(), objective="squared")
        assert v == pytest.approx(ev.score + obj.penalty * ev.violations)
    # any feasible pose beats any infeasible one
    assert obj.penalty > len(sc.leaves) * (sc.width**2 + sc.height**2) - 1e-9


def test_objective_wraps_free_joints() -> None:
    sc = load_scenario("report-example")
    obj = PenalisedObjective(sc, budget=10)
    a = obj.angles(np.array([[0.25, 1.25, -0.75, 0.5, 0.0, 0.999]]))
    assert a[0, :3] == pytest.approx([90.0, 90.0, 90.0])
    assert np.all((a >= 0) & (a < 360))


def test_objective_stops_at_the_budget_and_at_success() -> None:
    sc = load_scenario("report-example")
    obj = PenalisedObjective(sc, budget=25)
    x = np.random.default_rng(1).random((20, sc.dof))
    obj(x)
    with pytest.raises(_Stop):
        obj(x)  # only 5 of these 20 fit in the budget
    assert obj.evaluations == 25
    out = obj.outcome()
    assert not out.solved and out.evaluations == 25

    exact = read_solution(bundled_path("report-example").with_suffix(".solution.json"), sc)
    obj = PenalisedObjective(sc, budget=1000)
    batch = np.vstack([x[:3], _encode(sc, exact), x[3:6]])
    with pytest.raises(_Stop):
        obj(batch)
    out = obj.outcome()
    assert out.solved and out.evaluations == 4  # the 4th row of the batch was the exact pose
    assert out.best_max_distance is not None and out.best_max_distance <= 1e-6


def test_cma_es_solves_an_easy_chain_and_is_deterministic() -> None:
    text, _ = generate("chain", 2, seed=4)
    sc = Scenario.parse(text)
    a = baselines.cma_es(sc, seed=3, budget=4000)
    b = baselines.cma_es(sc, seed=3, budget=4000)
    assert a.solved and 0 < a.evaluations <= 4000
    assert a.best_max_distance is not None and a.best_max_distance <= 1e-6
    assert (a.evaluations, a.best_score) == (b.evaluations, b.best_score)


def test_differential_evolution_spends_exactly_the_budget_when_unsolved() -> None:
    sc = load_scenario("unreachable")
    out = baselines.differential_evolution(sc, seed=0, budget=700)
    again = baselines.differential_evolution(sc, seed=0, budget=700)
    assert not out.solved and out.evaluations == 700
    assert out.best_score is not None and out.best_score >= 3.570307  # the bound proven in the file
    assert out.best_score == again.best_score


@dataclass
class _Individual:
    angles: np.ndarray
    score: float
    violations: int
    feasible: bool
    max_distance: float


class FakeEngine:
    """Stands in for treeik.Engine: after ``SOLVE_AFTER`` generations its best feasible pose is the
    scenario's known reference pose (if it has one); each generation costs ``POPULATION`` evaluations."""

    POPULATION = 50
    SOLVE_AFTER = 3
    references: dict[str, list[float]] = {}

    def __init__(self, scenario: Scenario, *, preset: str = "fast", seed: int | None = None) -> None:
        self.scenario, self.preset, self.seed = scenario, preset, seed
        self.generation = 0
        self.evaluations = self.POPULATION
        self.ref = self.references.get(scenario.to_text())

    interrupted = False

    def set_cancel(self, cancel: object) -> None:
        pass

    def step(self, n: int = 1) -> list[object]:
        self.generation += n
        self.evaluations += n * self.POPULATION
        return []

    @property
    def best_feasible(self) -> _Individual | None:
        if self.ref is None or (self.preset == "report" and self.generation < 1):
            return None
        ev = self.scenario.evaluate(self.ref)
        if self.preset == "report" or self.generation < self.SOLVE_AFTER:
            return None if not ev.feasible else _Individual(np.array(self.ref), ev.score + 1, 0, True, 0.5)
        return _Individual(np.array(self.ref), ev.score, ev.violations, ev.feasible, ev.max_distance)

    def solved(self, target_distance: float = 1e-6) -> bool:
        best = self.best_feasible
        return self.preset == "fast" and best is not None and best.max_distance <= target_distance


@pytest.fixture
def fake_engine() -> type[FakeEngine]:
    refs: dict[str, list[float]] = {}
    for case in quick_suite():
        for seed in range(2):
            sc, _ = case.scenario(seed)
            if case.bundled is not None:
                path = bundled_path(case.bundled).with_suffix(".solution.json")
                if path.exists():
                    refs[sc.to_text()] = read_solution(path, sc)
            else:
                g = dict(case.generator)
                _, doc = generate(g.pop("mode"), g.pop("size"), seed=seed, **g)
                assert doc is not None
                refs[sc.to_text()] = parse_solution(doc, sc)
    FakeEngine.references = refs
    return FakeEngine


def test_engine_solver_counts_generations_and_checks_the_claim(fake_engine) -> None:
    sc = load_scenario("report-example")
    out = engine_solver("fast", fake_engine)(sc, 0, 10_000, 60.0)
    assert out.solved
    assert out.evaluations == FakeEngine.POPULATION * (1 + FakeEngine.SOLVE_AFTER)
    assert out.best_score == pytest.approx(0.0, abs=1e-9)

    out = engine_solver("fast", fake_engine)(sc, 0, 120, 60.0)  # budget spent before generation 3
    assert not out.solved and out.evaluations == 150

    class Liar(FakeEngine):
        def solved(self, target_distance: float = 1e-6) -> bool:
            return True

        @property
        def best_feasible(self) -> _Individual:
            return _Individual(np.zeros(sc.dof), 0.0, 0, True, 0.0)

    out = engine_solver("fast", Liar)(sc, 0, 1000, 60.0)
    assert not out.solved and "does not pass the check" in out.note


def test_the_solvers_are_every_preset_of_the_registry_then_the_baselines(fake_engine) -> None:
    import treeik
    from treeik import schema
    from treeik.bench.runner import BASELINES, BenchError, solvers

    assert SOLVERS == (*treeik.PRESETS, *BASELINES)
    # Every preset, by its name or an older one, runs as an engine solver.
    chosen = solvers(schema.preset_choices(), fake_engine)
    assert list(chosen) == schema.preset_choices()
    sc = load_scenario("report-example")
    for name in schema.preset_choices():
        assert chosen[name](sc, 0, 500, 60.0).note.endswith("generations")
    with pytest.raises(BenchError, match="choose from " + ", ".join(SOLVERS)):
        solvers(["nope"], fake_engine)


def test_missing_engine_is_a_clear_error(capsys, monkeypatch) -> None:
    import treeik

    monkeypatch.delattr(treeik, "Engine", raising=False)
    assert main(["bench", "--quick", "--solvers", "fast"]) == 2
    assert "treeik.Engine is not available" in capsys.readouterr().err


def test_quantile_counts_failures_as_infinite() -> None:
    assert report.quantile([3.0, 1.0, 2.0], 0.5) == 2.0
    assert report.quantile([1.0, math.inf, math.inf], 0.5) == math.inf
    assert report.quantile([1.0] * 9 + [math.inf], 0.9) == 1.0
    assert report.quantile([], 0.5) == math.inf


def test_write_section_replaces_only_its_own_section(tmp_path) -> None:
    doc = tmp_path / "performance.md"
    doc.write_text("# Performance\n\n## Evaluation throughput\n\nkeep me\n")
    report.write_section(doc, f"{report.HEADING}\n\nfirst\n")
    report.write_section(doc, f"{report.HEADING}\n\nsecond\n")
    text = doc.read_text()
    assert text == "# Performance\n\n## Evaluation throughput\n\nkeep me\n\n## Solver comparison\n\nsecond\n"
    doc.write_text(f"# P\n\n{report.HEADING}\n\nold\n\n## Evaluation throughput\n\nkeep\n")
    report.write_section(doc, f"{report.HEADING}\n\nnew\n")
    assert doc.read_text() == f"# P\n\n{report.HEADING}\n\nnew\n\n## Evaluation throughput\n\nkeep\n"


def test_full_suite_covers_the_issue() -> None:
    cases = full_suite()
    names = [c.name for c in cases]
    assert len(names) == len(set(names))
    gen = [c.generator for c in cases if c.bundled is None]
    assert {g["size"] for g in gen if g["mode"] == "depth"} >= {2, 3, 4, 5, 6}
    assert min(g["obstacles"] for g in gen) <= 10 and max(g["obstacles"] for g in gen) >= 200
    assert {"chain", "leaves"} <= {g["mode"] for g in gen}
    assert any(not c.solvable for c in cases if c.bundled is None)
    assert {c.bundled for c in cases if c.bundled} == {
        "report-example",
        "narrow-passage",
        "joint-limits",
        "chain-and-unbalanced",
        "deep-tree",
        "unreachable",
    }


def test_bench_quick_end_to_end_writes_tables_and_a_plot(tmp_path, fake_engine) -> None:
    out, png, raw = tmp_path / "performance.md", tmp_path / "bench.png", tmp_path / "raw.json"
    out.write_text("# Performance\n\n## Evaluation throughput\n\nkeep me\n")
    args = build_parser().parse_args(
        ["bench", "--quick", "--seeds", "1", "--out", str(out), "--plot", str(png), "--raw", str(raw)]
    )
    assert cmd_bench(args, engine_factory=fake_engine) == 0

    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = out.read_text()
    assert "keep me" in text and text.count(report.HEADING) == 1
    assert f"treeik bench --quick --seeds 1 --out {out} --plot {png} --raw {raw}" in text
    assert "![Share of runs solved against time, one curve per solver](bench.png)" in text
    cases = quick_suite()
    for case in cases:
        for solver in SOLVERS:
            assert (
                sum(
                    line.startswith(f"| {case.name} |") and f"| {solver} |" in line
                    for line in text.splitlines()
                )
                == 1
            )
    # the fake 'fast' solves every solvable run after 3 generations; 'report' never does
    assert "| fast | 2 | 100% |" in text and "| report | 2 | 0% |" in text

    records = json.loads(raw.read_text())
    assert len(records) == len(cases) * len(SOLVERS)
    for r in records:
        assert r["evaluations"] <= r["budget"] + FakeEngine.POPULATION
        if r["solver"] == "fast" and r["solvable"]:
            assert r["solved"] and r["evaluations"] == 200
        if not r["solvable"]:
            assert not r["solved"]
        if r["solver"] in ("cma-es", "de") and not r["solved"]:
            assert r["evaluations"] == r["budget"]


def test_bench_bad_arguments_exit_2(tmp_path, capsys) -> None:
    base = ["bench", "--quick", "--out", str(tmp_path / "p.md"), "--plot", str(tmp_path / "b.png")]
    for extra, message in [
        (["--seeds", "0"], "--seeds must be at least 1"),
        (["--solvers", "cma-es,nope"], "unknown solver 'nope'"),
        (["--solvers", "de", "--only", "no-such-case"], "matches no benchmark scenario"),
        (["--solvers", "de", "--max-seconds", "-1"], "--max-seconds must be"),
        (["--solvers", "de", "--raw", str(tmp_path / "no" / "r.json")], "does not exist"),
    ]:
        assert main([*base, *extra]) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err
    assert not (tmp_path / "p.md").exists()


def test_command_line_reproduces_the_arguments() -> None:
    from treeik.bench.runner import command

    args = SimpleNamespace(
        quick=False,
        seeds=20,
        solvers=",".join(SOLVERS),
        only=None,
        max_seconds=30.0,
        out="docs/performance.md",
        plot="docs/bench.png",
        raw=None,
    )
    assert command(args) == "treeik bench --seeds 20 --out docs/performance.md --plot docs/bench.png"


def test_bench_quick_runs_with_the_real_engine(tmp_path) -> None:
    out, png = tmp_path / "performance.md", tmp_path / "bench.png"
    assert main(["bench", "--quick", "--seeds", "1", "--out", str(out), "--plot", str(png)]) == 0
    text = out.read_text()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for solver in SOLVERS:
        assert f"| report-example | 6 | 11 | 1,500 | {solver} |" in text

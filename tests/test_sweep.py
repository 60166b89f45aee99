"""treeik sweep and treeik report: spec checking, local and Dask runs giving the same rows,
--resume, workers killed mid-sweep, and the report's tables and plots."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import time
from pathlib import Path
from typing import Any

import pytest
import treeik
from treeik.cli import main
from treeik.sweep import load_spec, parse_spec
from treeik.sweep.execute import strip_timing
from treeik.sweep.runner import run_sweep
from treeik.sweep.spec import MAX_NESTING, MAX_RUNS, SpecError
from treeik.sweep.store import HISTORIES, LOG, RUNS, read_rows


class SlowEngine:
    """The engine, slowed down per generation so that a test can kill a worker while runs are going on."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._engine = treeik.Engine(*args, **kwargs)

    def step(self, n: int = 1) -> list[Any]:
        time.sleep(0.03 * n)
        return self._engine.step(n)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._engine, name)


SMALL = """
name = "small"
scenarios = ["report-example", "chain-and-unbalanced"]
presets = ["fast"]
crossovers = ["random-child", "best-child"]
seeds = [1, 2]

[params]
population = [40]

[stop]
max_generations = 12
target_distance = 0.05
"""


def _write(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _by_id(folder: Path) -> dict[str, dict[str, Any]]:
    return {r["run_id"]: strip_timing(r) for r in read_rows(folder)}


def _histories(folder: Path) -> dict[str, list[list[str]]]:
    out = {}
    for f in sorted((folder / HISTORIES).glob("*.csv")):
        lines = [ln.split(",") for ln in f.read_text().splitlines()]
        col = lines[0].index("seconds")
        out[f.stem] = [ln[:col] + ln[col + 1 :] for ln in lines]
    return out


def _raw_lines(folder: Path) -> list[dict[str, Any]]:
    return [json.loads(ln) for ln in (folder / RUNS).read_text().splitlines()]


# --- the spec ----------------------------------------------------------------------------------------------


def test_grid_is_the_product_and_ids_are_stable(tmp_path: Path) -> None:
    spec = load_spec(_write(tmp_path, SMALL))
    assert len(spec.runs) == 2 * 1 * 2 * 2
    assert len({r.run_id for r in spec.runs}) == len(spec.runs)
    again = parse_spec(SMALL, path=tmp_path / "elsewhere.toml")
    assert [r.run_id for r in again.runs] == [r.run_id for r in spec.runs]
    other_stop = parse_spec(SMALL.replace("max_generations = 12", "max_generations = 13"), path=tmp_path / "x")
    assert not {r.run_id for r in other_stop.runs} & {r.run_id for r in spec.runs}


def test_groups_union_and_overlaps_run_once(tmp_path: Path) -> None:
    text = """
scenarios = ["report-example"]
seeds = {start = 1, stop = 4}
[stop]
max_generations = 5
[[group]]
name = "operators"
presets = ["report"]
crossovers = ["random-child", "best-child"]
mutations = ["uniform", "one-depth", "random-subtree"]
[[group]]
name = "fast"
presets = ["fast"]
[[group]]
name = "repeat"
presets = ["report"]
crossovers = ["best-child"]
mutations = ["uniform"]
"""
    spec = parse_spec(text, path=tmp_path / "g.toml")
    assert len(spec.runs) == (6 + 1) * 3
    assert {r.seed for r in spec.runs} == {1, 2, 3}
    assert {r.group for r in spec.runs} == {"operators", "fast"}


BAD_SPECS = [  # (what, text added to a good spec, key named in the message, text on the line named)
    ("unknown top-level key", "bogus = 1", "bogus", "bogus"),
    ("unknown parameter", "[params]\npopulation = [10]\npopulaton = [10]", "params.populaton", "populaton"),
    ("wrong value type", '[params]\npopulation = [10, "many"]', "params.population", "many"),
    ("unknown crossover", 'crossovers = ["sideways"]', "crossovers", "sideways"),
    ("unknown stop key", "[stop]\nmax_generation = 3", "stop.max_generation", "max_generation"),
    ("negative seed", "seeds = [-1]", "seeds", "-1"),
    ("unknown scenario", 'scenarios = ["no-such-scenario"]', "scenarios", "no-such"),
    (
        "unknown key in a group",
        '[[group]]\npresets = ["report"]\n[[group]]\nmutation = ["uniform"]',
        "group[1].mutation",
        "mutation =",
    ),
    ("a value the engine refuses", "[params]\npopulation = [50, 0]", "params.population", "population"),
    ("TOML syntax", "[params\npopulation = 3", "not valid TOML", "[params"),
]


def _spec_with(extra: str) -> str:
    """A good spec with ``extra`` added (replacing the good spec's line or table of the same key)."""
    head = extra.split("\n")[0]
    top = [t for k, t in (("scenarios", 'scenarios = ["report-example"]'), ("seeds", "seeds = [1]")) if not head.startswith(k)]
    tables = [] if head.startswith("[stop") else ["[stop]\nmax_generations = 3"]
    if head.startswith("["):
        return "\n".join([*top, *tables, extra]) + "\n"
    return "\n".join([*top, extra, *tables]) + "\n"


@pytest.mark.parametrize(("what", "extra", "key", "marker"), BAD_SPECS, ids=[b[0] for b in BAD_SPECS])
def test_bad_spec_exits_2_naming_the_key_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], what: str, extra: str, key: str, marker: str
) -> None:
    text = _spec_with(extra)
    line = next(i for i, ln in enumerate(text.splitlines(), start=1) if marker in ln)
    spec = _write(tmp_path, text)
    status = main(["sweep", str(spec), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert status == 2, err
    assert key in err
    assert f"{spec}:{line}:" in err
    assert "Traceback" not in err
    assert not (tmp_path / "out" / RUNS).exists()


def test_missing_stop_rule_and_generator_errors_are_named(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="stop"):
        parse_spec('scenarios = ["report-example"]\nseeds = [1]\n')
    with pytest.raises(SpecError, match=r"max_generations or time_limit"):
        parse_spec('scenarios = ["report-example"]\nseeds = [1]\n[stop]\ntarget_distance = 0.1\n')
    text = "scenarios = [{generate = {depth = 3, obstacles = 20, seed = 1}}]\nseeds = [1]\n[stop]\nmax_generations = 1\n"
    try:
        import treeik.generate  # noqa: F401
    except ImportError:
        with pytest.raises(SpecError, match="scenarios.generate: needs the scenario generator"):
            parse_spec(text)
    else:
        assert len(parse_spec(text).runs) == 1


# --- running -----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster() -> Any:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        protocol="tcp",
    ) as c:
        yield c


@pytest.fixture(scope="module")
def local_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("local")
    _write(tmp, SMALL)
    assert main(["sweep", str(tmp / "spec.toml"), "--workers", "2", "--out", str(tmp / "out")]) == 0
    return tmp / "out"


def test_local_sweep_stores_every_run_once(local_run: Path) -> None:
    rows = _raw_lines(local_run)
    spec = load_spec(local_run / "spec.toml")
    assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in spec.runs)
    for r in rows:
        assert (local_run / HISTORIES / f"{r['run_id']}.csv").exists()
        assert r["generations"] <= 12
        assert r["solved"] == (r["stop_reason"] == "target-distance")
        assert r["combination"]["population"] == 40
        assert r["config"]["population"] == 40
        assert r["final"]["generation"] == r["generations"]


def test_dask_gives_the_same_rows_as_local(local_run: Path, cluster: Any, tmp_path: Path) -> None:
    _sweep(_write(tmp_path, SMALL), tmp_path / "dask", "--scheduler", cluster.scheduler_address)
    assert _by_id(tmp_path / "dask") == _by_id(local_run)
    assert _histories(tmp_path / "dask") == _histories(local_run)


def test_resume_runs_only_what_is_missing(local_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    out.mkdir()
    lines = (local_run / RUNS).read_text().splitlines(keepends=True)
    # three finished rows and a fourth cut off mid-write, as a killed driver leaves it
    (out / RUNS).write_text("".join(lines[:3]) + lines[3][: len(lines[3]) // 2])
    spec = _write(tmp_path, SMALL)
    assert main(["sweep", str(spec), "--out", str(out)]) == 2  # results there and no --resume
    assert "--resume" in capsys.readouterr().err

    _sweep(spec, out, "--workers", "2", "--resume")
    log = (out / LOG).read_text().splitlines()
    queued = [ln.split()[1] for ln in log if ln.startswith("queued ")]
    first = {json.loads(ln)["run_id"] for ln in lines[:3]}
    assert len(queued) == len(lines) - 3
    assert not first & set(queued)
    rows = _raw_lines(out)
    assert len(rows) == len({r["run_id"] for r in rows}) == len(lines)
    assert {k: v for k, v in _by_id(out).items()} == _by_id(local_run)

    _sweep(spec, out, "--resume")
    log2 = (out / LOG).read_text().splitlines()[len(log) :]
    assert not [ln for ln in log2 if ln.startswith("queued ")]
    assert len(_raw_lines(out)) == len(lines)


def _sweep(spec: Path, out: Path, *args: str) -> None:
    """``treeik sweep SPEC --out OUT ARGS``, which must succeed."""
    assert main(["sweep", str(spec), "--out", str(out), *args]) == 0


def _slow_spec(tmp_path: Path) -> Path:
    return _write(
        tmp_path,
        SMALL.replace("seeds = [1, 2]", "seeds = [1, 2, 3]").replace("target_distance = 0.05", "target_distance = 0.0"),
    )


def test_dask_worker_killed_mid_sweep_loses_and_duplicates_nothing(cluster: Any, tmp_path: Path) -> None:
    from distributed import Client

    spec = load_spec(_slow_spec(tmp_path))
    with Client(cluster.scheduler_address) as client:
        pids = client.run(os.getpid)
    killed: list[int] = []

    def kill_one(row: dict[str, Any], stored: int) -> None:
        if stored == 1:  # both workers are busy with further runs now
            pid = next(p for addr, p in pids.items() if not row["worker"].endswith(f":{p}"))
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    result = run_sweep(
        spec,
        tmp_path / "dask",
        scheduler=cluster.scheduler_address,
        engine=SlowEngine,
        on_row=kill_one,
        quiet=True,
    )
    assert killed
    assert not result.failed
    rows = _raw_lines(tmp_path / "dask")
    assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in spec.runs)
    reference = tmp_path / "reference"
    run_sweep(spec, reference, workers=2, quiet=True)
    assert _by_id(tmp_path / "dask") == _by_id(reference)
    assert _histories(tmp_path / "dask") == _histories(reference)
    with Client(cluster.scheduler_address) as client:
        client.wait_for_workers(2, timeout=30)


def test_local_worker_killed_mid_sweep_loses_and_duplicates_nothing(tmp_path: Path) -> None:
    import multiprocessing

    spec = load_spec(_slow_spec(tmp_path))
    killed: list[int] = []

    def kill_one(row: dict[str, Any], stored: int) -> None:
        if stored == 1:
            child = next(
                p
                for p in multiprocessing.active_children()
                if p.name.startswith("SpawnProcess") and not row["worker"].endswith(f":{p.pid}")
            )
            os.kill(child.pid, signal.SIGKILL)
            killed.append(child.pid)

    result = run_sweep(spec, tmp_path / "out", workers=2, engine=SlowEngine, on_row=kill_one, quiet=True)
    assert killed and not result.failed
    rows = _raw_lines(tmp_path / "out")
    assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in spec.runs)
    assert "a worker process died" in (tmp_path / "out" / LOG).read_text()


# --- the report --------------------------------------------------------------------------------------------


def _fake_results(folder: Path) -> None:
    """Four seeds of two combinations with known numbers."""
    (folder / HISTORIES).mkdir(parents=True)
    rows = []
    for crossover, scores, solved in (
        ("random-child", [1.0, 2.0, 3.0, 4.0], [False] * 4),
        ("best-child", [0.0, 0.0, 8.0, 8.0], [True, True, False, False]),
    ):
        for seed, (score, ok) in enumerate(zip(scores, solved, strict=True)):
            run_id = f"{crossover}-{seed}"
            rows.append(
                {
                    "run_id": run_id,
                    "scenario": "report-example",
                    "seed": seed,
                    "combination": {"preset": "seed", "crossover": crossover, "mutation": "uniform"},
                    "stop": {"max_generations": 3, "time_limit": None, "target_distance": 1e-6},
                    "solved": ok,
                    "seconds": 1.0 + seed,
                    "evaluations": 100 * (seed + 1),
                    "generations": 3,
                    "final": {"best_score": score},
                    "best_feasible": None if score > 7 else {"score": score},
                }
            )
            hist = "generation,best_feasible_score,seconds\n" + "".join(
                f"{g},{'' if g == 0 else score + 3 - g},0\n" for g in range(4)
            )
            (folder / HISTORIES / f"{run_id}.csv").write_text(hist)
    (folder / RUNS).write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_report_tables_hold_medians_and_quartiles(tmp_path: Path) -> None:
    _fake_results(tmp_path)
    assert main(["report", str(tmp_path)]) == 0
    md = (tmp_path / "report.md").read_text()
    table = [ln for ln in md.splitlines() if ln.startswith("| random-child") or ln.startswith("| best-child")]
    random_row = next(ln for ln in table if ln.startswith("| random-child") and "0%" in ln)
    best_row = next(ln for ln in table if ln.startswith("| best-child") and "%" in ln)
    assert "| 4 | 0% | 2.5 [1.75, 3.25] |" in random_row  # score: median and quartiles of 1, 2, 3, 4
    assert "| 4 | 50% |" in best_row
    assert "| 0 [0, none] |" in best_row  # two runs of four never found a feasible pose
    assert "| 2/4 |" in md  # solved share in the overview
    for png in ("report-report-example-convergence.png", "report-report-example-success.png"):
        data = (tmp_path / png).read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n")
        assert f"]({png})" in md


def test_report_of_a_real_sweep_and_bad_folders(local_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r" / "page.md"
    (tmp_path / "r").mkdir()  # a missing folder is refused (test_cli_messages)
    assert main(["report", str(local_run), "-o", str(out)]) == 0
    md = out.read_text()
    assert "# Sweep report: small" in md
    assert "## report-example" in md and "## chain-and-unbalanced" in md
    assert len(list(out.parent.glob("page-*.png"))) == 4
    capsys.readouterr()
    assert main(["report", str(tmp_path / "nothing")]) == 2
    assert "runs.jsonl" in capsys.readouterr().err


def test_quartiles_treat_missing_feasible_as_none() -> None:
    from treeik.sweep.report import _cell

    assert _cell([1.0, 2.0, 3.0]) == "2 [1.5, 2.5]"
    assert _cell([1.0, math.inf, math.inf]) == "none [1, none]"


# --- hostile specs (issue 12): non-finite values, deep nesting, huge expansions ---------------------------
def _hostile(extra_top: str = "", stop: str = "max_generations = 3") -> str:
    return f'scenarios = ["report-example"]\nseeds = [1]\n{extra_top}\n[stop]\n{stop}\n'


@pytest.mark.parametrize("key", ["time_limit", "target_distance"])
@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "+inf"])
def test_non_finite_stop_values_are_refused_at_their_line(tmp_path: Path, key: str, value: str) -> None:
    text = _hostile(stop=f"max_generations = 3\n{key} = {value}")
    line = text.splitlines().index(f"{key} = {value}") + 1
    with pytest.raises(SpecError, match=rf"^{re.escape(str(tmp_path / 's.toml'))}:{line}: stop\.{key}: .*finite"):
        parse_spec(text, path=tmp_path / "s.toml")


@pytest.mark.parametrize("value", ["inf", "nan"])
def test_non_finite_parameter_values_are_refused_at_their_line(value: str) -> None:
    text = _hostile(f"[params]\nmutation_chance = [0.5, {value}]")
    with pytest.raises(SpecError, match=r":4: params\.mutation_chance: .*finite"):
        parse_spec(text)


@pytest.mark.parametrize("opening", ["[", "{a = "])
def test_deep_nesting_is_refused_at_its_line_without_recursion_error(opening: str) -> None:
    closing = "]" if opening == "[" else "}"
    text = _hostile("x = " + opening * 100_000 + "1" + closing * 100_000)
    with pytest.raises(SpecError, match=rf":3: arrays or tables nested more than {MAX_NESTING} levels deep"):
        parse_spec(text)


def test_nesting_inside_strings_and_comments_does_not_count() -> None:
    text = _hostile('description = "' + "[" * 100 + '"  # ' + "{" * 100)
    assert len(parse_spec(text).runs) == 1


@pytest.mark.parametrize(
    ("extra", "count", "key"),
    [
        ("seeds = {start = 0, stop = 1000000000000}", "1000000000000", "seeds"),
        (
            "[params]\npopulation = [" + ", ".join(str(i) for i in range(10, 1010)) + "]\n"
            "mutation_chance = [" + ", ".join(str(i / 1000) for i in range(1000)) + "]",
            "1000000",
            "params",
        ),
    ],
    ids=["a trillion seeds", "a million-combination grid"],
)
def test_huge_expansions_are_counted_and_refused_before_anything_is_expanded(extra: str, count: str, key: str) -> None:
    text = _hostile(extra).replace("seeds = [1]\n", "") if extra.startswith("seeds") else _hostile(extra)
    with pytest.raises(SpecError) as e:
        parse_spec(text)
    msg = str(e.value)
    assert f"{key}: expands to {count} runs" in msg and str(MAX_RUNS) in msg


def test_the_run_cap_is_documented() -> None:
    lines = (Path(__file__).resolve().parents[1] / "docs" / "reliability.md").read_text().splitlines()
    assert any(f"{MAX_RUNS:,}" in ln and "`MAX_RUNS`" in ln for ln in lines)
    assert any(f"at most {MAX_NESTING} deep" in ln and "`MAX_NESTING`" in ln for ln in lines)

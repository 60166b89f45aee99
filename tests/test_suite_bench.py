"""``treeik bench --suite`` on small subsets: the rows, the report, the leaderboard, --compare, the solver
specs and the execution paths (in-process, local processes, Dask)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import pytest
from treeik.cli import main
from treeik.suite import leaderboard, report
from treeik.sweep.store import read_rows

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _bench(tmp: Path, *extra: str, solver: str = "fast", classes: str = "full-d2,no-exact-d4", per_class: int = 2) -> int:
    lb = tmp / "leaderboard.csv"
    if not lb.exists():
        shutil.copy(leaderboard.DEFAULT, lb)
    return main(
        [
            "bench",
            "--suite",
            "treeik-suite-1",
            "--solver",
            solver,
            "--classes",
            classes,
            "--per-class",
            str(per_class),
            "--time-limit",
            "0.5",
            "--leaderboard",
            str(lb),
            *extra,
        ]
    )


@pytest.fixture(scope="module")
def fast_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("bench")
    assert _bench(tmp, "--results", str(tmp / "fast")) == 0
    return tmp / "fast"


def test_rows_follow_the_protocol(fast_run: Path) -> None:
    rows = read_rows(fast_run)
    assert sorted(r["instance"] for r in rows) == ["full-d2-001", "full-d2-002", "no-exact-d4-001", "no-exact-d4-002"]
    for r in rows:
        assert r["solver"] == "fast" and r["suite"] == "treeik-suite-1"
        assert 0 < r["evaluations"] <= r["budget"]
        # What a run reached, it reached within the run, in order of tightening tolerance.
        hits = [r["reached"][k] for k in ("1e-03", "1e-06", "1e-09") if k in r["reached"]]
        assert all(0 < e <= r["evaluations"] and 0 <= s <= r["seconds"] for e, s in hits)
        assert hits == sorted(hits)
        if r["reachable"]:
            assert "1e-09" in r["reached"] and r["best_max_distance"] <= 1e-9
        else:
            assert not r["reached"].get("1e-09")
            assert r["best_score"] is not None and r["best_known"] is not None


def test_report_tables_and_plot(fast_run: Path) -> None:
    text = (fast_run / "report.md").read_text(encoding="utf-8")
    assert text.count(report.HEADING) == 1
    assert "treeik bench --suite treeik-suite-1 --solver fast" in text
    assert "| full-d2 | fast | 2 | 100.0% | 100.0% | 100.0% |" in text
    assert "| no-exact-d4 | fast | 2 | 2/2 |" in text
    assert (fast_run / "suite-ecdf.png").read_bytes()[:4] == b"\x89PNG"


def test_a_results_folder_is_not_overwritten_and_resumes(fast_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tmp = fast_run.parent
    before = (fast_run / "runs.jsonl").read_bytes()
    assert _bench(tmp, "--results", str(fast_run)) == 2
    assert "--resume" in capsys.readouterr().err
    assert _bench(tmp, "--results", str(fast_run), "--resume") == 0
    assert "(4 already done)" in capsys.readouterr().err
    assert (fast_run / "runs.jsonl").read_bytes() == before


def test_leaderboard_changes_only_where_a_run_beat_a_record(tmp_path: Path) -> None:
    lb = tmp_path / "leaderboard.csv"
    records = leaderboard.read(leaderboard.DEFAULT)
    # One record no run can beat, one any feasible pose beats.
    unbeatable = ("treeik-suite-1", "no-exact-d4-001")
    beatable = ("treeik-suite-1", "no-exact-d4-002")
    records[unbeatable].best_score = 0.0
    records[beatable].best_score = 1e300
    lb.write_text(leaderboard.text(records.values()), encoding="utf-8")
    original = lb.read_bytes()
    assert _bench(tmp_path, "--results", str(tmp_path / "a"), classes="no-exact-d4") == 0
    assert lb.read_bytes() == original, "a run without --update-leaderboard changed the leaderboard"
    assert _bench(tmp_path, "--results", str(tmp_path / "b"), "--update-leaderboard", classes="no-exact-d4") == 0
    after = leaderboard.read(lb)
    assert after[unbeatable] == records[unbeatable]
    new = after[beatable]
    assert new.solver == "fast" and new.best_score < 1e300
    assert new.command.startswith("treeik bench --suite treeik-suite-1 --solver fast")
    row = next(r for r in read_rows(tmp_path / "b") if r["instance"] == beatable[1])
    assert new.best_score == row["best_score"]
    # Every other record is as it was.
    assert {k: v for k, v in after.items() if k != beatable} == {k: v for k, v in records.items() if k != beatable}


def test_compare_puts_two_result_sets_side_by_side(fast_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    other = tmp_path / "other"
    assert _bench(tmp_path, "--results", str(other), classes="full-d2", per_class=1) == 0
    capsys.readouterr()
    assert main(["bench", "--compare", str(fast_run), str(other)]) == 0
    out = capsys.readouterr().out
    assert f"{fast_run.name}: 1e-6" in out and f"{other.name}: 1e-6" in out
    lines = [line for line in out.splitlines() if line.startswith("| no-exact-d4 | fast |")]
    assert len(lines) == 1 and lines[0].count("—") == 3  # not in the second set
    assert main(["bench", "--compare", str(fast_run), str(tmp_path / "missing")]) == 2
    assert "not a results folder" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, message",
    [
        (["--solver", "nope"], "not a solver"),
        (["--solver", "pymoo:NOPE"], "pymoo algorithm 'NOPE'"),
        (["--solver", "nevergrad:NOPE"], "nevergrad has no optimiser"),
        (["--solver", "fast", "--classes", "nope"], "unknown class 'nope'"),
        (["--solver", "fast", "--per-class", "0"], "--per-class"),
        (["--solver", "fast", "--budget", "0"], "--budget"),
        (["--solver", "fast", "--time-limit", "-1"], "--time-limit"),
        ([], "at least one --solver"),
    ],
)
def test_bad_requests_are_refused_with_a_message(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "--suite", "treeik-suite-1", *args, "--results", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    "solver", ["cma", "scipy-de", "pymoo:DE", "nevergrad:NGOpt", f"{EXAMPLES}/python_strategy.py:OnePlusLambda"]
)
def test_every_kind_of_solver_runs_within_its_budget(solver: str, tmp_path: Path) -> None:
    results = tmp_path / "r"
    assert (
        _bench(tmp_path, "--results", str(results), "--budget", "600", solver=solver, classes="full-d2", per_class=1) == 0
    )
    (row,) = read_rows(results)
    assert row["solver"] == solver and 0 < row["evaluations"] <= 600 + 100  # a strategy's last generation may overshoot
    if row["best_score"] is not None:
        assert row["best_score"] >= 0 and math.isfinite(row["best_max_distance"])


def test_local_processes_give_the_rows_of_in_process_runs(fast_run: Path, tmp_path: Path) -> None:
    assert _bench(tmp_path, "--results", str(tmp_path / "w"), "--workers", "2") == 0
    assert _same_rows(read_rows(tmp_path / "w"), read_rows(fast_run))


@pytest.fixture(scope="module")
def cluster() -> Any:
    import distributed

    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None, protocol="tcp"
    ) as c:
        yield c


def test_dask_gives_the_rows_of_in_process_runs(fast_run: Path, cluster: Any, tmp_path: Path) -> None:
    assert _bench(tmp_path, "--results", str(tmp_path / "d"), "--scheduler", cluster.scheduler_address) == 0
    assert _same_rows(read_rows(tmp_path / "d"), read_rows(fast_run))


def _same_rows(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    """Rows equal but for timing and the worker: every run is reproducible from its seed anywhere."""

    def key(rows: list[dict[str, Any]]) -> dict[str, Any]:
        out = {}
        for r in rows:
            r = json.loads(json.dumps(r))
            for k in ("seconds", "worker"):
                r.pop(k)
            for hit in r["reached"].values():
                hit[1] = None
            if r["reachable"]:  # a run stopped by its time limit may end at another generation
                out[r["run_id"]] = r
            else:
                out[r["run_id"]] = {k: r[k] for k in ("instance", "solver", "seed", "reachable")}
        return out

    return key(a) == key(b)

"""``treeik run`` and ``treeik solve`` in a fresh process: statistics files, the
summary, solution JSON, exit statuses, refused option values, and how the
statistics of a ``--preset seed`` run behave end to end."""

from __future__ import annotations

import csv
import json
import math
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import treeik
from treeik import Scenario, bundled_path, bundled_scenarios
from treeik.cli import main

Cli = Callable[..., subprocess.CompletedProcess[str]]

REPORT = bundled_path("report-example")


def _read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def _no_traceback(r: subprocess.CompletedProcess[str]) -> None:
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout


def _main(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[int, str, str]:
    """Run ``treeik ARGV`` in this process: (exit status, stdout, stderr)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as e:  # argparse's own refusals
        code = int(e.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


# --- treeik run ---------------------------------------------------------------------------------


def test_run_writes_csv_statistics_and_a_summary(cli: Cli, tmp_path: Path) -> None:
    out = tmp_path / "out.csv"
    r = cli("run", REPORT, "--preset", "seed", "--population", "60", "--generations", "20", "--seed", "4", "--stats", out)
    assert r.returncode == 0, r.stderr
    _no_traceback(r)
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 1
    assert "preset report" in lines[0] and "seed 4" in lines[0] and "generation 20" in lines[0]
    header, rows = _read_csv(out)
    assert header == ["seed", *treeik.STATISTICS_FIELDS]
    assert len(rows) == 21
    assert [int(row["generation"]) for row in rows] == list(range(21))
    assert {row["seed"] for row in rows} == {"4"}
    assert int(rows[0]["evaluations"]) == 60
    # The summary reports the last row.
    assert f"{int(rows[-1]['evaluations'])} evaluations" in lines[0]


def test_run_writes_jsonl_statistics(cli: Cli, tmp_path: Path) -> None:
    out = tmp_path / "out.jsonl"
    r = cli("run", REPORT, "--preset", "seed", "--population", "60", "--generations", "20", "--seed", "4", "--stats", out)
    assert r.returncode == 0, r.stderr
    records = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(records) == 21
    for g, rec in enumerate(records):
        assert list(rec) == ["seed", *treeik.STATISTICS_FIELDS]
        assert rec["generation"] == g and rec["seed"] == 4
        assert rec["best_feasible_score"] is None or isinstance(rec["best_feasible_score"], float)
    # Same seed, same numbers as the CSV run (time aside).
    csv_out = tmp_path / "out.csv"
    assert (
        cli(
            "run", REPORT, "--preset", "seed", "--population", "60", "--generations", "20", "--seed", "4", "--stats", csv_out
        ).returncode
        == 0
    )
    _, rows = _read_csv(csv_out)
    for rec, row in zip(records, rows, strict=True):
        assert float(row["best_score"]) == rec["best_score"]
        assert int(row["evaluations"]) == rec["evaluations"]
        assert float(row["originality"]) == rec["originality"]


def test_run_refuses_a_bad_stats_extension(cli: Cli, tmp_path: Path) -> None:
    r = cli(
        "run",
        REPORT,
        "--preset",
        "seed",
        "--population",
        "20",
        "--tournament",
        "4",
        "--generations",
        "2",
        "--stats",
        tmp_path / "out.txt",
    )
    assert r.returncode == 2
    assert "csv" in r.stderr and "jsonl" in r.stderr
    _no_traceback(r)
    assert not (tmp_path / "out.txt").exists()


def test_run_needs_generations(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _main(capsys, "run", REPORT)
    assert code == 2
    assert "--generations" in err


# --- treeik solve -------------------------------------------------------------------------------


def test_solve_without_a_file_solves_the_report_example(cli: Cli) -> None:
    r = cli("solve", "--seed", "1")
    assert r.returncode == 0, r.stderr
    first = r.stdout.splitlines()[0]
    assert "report-example" in first and "solved" in first and "not solved" not in first
    assert "preset fast" in first and "seed 1" in first
    # One line per edge after the summary.
    assert [line.split()[0] for line in r.stdout.splitlines()[1:]] == Scenario.load(REPORT).paths


def _check_document(doc: dict[str, Any], sc: Scenario) -> None:
    angles = [e["angle"] for e in doc["edges"]]
    ev = sc.evaluate(angles, objective=doc["objective"])
    assert doc["score"] == ev.score
    assert doc["violations"] == ev.violations
    assert doc["feasible"] == (ev.violations == 0)
    assert doc["max_distance"] == ev.max_distance
    assert [e["path"] for e in doc["edges"]] == sc.paths
    assert [leaf["path"] for leaf in doc["leaves"]] == sc.leaves
    for leaf, d in zip(doc["leaves"], ev.leaf_distances, strict=True):
        assert leaf["distance"] == pytest.approx(float(d), abs=1e-15)


def test_solve_json_and_output_file(cli: Cli, tmp_path: Path) -> None:
    out = tmp_path / "sol.json"
    r = cli("solve", REPORT, "--seed", "2", "--json", "-o", out)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert json.loads(out.read_text()) == doc
    sc = Scenario.load(REPORT)
    _check_document(doc, sc)
    assert doc["seed"] == 2 and doc["preset"] == "fast"
    assert doc["feasible"] and doc["max_distance"] <= 1e-6
    assert doc["generations"] >= 1 and doc["evaluations"] > 0 and doc["seconds"] >= 0


def test_solve_unsolved_exits_1(cli: Cli, tmp_path: Path) -> None:
    out = tmp_path / "sol.json"
    r = cli("solve", "--preset", "seed", "--max-generations", "5", "--seed", "3", "-o", out)
    assert r.returncode == 1, r.stderr
    _no_traceback(r)
    assert "not solved" in r.stdout.splitlines()[0]
    doc = json.loads(out.read_text())
    assert doc["preset"] == "report" and doc["generations"] == 5
    _check_document(doc, Scenario.load(REPORT))


def test_solve_unreachable_exits_1_with_a_document(cli: Cli) -> None:
    sc_path = bundled_path("unreachable")
    r = cli("solve", sc_path, "--seed", "1", "--max-generations", "30", "--json")
    assert r.returncode == 1
    doc = json.loads(r.stdout)
    _check_document(doc, Scenario.load(sc_path))
    assert doc["max_distance"] > 1e-6


BAD_OPTIONS = [
    ["--mutation", "bogus"],
    ["--crossover", "bogus"],
    ["--selection", "bogus"],
    ["--objective", "cubic"],
    ["--preset", "slow"],
    ["--tournament", "0"],
    ["--tournament", "1000"],
    ["--population", "-5"],
    ["--population", "0"],
    ["--mutation-chance", "-0.5"],
    ["--mutation-chance", "abc"],
    ["--mutation-angle", "-3"],
    ["--infeasible-share", "2"],
    ["--direct-inheritance", "nan"],
    ["--generations-per-level", "0"],
    ["--generations-per-level", "-1"],
    ["--threads", "0"],
    ["--crossover-paths", "X"],
    ["--seed", "-1"],
    ["--seed", str(2**64)],
    ["--seed", "1.5"],
]


@pytest.mark.parametrize("command", ["run", "solve"])
@pytest.mark.parametrize("option", BAD_OPTIONS, ids=[" ".join(o) for o in BAD_OPTIONS])
def test_bad_option_values_exit_2(capsys: pytest.CaptureFixture[str], command: str, option: list[str]) -> None:
    extra = ["--generations", "1"] if command == "run" else ["--max-generations", "1"]
    code, out, err = _main(capsys, command, REPORT, *extra, *option)
    assert code == 2, (out, err)
    assert err.strip()
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "option, message",
    [(["--mutation", "bogus"], "invalid choice"), (["--tournament", "0"], "tournament"), (["--seed", str(2**64)], "2**64")],
)
def test_bad_option_values_exit_2_in_a_fresh_process(cli: Cli, option: list[str], message: str) -> None:
    r = cli("solve", REPORT, *option)
    assert r.returncode == 2
    assert message in r.stderr
    _no_traceback(r)


@pytest.mark.parametrize("option", [["--max-generations", "-1"], ["--time-limit", "0"], ["--target-distance", "-1"]])
def test_bad_solve_limits_exit_2(capsys: pytest.CaptureFixture[str], option: list[str]) -> None:
    code, _, err = _main(capsys, "solve", *option)
    assert code == 2
    assert err.strip() and "Traceback" not in err


def test_missing_scenario_file_exits_2(cli: Cli, tmp_path: Path) -> None:
    r = cli("solve", tmp_path / "nope.txt")
    assert r.returncode == 2
    assert "nope.txt" in r.stderr
    _no_traceback(r)


# --- end to end: the report's algorithm -------------------------------------------------------


@pytest.mark.parametrize("name", sorted(bundled_scenarios()))
def test_seed_preset_statistics_behave(cli: Cli, tmp_path: Path, name: str) -> None:
    out = tmp_path / "stats.csv"
    r = cli(
        "run", bundled_path(name), "--preset", "seed", "--population", "100", "--generations", "40", "--seed", "7", "--stats", out
    )
    assert r.returncode == 0, r.stderr
    _, rows = _read_csv(out)
    assert len(rows) == 41
    best_feasible = [float(row["best_feasible_score"]) if row["best_feasible_score"] else None for row in rows]
    # Feasible individuals appear, and once one exists the best feasible score never worsens
    # (the seed selection always keeps the best feasible individual).
    assert best_feasible[-1] is not None
    first = next(i for i, v in enumerate(best_feasible) if v is not None)
    tail = best_feasible[first:]
    assert all(v is not None for v in tail)
    assert all(b <= a for a, b in zip(tail, tail[1:], strict=False))
    evaluations = [int(row["evaluations"]) for row in rows]
    assert all(b > a for a, b in zip(evaluations, evaluations[1:], strict=False))
    for row in rows:
        assert 0 < float(row["originality"]) <= 1
        assert float(row["var_score"]) >= 0 and float(row["var_violations"]) >= 0
        assert 0 <= float(row["diversity"]) <= 1
        assert float(row["best_score"]) <= float(row["mean_score"])
        assert float(row["mean_violations"]) >= 0
        if row["best_feasible_score"]:
            assert float(row["best_feasible_score"]) >= float(row["best_score"])
        assert math.isfinite(float(row["best_max_distance"]))


def test_resume_refuses_parameter_flags(tmp_path: Path) -> None:
    """A resumed run keeps its checkpoint's parameters; flags that would change them are refused."""
    from treeik.cli import main

    ckpt = tmp_path / "c.json"
    sc = str(Path(treeik.bundled_path("report-example")))
    assert main([
        "run", sc, "--preset", "seed", "--population", "30", "--tournament", "4",
        "--generations", "2", "--checkpoint", str(ckpt), "--seed", "1",
    ]) == 0
    assert main(["run", "--resume", str(ckpt), "--generations", "1", "--population", "40"]) == 2
    assert main(["run", "--resume", str(ckpt), "--generations", "1", "--seed", "3"]) == 2
    assert main(["run", "--resume", str(ckpt), "--generations", "1"]) == 0

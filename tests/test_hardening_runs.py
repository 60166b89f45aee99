"""Issue 12's classes of hostile input, continued: ``treeik report`` on damaged results folders,
resumed runs and their remembered files, missing files, and the newcomer's path through the
README (files, outputs and numbers: test_hardening.py)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import treeik
from treeik import Engine

REPORT = treeik.bundled_path("report-example")
Cli = Callable[..., subprocess.CompletedProcess[str]]

# ------------------------------------------------------------------ 3. treeik report on damaged folders


def _row(run_id: str, n: int, **changes: Any) -> dict[str, Any]:
    row: dict[str, Any] = {
        "run_id": run_id,
        "scenario": "report-example",
        "seed": n,
        "combination": {"preset": "seed", "crossover": "random-child" if n % 2 else "best-child"},
        "stop": {"max_generations": 3, "time_limit": None, "target_distance": 1e-6},
        "solved": n % 2 == 0,
        "seconds": 1.0 + n,
        "evaluations": 100,
        "generations": 3,
        "final": {"best_score": 1.5},
        "best_feasible": {"score": 1.5},
    }
    row.update(changes)
    return row


def _results(folder: Path, bad_line: bytes | None = None, histories: dict[str, bytes] | None = None) -> Path:
    """Two good rows around one damaged line (line 2); each good run has a history."""
    (folder / "histories").mkdir(parents=True)
    lines = [json.dumps(_row("good-1", 1)).encode()]
    if bad_line is not None:
        lines.append(bad_line)
    lines.append(json.dumps(_row("good-2", 2)).encode())
    (folder / "runs.jsonl").write_bytes(b"\n".join(lines) + b"\n")
    for run_id in ("good-1", "good-2"):
        (folder / "histories" / f"{run_id}.csv").write_bytes(
            (histories or {}).get(run_id, b"generation,best_feasible_score,seconds\n0,,0\n1,2.5,0\n2,1.5,0\n")
        )
    return folder


def _dump(row: Any) -> bytes:
    return json.dumps(row).encode()


def _without(key: str) -> bytes:
    row = _row("bad", 3)
    del row[key]
    return _dump(row)


BAD_ROWS: list[tuple[str, bytes]] = [
    *((f"missing {k}", _without(k)) for k in ("run_id", "scenario", "seed", "combination", "stop", "solved", "seconds")),
    *((f"missing {k}", _without(k)) for k in ("evaluations", "generations", "final", "best_feasible")),
    ("seconds abc", _dump(_row("bad", 3, seconds="abc"))),
    ("seconds negative", _dump(_row("bad", 3, seconds=-1))),
    ("seconds Infinity", _dump(_row("bad", 3, seconds=1.0)).replace(b'"seconds": 1.0', b'"seconds": Infinity')),
    ("seconds NaN", _dump(_row("bad", 3, seconds=1.0)).replace(b'"seconds": 1.0', b'"seconds": NaN')),
    ("seconds 5001 digits", _dump(_row("bad", 3, seconds=1.0)).replace(b'"seconds": 1.0', b'"seconds": ' + b"9" * 5001)),
    ("scenario a list", _dump(_row("bad", 3, scenario=["report-example"]))),
    ("scenario null", _dump(_row("bad", 3, scenario=None))),
    ("run_id a list", _dump(_row(["bad"], 3))),  # type: ignore[arg-type]
    ("run_id a path", _dump(_row("../../etc/passwd", 3))),
    ("combination a string", _dump(_row("bad", 3, combination="seed"))),
    ("seed a string", _dump(_row("bad", 3, seed="1"))),
    ("seed a fraction", _dump(_row("bad", 3, seed=1.5))),
    ("solved a string", _dump(_row("bad", 3, solved="yes"))),
    ("evaluations a string", _dump(_row("bad", 3, evaluations="many"))),
    ("generations negative", _dump(_row("bad", 3, generations=-3))),
    ("final a string", _dump(_row("bad", 3, final="done"))),
    ("final score a string", _dump(_row("bad", 3, final={"best_score": "abc"}))),
    ("best_feasible without score", _dump(_row("bad", 3, best_feasible={}))),
    ("best_feasible score a list", _dump(_row("bad", 3, best_feasible={"score": [1]}))),
    ("stop time_limit a string", _dump(_row("bad", 3, stop={"time_limit": "abc", "target_distance": 1e-6}))),
    ("stop target_distance negative", _dump(_row("bad", 3, stop={"target_distance": -1}))),
    ("stop a list", _dump(_row("bad", 3, stop=[3]))),
    ("spec_index a string", _dump(_row("bad", 3, spec_index="first"))),
    ("a list row", b"[1, 2, 3]"),
    ("a string row", b'"run"'),
    ("null row", b"null"),
    ("not JSON", b"{this is not json"),
    ("binary bytes", b"\xff\xfe\x00\x01binary"),
    ("nested too deeply", b"[" * 100_000 + b"]" * 100_000),
]


@pytest.mark.parametrize(("case", "bad"), BAD_ROWS, ids=[c for c, _ in BAD_ROWS])
def test_report_skips_a_damaged_row_naming_its_file_and_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, case: str, bad: bytes
) -> None:
    from treeik.cli import main

    folder = _results(tmp_path / "results", bad)
    assert main(["report", str(folder)]) == 0
    err = capsys.readouterr().err
    assert f"treeik: {folder / 'runs.jsonl'}:2: " in err, err
    assert "skipped 1 of 3 rows" in err, err
    md = (folder / "report.md").read_text()
    assert "1 damaged rows of runs.jsonl were skipped" in md
    assert "2 runs: 1 scenarios" in md  # both good rows are in the tables
    assert len(err) < 2000


BAD_HISTORIES: list[tuple[str, bytes]] = [
    ("binary", b"\x89PNG\r\n\x1a\n\x00\xff\xfe"),
    ("a value abc", b"generation,best_feasible_score\n0,abc\n"),
    ("no best_feasible_score column", b"generation,seconds\n0,0\n1,0\n"),
    ("a NUL byte", b"generation,best_feasible_score\n0,1\x00\n"),
    ("a row longer than the header", b"generation,best_feasible_score\n0,1,2,3\n"),
]


@pytest.mark.parametrize(("case", "bad"), BAD_HISTORIES, ids=[c for c, _ in BAD_HISTORIES])
def test_report_leaves_a_damaged_history_out_of_the_plot(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, case: str, bad: bytes
) -> None:
    from treeik.cli import main

    folder = _results(tmp_path / "results", histories={"good-2": bad})
    assert main(["report", str(folder)]) == 0
    err = capsys.readouterr().err
    assert f"treeik: {folder / 'histories' / 'good-2.csv'}" in err, err
    assert "and 1 history files" in err
    md = (folder / "report.md").read_text()
    assert "1 damaged history files were left out of the plots" in md
    assert (folder / "report-report-example-convergence.png").read_bytes().startswith(b"\x89PNG")


def test_report_of_a_folder_with_only_damaged_rows_exits_2(cli: Cli, tmp_path: Path) -> None:
    folder = tmp_path / "results"
    folder.mkdir()
    (folder / "runs.jsonl").write_bytes(b'{"run_id": 1}\n[]\n')
    r = cli("report", folder)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert f"{folder / 'runs.jsonl'}:1: " in r.stderr and f"{folder / 'runs.jsonl'}:2: " in r.stderr
    assert "no finished runs yet (2 damaged rows skipped)" in r.stderr


def test_report_escapes_labels(cli: Cli, tmp_path: Path) -> None:
    folder = tmp_path / "results"
    (folder / "histories").mkdir(parents=True)
    evil_scenario = "<script>alert(1)</script> | [x](javascript:alert(2)) ![i](http://e/x.png)"
    rows = []
    for seed, value in ((1, "<img src=x onerror=alert(3)>"), (2, "a|b*c_d`e`\n# heading")):
        rows.append(_row(f"r{seed}", seed, scenario=evil_scenario, combination={"preset": "seed", "crossover": value}))
    (folder / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (folder / "spec.toml").write_text('name = "<b>bold</b> [l](javascript:x)"\ndescription = "<iframe src=x>"\n')
    r = cli("report", folder)
    assert r.returncode == 0, r.stderr
    md = (folder / "report.md").read_text()
    for raw in ("<script", "<img", "<b>", "<iframe", "![i]", "\n# heading"):
        assert raw not in md, raw
    assert not re.search(r"(?<!\\)\]\(javascript", md), md  # a link needs an unescaped "]("
    assert "&lt;script&gt;" in md and "&lt;img src=x onerror=alert(3)&gt;" in md
    # Every table line keeps its column count: escaped pipes do not split a cell.
    table = [ln for ln in md.splitlines() if ln.startswith("| ")]
    pipes = [len(re.findall(r"(?<!\\)\|", ln)) for ln in table]
    assert pipes == [3, 3, 3, 9, 9, 9], table  # overview: 2 columns; per scenario: 8 columns


def test_report_works_without_matplotlib_and_matplotlib_is_a_dependency(tmp_path: Path) -> None:
    import tomllib

    deps = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]["dependencies"]
    assert any(d.split(">")[0].split("=")[0].strip() == "matplotlib" for d in deps), deps
    folder = _results(tmp_path / "results")
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"  # import matplotlib now raises ImportError
        "from treeik.cli import main; sys.exit(main(['report', sys.argv[1]]))"
    )
    r = subprocess.run([sys.executable, "-c", code, str(folder)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    md = (folder / "report.md").read_text()
    assert "The plots need matplotlib" in md and "| 1/1 |" in md
    assert not list(folder.glob("*.png"))


# ------------------------------------------------------------------------------- 4. the newcomer's path

ROOT = Path(__file__).parents[1]


def readme_commands() -> list[str]:
    """The command lines of the README's command-line block (comments dropped)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("- **Command line**:", 1)[1].split("```sh", 1)[1].split("```", 1)[0]
    return [ln.split("  #", 1)[0].strip() for ln in block.splitlines() if ln.strip()]


def test_the_readme_command_block_runs_top_to_bottom(tmp_path: Path) -> None:
    """Every line, in order, in a fresh folder holding the repository's scenarios and experiments (as a
    newcomer's checkout does); only ``treeik gui`` is left out (it serves until stopped)."""
    import shutil

    for folder in ("scenarios", "experiments"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    commands = readme_commands()
    assert any("sol.json" in c and "-o" in c for c in commands[: next(i for i, c in enumerate(commands) if "render" in c)])
    ran = []
    for command in commands:
        if command.startswith("treeik gui"):
            continue
        r = subprocess.run(["bash", "-c", command], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
        # `solve` exits 1 when it stops short of the target (the seed preset's documented stall).
        allowed = (0, 1) if command.startswith("treeik solve") and "--preset" in command else (0,)
        assert r.returncode in allowed, f"{command}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
        assert "Traceback" not in r.stderr, r.stderr
        ran.append(command)
    assert len(ran) == len(commands) - 1
    for made in ("run.ckpt", "run.csv", "sol.json", "board.svg", "d5.txt", "results/report.md"):
        assert (tmp_path / made).is_file(), made
    assert len((tmp_path / "run.csv").read_text().splitlines()) == 1 + 1001  # header, generations 0..1000
    assert len(list(tmp_path.glob("bench-*/performance.md"))) == 1
    assert not (tmp_path / "docs").exists()


def test_bench_quick_leaves_the_tracked_docs_alone(cli: Cli, tmp_path: Path) -> None:
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "performance.md").write_text("# Performance\n\nkept\n")
    (docs / "bench.png").write_bytes(b"png")
    r = cli("bench", "--quick", "--seeds", "1", "--solvers", "fast", "--only", "report")
    assert r.returncode == 0, r.stderr
    assert (docs / "performance.md").read_text() == "# Performance\n\nkept\n" and (docs / "bench.png").read_bytes() == b"png"
    (made,) = tmp_path.glob("bench-*/performance.md")
    assert f"wrote {made.relative_to(tmp_path)}" in r.stderr and (made.parent / "bench.png").is_file()
    r = cli("bench", "--quick", "--seeds", "1", "--solvers", "fast", "--only", "report", "--out", "docs/performance.md")
    assert r.returncode == 0, r.stderr
    assert "## Solver comparison" in (docs / "performance.md").read_text()
    assert (docs / "bench.png").read_bytes().startswith(b"\x89PNG")


def test_a_resumed_run_goes_on_writing_its_checkpoint_and_statistics(cli: Cli, tmp_path: Path) -> None:
    common = ["--preset", "report", "--population", "20", "--seed", "3"]
    r = cli("run", REPORT, *common, "--generations", "4", "--checkpoint", "ck.json", "--stats", "run.csv")
    assert r.returncode == 0, r.stderr
    sub = tmp_path / "elsewhere"
    sub.mkdir()
    r = subprocess.run(  # from another folder: the files are the ones the run was started with
        [sys.executable, "-m", "treeik.cli", "run", "--resume", str(tmp_path / "ck.json"), "--generations", "3"],
        cwd=sub, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "as the run did" in r.stderr and str(tmp_path / "run.csv") in r.stderr
    assert Engine.load(tmp_path / "ck.json").generation == 7
    rows = (tmp_path / "run.csv").read_text().splitlines()
    assert len(rows) == 1 + 8 and rows[-1].split(",")[1] == "7"  # seed, generation 7
    assert list(sub.iterdir()) == []
    # Told otherwise: no statistics this time, and another checkpoint file.
    r = cli("run", "--resume", "ck.json", "--generations", "2", "--no-stats", "--checkpoint", "ck2.json")
    assert r.returncode == 0, r.stderr
    assert len((tmp_path / "run.csv").read_text().splitlines()) == 9
    assert Engine.load(tmp_path / "ck.json").generation == 7 and Engine.load(tmp_path / "ck2.json").generation == 9
    # The remembered files ride in the checkpoint but never reach the engine, which refuses unknown keys.
    assert json.loads((tmp_path / "ck.json").read_text())["treeik_run_files"]["stats"] == str(tmp_path / "run.csv")
    again = Engine.load(tmp_path / "ck2.json")
    assert again.run_files == {"checkpoint": True, "checkpoint_every": None, "stats": None}


def test_a_checkpoint_re_spaced_by_another_tool_resumes_as_written(cli: Cli, tmp_path: Path) -> None:
    """A user who pretty-prints a checkpoint (json.dumps, jq, an editor) can still resume it, with its
    remembered files, to the same run as the file as written."""
    common = ["--preset", "report", "--population", "20", "--seed", "3"]
    r = cli("run", REPORT, *common, "--generations", "4", "--checkpoint", "ck.json")
    assert r.returncode == 0, r.stderr
    document = json.loads((tmp_path / "ck.json").read_text())
    (tmp_path / "spaced.json").write_text(json.dumps(document))
    (tmp_path / "indented.json").write_text(json.dumps(document, indent=2) + "\n")
    for name in ("ck.json", "spaced.json", "indented.json"):
        r = cli("run", "--resume", name, "--generations", "3")
        assert r.returncode == 0, r.stderr
        assert f"writing checkpoint {name} as the run did" in r.stderr, r.stderr
    runs = [json.loads((tmp_path / n).read_text()) for n in ("ck.json", "spaced.json", "indented.json")]
    assert runs[0]["generation"] == 7
    assert runs[1]["population"] == runs[0]["population"] == runs[2]["population"]
    assert runs[1]["evaluations"] == runs[0]["evaluations"] == runs[2]["evaluations"]


def test_an_engine_checkpoint_without_remembered_files_resumes_without_writing(cli: Cli, tmp_path: Path) -> None:
    Engine(treeik.load_scenario("report-example"), preset="report", seed=1, population=8, tournament=2).save(tmp_path / "a.json")
    before = (tmp_path / "a.json").read_bytes()
    r = cli("run", "--resume", "a.json", "--generations", "2")
    assert r.returncode == 0 and "as the run did" not in r.stderr, r.stderr
    assert (tmp_path / "a.json").read_bytes() == before


def test_a_missing_file_reads_the_same_in_every_command(cli: Cli, tmp_path: Path) -> None:
    missing = tmp_path / "nope.txt"
    for args in (
        ["validate", missing],
        ["solve", missing],
        ["run", missing, "--generations", "1"],
        ["run", "--resume", missing, "--generations", "1"],
        ["render", missing, "-o", "b.svg"],
        ["render", REPORT, "--solution", missing, "-o", "b.svg"],
        ["sweep", missing, "--out", "results"],
        ["report", tmp_path],  # a folder without runs.jsonl has its own message, below
        ["gui", missing, "--no-browser", "--port", "0"],
    ):
        r = cli(*args, timeout=60)
        assert r.returncode == 2, (args, r.stderr)
        if args[0] == "report":
            assert r.stderr.startswith(f"treeik: {tmp_path}: no runs.jsonl here"), r.stderr
            continue
        assert r.stderr.strip().splitlines()[-1] == f"treeik: {missing}: No such file or directory", (args, r.stderr)


def test_python_reprs_show_python_values_and_bundled_names(cli: Cli) -> None:
    sc = treeik.load_scenario("report-example")
    assert repr(sc).startswith('Scenario(name="report-example", ')
    e = Engine(sc, preset="report", seed=1, population=8, tournament=2)
    (st,) = e.step()
    text = repr(st)
    assert "Some(" not in text
    assert f"best_feasible_score={st.best_feasible_score!r}" in text and f"best_score={st.best_score!r}" in text
    assert "best_feasible_score=None" in repr(e.history[0]) or e.history[0].best_feasible_score is not None
    while e.best_feasible is None:
        (st,) = e.step()
    assert f"best_feasible_score={st.best_feasible_score!r}," in repr(st)  # a Python float, not Some(...)
    r = cli("solve", "--json")
    assert json.loads(r.stdout)["scenario"] == "report-example"
    r = cli("solve")
    assert r.stdout.startswith("report-example: preset fast"), r.stdout

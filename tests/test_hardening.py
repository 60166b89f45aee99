"""Issue 12's classes of hostile input, each tested as a class: files that are not regular files
and reads without a bound, outputs that must not be written, numbers at the edge, damaged results
folders, and the newcomer's path through the README."""

from __future__ import annotations

import json
import os
import re
import stat
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import treeik
from conftest import BASE
from treeik import DocumentError, Engine
from treeik._atomic import write_atomic
from treeik._files import OutputError, check_output, read_input

REPORT = treeik.bundled_path("report-example")
Cli = Callable[..., subprocess.CompletedProcess[str]]

# ----------------------------------------- 1. files that are not regular files, reads without a bound


def _refused(r: subprocess.CompletedProcess[str], path: Path | str, fragment: str) -> None:
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and "panicked" not in r.stderr, r.stderr
    assert f"treeik: {path}" in r.stderr and fragment in r.stderr, r.stderr


def _inputs(tmp_path: Path, bad: Path) -> list[list[str | Path]]:
    """Every command that reads a file, with ``bad`` as that file."""
    ck = tmp_path / "ck.json"
    Engine(treeik.load_scenario("report-example"), preset="report", seed=1, population=8, tournament=2).save(ck)
    results = tmp_path / "results"
    return [
        ["validate", bad],
        ["solve", bad, "--max-generations", "1"],
        ["run", bad, "--generations", "1"],
        ["run", "--resume", bad, "--generations", "1"],
        ["render", bad, "-o", tmp_path / "b.svg"],
        ["render", REPORT, "--solution", bad, "-o", tmp_path / "b.svg"],
        ["sweep", bad, "--out", results],
        ["gui", bad, "--no-browser", "--port", "0"],
        ["track", bad, "circle", "--frames", "1"],
        ["track", "report-example", bad, "--frames", "1"],
        ["render", REPORT, "--frames", bad, "-o", tmp_path / "b.svg"],
    ]


@pytest.mark.parametrize("kind", ["fifo", "directory"])
def test_every_input_refuses_a_fifo_or_a_directory_without_blocking(cli: Cli, tmp_path: Path, kind: str) -> None:
    bad = tmp_path / "bad"
    if kind == "fifo":
        os.mkfifo(bad)  # opening it for reading would block until a writer comes
    else:
        bad.mkdir()
    fragment = "FIFO" if kind == "fifo" else "directory"
    for args in _inputs(tmp_path, bad):
        _refused(cli(*args, timeout=60), bad, fragment)


def test_reports_folder_with_a_fifo_or_device_for_its_rows_is_refused(cli: Cli, tmp_path: Path) -> None:
    folder = tmp_path / "results"
    folder.mkdir()
    os.mkfifo(folder / "runs.jsonl")
    _refused(cli("report", folder, timeout=60), folder / "runs.jsonl", "FIFO")
    (folder / "runs.jsonl").unlink()
    (folder / "runs.jsonl").symlink_to("/dev/zero")
    _refused(cli("report", folder, timeout=60), folder / "runs.jsonl", "device")


def test_a_device_is_refused_without_reading_it(cli: Cli, tmp_path: Path) -> None:
    """/dev/zero claims size 0 and never ends: the old size check let it be read for gigabytes."""
    for args in (
        ["run", "--resume", "/dev/zero", "--generations", "1"],
        ["render", REPORT, "--solution", "/dev/zero", "-o", tmp_path / "b.svg"],
        ["validate", "/dev/zero"],
    ):
        _refused(cli(*args, timeout=60), "/dev/zero", "device")


def test_reads_are_bounded_by_counting_not_by_the_claimed_size(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = tmp_path / "grows.json"
    p.write_bytes(b"x" * 100)
    real_fstat = os.fstat

    def lying_fstat(fd: int) -> os.stat_result:  # a file that claims to be empty (as a device or /proc file does)
        st = list(real_fstat(fd))
        st[stat.ST_SIZE] = 0
        return os.stat_result(st)

    monkeypatch.setattr(os, "fstat", lying_fstat)
    with pytest.raises(DocumentError, match="larger than the limit of 10 bytes"):
        read_input(p, 10)
    assert read_input(p, 100) == b"x" * 100


def test_the_api_readers_refuse_a_fifo(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(DocumentError, match="FIFO"):
        Engine.load(fifo)
    with pytest.raises(DocumentError, match="FIFO"):
        treeik.solution.read_solution(fifo, treeik.load_scenario("report-example"))
    with pytest.raises(treeik.ScenarioError, match="FIFO"):
        treeik.Scenario.load(fifo)


def test_outputs_onto_a_device_or_fifo_are_refused(cli: Cli, tmp_path: Path) -> None:
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    null = tmp_path / "null.json"  # a link to /dev/null: the old rename replaced the node with a file
    null.symlink_to("/dev/null")
    for target in (fifo, null):
        for args in (
            ["solve", REPORT, "--max-generations", "1", "-o", target],
            ["render", REPORT, "-o", target],
            ["run", REPORT, "--generations", "1", "--checkpoint", target],
            ["generate", "--depth", "2", "--seed", "1", "-o", target],
            ["track", "report-example", "circle", "--frames", "1", "-o", target],
        ):
            r = cli(*args, timeout=60)
            _refused(r, target, "refusing to replace it")
        assert target.is_symlink() or stat.S_ISFIFO(target.stat().st_mode)
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    stats_fifo = tmp_path / "s.csv"
    os.mkfifo(stats_fifo)
    _refused(cli("run", REPORT, "--generations", "1", "--stats", stats_fifo, timeout=60), stats_fifo, "FIFO")


def test_an_output_naming_the_input_scenario_is_refused(cli: Cli, tmp_path: Path) -> None:
    sc = tmp_path / "sc.txt"
    sc.write_text(BASE)
    link = tmp_path / "same.txt"
    os.link(sc, link)  # another name for the same file
    for out in (sc, link):
        for args in (
            ["run", sc, "--generations", "1", "--checkpoint", out],
            ["solve", sc, "--max-generations", "1", "-o", out],
            ["render", sc, "-o", out],
        ):
            _refused(cli(*args), out, "is the input file")
    assert sc.read_text() == BASE
    sol = tmp_path / "s.json"
    assert cli("solve", sc, "-o", sol).returncode == 0
    _refused(cli("render", sc, "--solution", sol, "-o", sol), sol, "is the input file")


def test_outputs_respect_the_umask_and_keep_an_existing_mode(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        write_atomic(tmp_path / "new.txt", "x")
        assert stat.S_IMODE((tmp_path / "new.txt").stat().st_mode) == 0o640
        os.umask(0o022)
        write_atomic(tmp_path / "new2.txt", "x")
        assert stat.S_IMODE((tmp_path / "new2.txt").stat().st_mode) == 0o644
        (tmp_path / "new2.txt").chmod(0o604)
        write_atomic(tmp_path / "new2.txt", "y")
        assert stat.S_IMODE((tmp_path / "new2.txt").stat().st_mode) == 0o604
        assert (tmp_path / "new2.txt").read_text() == "y"
    finally:
        os.umask(old)


def test_the_cli_outputs_get_the_umask_mode(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-c", "import os, sys; os.umask(0o022); from treeik.cli import main; sys.exit(main(sys.argv[1:]))",
         "solve", str(REPORT), "-o", "s.json", "--stats", "s.csv"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    for name in ("s.json", "s.csv"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name


def test_every_output_location_is_checked_before_the_work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A missing folder, a folder that is a file: refused at once, before the first generation."""
    from treeik import cli

    def no_work(self: Any, n: int = 1) -> Any:
        raise AssertionError("the run started before its outputs were checked")

    monkeypatch.setattr(Engine, "step", no_work)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("")
    for where in ("/nonexistent/dir", "afile"):
        for args in (
            ["run", str(REPORT), "--generations", "5", "--checkpoint", f"{where}/ck.json"],
            ["run", str(REPORT), "--generations", "5", "--stats", f"{where}/s.csv"],
            ["solve", str(REPORT), "-o", f"{where}/s.json"],
            ["solve", str(REPORT), "--stats", f"{where}/s.jsonl"],
        ):
            assert cli.main(args) == 2, args


def test_check_output_probes_the_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A folder where no file can be created (read-only, full, a permission the process lacks) is refused
    up front: the check creates and removes a temporary file there."""
    import tempfile

    def denied(*args: Any, **kwargs: Any) -> Any:
        raise PermissionError(13, "Permission denied")

    check_output(tmp_path / "x.json")
    assert list(tmp_path.iterdir()) == []  # the probe leaves nothing behind
    monkeypatch.setattr(tempfile, "mkstemp", denied)
    with pytest.raises(OutputError, match="x.json: cannot write: Permission denied"):
        check_output(tmp_path / "x.json")


def test_two_outputs_naming_one_file_are_refused(cli: Cli, tmp_path: Path) -> None:
    r = cli("run", REPORT, "--generations", "1", "--checkpoint", "a.csv", "--stats", "a.csv")
    _refused(r, "a.csv", "two outputs")


# ----------------------------------------------------------------------------- 2. numbers at the edge


def _scenario_with(tmp_path: Path, line: int, replacement: str, name: str = "edge.txt") -> Path:
    lines = BASE.splitlines()
    lines[line - 1] = replacement
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.mark.parametrize(
    ("line", "replacement", "field"),
    [(1, "1e308", "board width"), (3, "1e308 5", "start x"), (7, "1e308 5", "target x"), (8, "L 1e308 0 360", "edge length"),
     (14, "1 2 2 -1e308", "obstacle y2"), (5, "5 1.0000001e9", "target y")],
)  # fmt: skip
def test_huge_numbers_are_refused_at_their_line(cli: Cli, tmp_path: Path, line: int, replacement: str, field: str) -> None:
    p = _scenario_with(tmp_path, line, replacement)
    for args in (["validate", p], ["run", p, "--generations", "1"], ["solve", p, "-o", tmp_path / "s.json"]):
        r = cli(*args)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert r.stderr.startswith(f"treeik: {p}:{line}: {field}: "), r.stderr
        assert "outside the accepted range [-1e9, 1e9]" in r.stderr
    assert not (tmp_path / "s.json").exists()


def test_numbers_at_the_bound_give_finite_json(cli: Cli, tmp_path: Path) -> None:
    p = tmp_path / "wide.txt"
    p.write_text("1e9\n1e9\n0 0\n1e9 1e9\n-5e8 1e9\nL 1e9 -1e9 1e9\nR 1e9 0 360\n-1e9 1 1e9 1\n")
    r = cli("solve", p, "--objective", "squared", "--max-generations", "3", "-o", "s.json", "--stats", "s.jsonl")
    assert r.returncode in (0, 1), r.stderr
    assert r.stderr.count("Traceback") == 0
    assert "inf" not in r.stdout

    def refuse(token: str) -> None:
        raise AssertionError(f"{token} in the JSON")

    doc = json.loads((tmp_path / "s.json").read_text(), parse_constant=refuse)
    assert doc["score"] is not None
    for line in (tmp_path / "s.jsonl").read_text().splitlines():
        json.loads(line, parse_constant=refuse)


class _InfiniteScenario:
    """A scenario whose evaluation overflows (as a huge board once did): the solution JSON must hold null."""

    def __init__(self) -> None:
        self._sc = treeik.load_scenario("report-example")
        self.name, self.paths, self.targets = self._sc.name, self._sc.paths, self._sc.targets

    def evaluate(self, angles: Any, **kw: Any) -> Any:
        ev = self._sc.evaluate(angles, **kw)

        class Ev:
            score = float("inf")
            violations = ev.violations
            feasible = ev.feasible
            max_distance = float("nan")
            segments = ev.segments
            leaves = ev.leaves
            leaf_distances = [float("inf")] * len(ev.leaves)

        return Ev()


def test_the_solution_json_never_holds_a_non_finite_number() -> None:
    from treeik.solution import solution_document

    doc = solution_document(_InfiniteScenario(), [0.0] * 6)  # type: ignore[arg-type]
    text = json.dumps(doc, allow_nan=False)  # raises on NaN or an infinity
    assert json.loads(text)["score"] is None and json.loads(text)["max_distance"] is None


@pytest.mark.parametrize("digits", [401, 5001])
def test_a_solution_angle_with_hundreds_of_digits_is_refused_with_its_field(cli: Cli, tmp_path: Path, digits: int) -> None:
    doc = {"edges": [{"path": p, "angle": 0} for p in treeik.load_scenario("report-example").paths]}
    text = json.dumps(doc).replace('"angle": 0}', '"angle": ' + "7" * digits + "}", 1)
    sol = tmp_path / "huge.json"
    sol.write_text(text)
    r = cli("render", REPORT, "--solution", sol, "-o", "b.svg")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.strip() == f"treeik: {sol}: edges[0].angle must be a finite number"
    with pytest.raises(DocumentError, match=r"edges\[0\]\.angle"):  # the same document from Python, as ints
        treeik.solution.parse_solution({"edges": [{"path": "L", "angle": 10**400}]}, treeik.load_scenario("report-example"))


def test_error_messages_cut_long_tokens(cli: Cli, tmp_path: Path) -> None:
    huge = "9" * 1_000_000
    for line, replacement in ((9, f"LL {huge}x 0 360"), (9, f"L{'X' * 100_000} 2 0 360"), (3, f"3 {huge}")):
        r = cli("validate", _scenario_with(tmp_path, line, replacement))
        assert r.returncode == 2
        assert len(r.stderr) < 400 and "…" in r.stderr, r.stderr[:400]
    sol = tmp_path / "s.json"
    sol.write_text(json.dumps({"edges": [{"path": "L" * 100_000, "angle": 0}]}))
    r = cli("render", REPORT, "--solution", sol, "-o", "b.svg")
    assert r.returncode == 2 and len(r.stderr) < 400 and "…" in r.stderr, r.stderr[:400]


def test_terminal_control_characters_in_names_are_shown_as_escapes(cli: Cli, tmp_path: Path) -> None:
    ck = tmp_path / "ck.json"
    e = Engine(treeik.load_scenario("report-example"), preset="report", seed=1, population=8, tournament=2)
    e.save(ck)
    doc = json.loads(ck.read_text())
    doc["scenario_name"] = "evil\x1b]0;pwned\x07\x1b[2J\x9b31m\rname"
    ck.write_text(json.dumps(doc))
    r = cli("run", "--resume", ck, "--generations", "1")
    assert r.returncode == 0, r.stderr
    out = r.stdout + r.stderr
    assert not any(c in out for c in "\x1b\x07\x9b\r"), repr(out)
    assert out.startswith(r"evil\x1b]0;pwned\x07\x1b[2J\x9b31m\x0dname: preset report")
    named = tmp_path / "a\x1b[31mred.txt"
    named.write_text(BASE)
    r = cli("validate", named, tmp_path / "missing\x1b[0m.txt")
    assert "\x1b" not in r.stdout + r.stderr and r"a\x1b[31mred.txt: ok" in r.stdout, repr(r.stdout + r.stderr)


def test_the_workbench_names_the_field_of_a_huge_number_and_refuses_huge_coordinates() -> None:
    from fastapi.testclient import TestClient
    from treeik.gui.server import create_app

    base = "http://127.0.0.1:8000"
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=base) as client:
        huge = BASE.replace("7 5\n", "1e308 5\n")
        r = client.post("/api/scenarios/parse?name=huge.txt", content=huge.encode(), headers={"origin": base})
        assert r.status_code == 422, r.text
        assert r.json()["error"]["line"] == 7 and "outside the accepted range" in r.json()["error"]["message"]
        with client.websocket_connect("ws://127.0.0.1:8000/ws", headers={"origin": base}) as ws:
            assert ws.receive_json()["type"] == "hello"
            for digits in (401, 5000):
                text = '{"type": "load", "scenario": {"source": "bundled", "name": "report-example"}, "seed": %s}'
                ws.send_text(text % ("9" * digits))
                msg = ws.receive_json()
                while msg["type"] != "error":
                    msg = ws.receive_json()
                assert msg.get("field") == "seed" and "internal error" not in msg["message"], msg
                assert len(msg["message"]) < 200, msg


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

"""Issue 12's classes of hostile input, each tested as a class: files that are not regular files
and reads without a bound, outputs that must not be written, and numbers at the edge (damaged
results folders, resumed runs and the newcomer's path: test_hardening_runs.py)."""

from __future__ import annotations

import json
import os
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

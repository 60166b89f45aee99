"""The ``treeik validate`` and ``treeik render`` commands, run as real processes:
summaries, located refusals with exit status 2 and no traceback, SVG output."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import treeik
from conftest import BASE, REFUSALS, REPORT_SOLUTION
from treeik.render import OBSTACLE, START, TARGET
from treeik.solution import solution_document

REPORT = treeik.bundled_path("report-example")


def assert_refused(result, path: Path | str, line: int | None, fragment: str) -> None:
    output = result.stdout + result.stderr
    assert result.returncode == 2, output
    assert "Traceback" not in output and "panicked" not in output, output
    first = result.stderr.splitlines()[0]
    if line is not None:
        assert first.startswith(f"treeik: {path}:{line}: "), first  # one form: treeik: FILE:LINE: message
    assert fragment in result.stderr, result.stderr


@pytest.mark.parametrize(("case", "content", "line", "fragment"), REFUSALS, ids=[r[0] for r in REFUSALS])
def test_validate_refusals(cli, write, case: str, content: str | bytes, line: int, fragment: str) -> None:
    path = write("BAD.txt", content)
    result = cli("validate", path)
    assert_refused(result, path, line, fragment)
    assert result.stdout == ""


def test_validate_relative_path_is_reported_as_given(cli, write) -> None:
    write("bad.txt", REFUSALS[0][1])
    result = cli("validate", "bad.txt")
    assert_refused(result, "bad.txt", 3, "is not a number")


def test_validate_two_million_leaves(cli, write) -> None:
    lines = ["3000", "3000", "1500 1500"] + [f"{i % 3000} {i // 3000}" for i in range(2_000_000)]
    path = write("huge.txt", "\n".join(lines) + "\nL 1 0 360\nR 1 0 360\n")
    assert_refused(cli("validate", path), path, 65_540, "too many targets")


def test_validate_file_over_64_mib(cli, tmp_path: Path) -> None:
    path = tmp_path / "sparse.txt"
    with open(path, "wb") as f:
        f.truncate(100 * 1024 * 1024 * 1024)  # sparse 100 GiB
    assert_refused(cli("validate", path), path, 1, "larger than the limit")


def test_validate_missing_file_and_directory(cli, tmp_path: Path) -> None:
    assert_refused(cli("validate", tmp_path / "nope.txt"), tmp_path / "nope.txt", None, "nope.txt")
    assert_refused(cli("validate", tmp_path), tmp_path, None, "directory")


def test_validate_summary(cli) -> None:
    result = cli("validate", REPORT)
    assert result.returncode == 0, result.stderr
    assert result.stdout == (
        f"{REPORT}: ok: 6 edges, 4 leaves, depth 2, 11 obstacles, 6 free and 0 limited joints, board 8 x 6\n"
    )
    assert result.stderr == ""


def test_validate_counts_limited_joints(cli, write) -> None:
    path = write("chain.txt", "10\n10\n5 5\n7 3\nL 2 -90 90\nLL 1 0 90\nLLL 1 0 360\n")
    result = cli("validate", path)
    assert result.returncode == 0
    assert (
        "3 edges, 1 leaves, depth 3, 0 obstacles, 1 free and 2 limited joints, board 10 x 10" in result.stdout
    )


def test_validate_warns_about_unreachable_targets(cli) -> None:
    path = treeik.bundled_path("unreachable")
    result = cli("validate", path)
    assert result.returncode == 0
    warnings = [ln for ln in result.stderr.splitlines() if "warning" in ln]
    assert len(warnings) == 1
    assert "leaf LL" in warnings[0] and "no pose touches it" in warnings[0]


def test_validate_several_files(cli, write) -> None:
    bad = write("bad.txt", "")
    result = cli("validate", REPORT, bad, treeik.bundled_path("deep-tree"))
    assert result.returncode == 2
    assert result.stdout.count(": ok: ") == 2
    assert f"{bad}:1: empty file" in result.stderr
    assert "Traceback" not in result.stderr


def test_validate_every_bundled_scenario(cli) -> None:
    paths = [treeik.bundled_path(n) for n in treeik.bundled_scenarios()]
    result = cli("validate", *paths)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count(": ok: ") == len(paths)


def test_usage_errors_exit_2(cli) -> None:
    for args in ((), ("validate",), ("render", str(REPORT)), ("frobnicate",)):
        result = cli(*args)
        assert result.returncode == 2, args
        assert "Traceback" not in result.stderr
        assert "usage:" in result.stderr


# --- render ---------------------------------------------------------------------------------


def test_render_board(cli, tmp_path: Path) -> None:
    out = tmp_path / "board.svg"
    result = cli("render", REPORT, "-o", out)
    assert result.returncode == 0, result.stderr
    svg = out.read_text()
    assert svg.startswith("<svg") and svg.rstrip().endswith("</svg>")
    assert f'stroke="{OBSTACLE}"' in svg
    assert svg.count("<circle") == 5  # four targets and the start
    assert svg.count(f'fill="{TARGET}"') == 4
    assert svg.count(f'fill="{START}"') == 1
    assert 'class="limb"' not in svg
    assert (OBSTACLE, START, TARGET) == ("#d62728", "#2ca02c", "#ff7f0e")  # red, green, orange


def test_render_with_solution(cli, tmp_path: Path) -> None:
    out = tmp_path / "solved.svg"
    solution = REPORT.with_suffix(".solution.json")
    result = cli("render", REPORT, "--solution", solution, "-o", out)
    assert result.returncode == 0, result.stderr
    svg = out.read_text()
    limb = re.search(r'<g [^>]*class="limb">(.*?)</g>', svg, re.S)
    assert limb is not None
    assert limb.group(1).count("<line") == 6
    # The scale maps 8 x 6 onto 600 px wide with a 10 px margin: 75 px per unit.
    # Edge L runs from (3, 5) to (3, 1): x = 10 + 3 * 75.
    assert '<line x1="235.00" y1="385.00" x2="235.00" y2="85.00"/>' in limb.group(1)


def test_render_writes_a_solution_document_made_in_python(cli, tmp_path: Path) -> None:
    sc = treeik.Scenario.load(REPORT)
    doc = solution_document(sc, [REPORT_SOLUTION[p] for p in sc.paths])
    solution = tmp_path / "mine.json"
    solution.write_text(json.dumps(doc))
    result = cli("render", REPORT, "--solution", solution, "-o", tmp_path / "x.svg")
    assert result.returncode == 0, result.stderr
    assert 'class="limb"' in (tmp_path / "x.svg").read_text()


BAD_SOLUTIONS = {
    "invalid JSON": ("{not json", "invalid JSON"),
    "not an object": ("[1, 2]", "must be a JSON object"),
    "no edges": ('{"score": 0}', "field 'edges' must be a list"),
    "angle not a number": (
        '{"edges": [{"path": "L", "angle": "x"}]}',
        "edges[0].angle must be a finite number",
    ),
    "unknown edge": (
        json.dumps({"edges": [{"path": p, "angle": 0.0} for p in [*REPORT_SOLUTION, "LLL"]]}),
        "'LLL' is not an edge",
    ),
    "missing edge": (
        json.dumps({"edges": [{"path": p, "angle": 0.0} for p in REPORT_SOLUTION if p != "RR"]}),
        "no angle for edge 'RR'",
    ),
    "not UTF-8": (b"\xff\xfe{", "not UTF-8"),
}


@pytest.mark.parametrize("case", list(BAD_SOLUTIONS))
def test_render_bad_solution(cli, write, tmp_path: Path, case: str) -> None:
    content, fragment = BAD_SOLUTIONS[case]
    solution = write("bad.json", content)
    out = tmp_path / "out.svg"
    result = cli("render", REPORT, "--solution", solution, "-o", out)
    assert_refused(result, solution, None, fragment)
    assert str(solution) in result.stderr
    assert not out.exists()


def test_render_solution_outside_joint_limits(cli, write, tmp_path: Path) -> None:
    sc_path = write("limited.txt", "10\n10\n5 5\n5 8\nL 3 -10 10\n")
    solution = write("sol.json", json.dumps({"edges": [{"path": "L", "angle": 90.0}]}))
    result = cli("render", sc_path, "--solution", solution, "-o", tmp_path / "o.svg")
    assert_refused(result, solution, None, "outside the joint's limits")


def test_render_missing_solution_file(cli, tmp_path: Path) -> None:
    result = cli("render", REPORT, "--solution", tmp_path / "none.json", "-o", tmp_path / "o.svg")
    assert_refused(result, tmp_path / "none.json", None, "none.json")


def test_render_bad_scenario(cli, write, tmp_path: Path) -> None:
    bad = write("bad.txt", BASE.replace("LL 2 0 360", "LL 2 0"))
    result = cli("render", bad, "-o", tmp_path / "o.svg")
    assert result.returncode == 2
    assert f"{bad}:9: " in result.stderr
    assert "Traceback" not in result.stderr


def test_render_to_an_unwritable_place(cli, tmp_path: Path) -> None:
    result = cli("render", REPORT, "-o", tmp_path / "no" / "such" / "dir.svg")
    assert_refused(result, tmp_path, None, "dir.svg")

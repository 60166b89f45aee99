"""Round three, frames (issue 25, failure 11): ``render --animation`` re-checks every row against
the scenario (the limb's colour is the recomputed verdict, never the row's ``feasible``), refuses
deep nesting and non-finite or out-of-range numbers at their line, and reads in constant memory."""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import treeik
from treeik import render

SVG = "{http://www.w3.org/2000/svg}"
#: The report's exact pose (feasible) and a pose whose edge L runs into the board's top wall.
GOOD = [180, 90, 270, 90, 90, 0]
INFEASIBLE = [180, 0, 270, 90, 90, 0]


def _limb_colours(svg: Path) -> list[str]:
    limb = ET.parse(svg).getroot().find(f"{SVG}path[@class='limb']")
    assert limb is not None
    anim = [a for a in limb.findall(f"{SVG}animate") if a.get("attributeName") == "stroke"]
    return anim[0].get("values", "").split(";") if anim else [limb.get("stroke", "")]


def test_the_poses_really_are_what_the_tests_say() -> None:
    sc = treeik.load_scenario("report-example")
    assert sc.evaluate(GOOD).feasible and not sc.evaluate(INFEASIBLE).feasible


def test_the_colour_is_the_recomputed_verdict_not_the_rows_flag(cli, tmp_path: Path) -> None:
    rows = [
        {"time": 0.0, "angles": INFEASIBLE, "feasible": True},  # lies: drawn blue
        {"time": 0.5, "angles": GOOD, "feasible": False},  # lies the other way: drawn green
        {"time": 1.0, "angles": GOOD},  # no flag at all
    ]
    (tmp_path / "f.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    r = cli("render", "report-example", "--animation", "f.jsonl", "-o", "a.svg")
    assert r.returncode == 0, r.stderr
    assert _limb_colours(tmp_path / "a.svg") == [render.INFEASIBLE, render.FEASIBLE, render.FEASIBLE]


def test_a_frames_obstacles_and_start_decide_its_verdict(tmp_path: Path) -> None:
    sc = treeik.load_scenario("report-example")
    obstacles = [[[a, b], [c, d]] for a, b, c, d in sc.obstacles]
    across = [row[:] for row in obstacles]
    across[0] = [[2.5, 3.0], [3.5, 3.0]]  # obstacle 1 moved across edge L
    rows = [
        {"time": 0.0, "angles": GOOD, "obstacles": obstacles, "start": [3, 5]},
        {"time": 0.5, "angles": GOOD, "obstacles": across, "start": [3, 5], "feasible": True},
        {"time": 1.0, "angles": GOOD, "start": [4, 5], "feasible": True},  # moved: L runs along a square's side
    ]
    edges = [(e.path, e.length, e.min, e.max) for e in sc.edges]
    moved = treeik.Scenario.from_parts(8, 6, (4, 5), sc.targets, edges, sc.obstacles)
    assert not moved.evaluate(GOOD).feasible  # the frames' claims checked independently
    (tmp_path / "a.svg").write_text(render.animation(sc, rows))
    assert _limb_colours(tmp_path / "a.svg") == [render.FEASIBLE, render.INFEASIBLE, render.INFEASIBLE]


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("[" * 100_000 + "]" * 100_000, "f.jsonl:2: arrays and objects nested more than 16 deep"),
        ('{"angles": ' + "[" * 40 + "]" * 40 + "}", "f.jsonl:2: arrays and objects nested more than 16 deep"),
        ('{"angles": [1e308, 90, 270, 90, 90, 0]}', "f.jsonl:2: angles: edge L: 1e+308 is outside [-1e+06, 1e+06] degrees"),
        ('{"angles": [180, 90, 270, 90, 90, 1e400]}', "f.jsonl:2: angles: edge RR: inf is not a finite number"),
        (
            '{"angles": [180, 90, 270, 90, 90, 0], "targets": [[1e308, 1], [5, 1], [6, 1], [7, 5]]}',
            "f.jsonl:2: targets: needs a list of 4 [x, y] pairs, each within ±1e+09",
        ),
        ('{"angles": [180, 90, 270, 90, 90, 0], "start": [3, 1e308]}', "f.jsonl:2: start: needs an [x, y] pair within ±1e+09"),
        ('{"angles": [180, 90, 270, 90, 90, 0], "start": [30, 5]}', "f.jsonl:2: start: (30, 5) lies outside the board"),
        ('{"angles": [180, 90, 270, 90, 90, 0], "time": 1e308}', "f.jsonl:2: time: needs a finite number in [0, 1e+15]"),
        ('{"angles": [180, 90, 270, 90, 90, 0], "time": -1}', "f.jsonl:2: time: needs a finite number in [0, 1e+15]"),
    ],
)
def test_hostile_rows_are_refused_at_their_line(cli, tmp_path: Path, row: str, message: str) -> None:
    (tmp_path / "f.jsonl").write_text(json.dumps({"time": 0, "angles": GOOD}) + "\n" + row + "\n")
    r = cli("render", "report-example", "--animation", "f.jsonl", "-o", "a.svg")
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith(f"treeik: {message}"), r.stderr[:300]
    assert "Traceback" not in r.stderr and len(r.stderr) < 400
    assert not (tmp_path / "a.svg").exists()


def test_obstacles_beyond_the_coordinate_limit_are_refused(cli, tmp_path: Path) -> None:
    sc = treeik.load_scenario("report-example")
    obstacles = [[[a, b], [c, d]] for a, b, c, d in sc.obstacles]
    obstacles[2] = [[1e308, 0], [0, 0]]
    (tmp_path / "f.jsonl").write_text(json.dumps({"angles": GOOD, "obstacles": obstacles}) + "\n")
    r = cli("render", "report-example", "--animation", "f.jsonl", "-o", "a.svg")
    assert r.returncode == 2 and r.stderr.startswith("treeik: f.jsonl:1: obstacles: needs a list of 11"), r.stderr
    assert not (tmp_path / "a.svg").exists()


def test_a_row_longer_than_its_scenario_needs_is_refused_before_it_is_parsed(tmp_path: Path) -> None:
    from treeik.frames import iter_frames

    sc = treeik.load_scenario("report-example")
    (tmp_path / "f.jsonl").write_text('{"angles": [180, 90, 270, 90, 90, 0], "pad": "' + "x" * 2_000_000 + '"}\n')
    with pytest.raises(treeik.DocumentError, match=r"f.jsonl:1: row longer than the limit of \d+ bytes"):
        list(iter_frames(tmp_path / "f.jsonl", sc))


def test_streaming_gives_the_same_svg_as_the_frames_in_a_list(cli, tmp_path: Path) -> None:
    r = cli("track", "report-example", "circle", "--seed", "1", "--frames", "40", "-o", "c.jsonl")
    assert r.returncode == 0, r.stderr
    r = cli("render", "report-example", "--animation", "c.jsonl", "-o", "a.svg")
    assert r.returncode == 0, r.stderr
    sc = treeik.load_scenario("report-example")
    rows = [json.loads(line) for line in (tmp_path / "c.jsonl").read_text().splitlines()]
    assert (tmp_path / "a.svg").read_text() == render.animation(sc, rows)
    assert "nan" not in (tmp_path / "a.svg").read_text() and "inf" not in (tmp_path / "a.svg").read_text()


def test_render_frames_stays_bounded_on_a_100_mb_file(tmp_path: Path) -> None:
    """100 MB of rows (each padded with a field the reader passes over): the peak resident memory of
    the rendering process stays under 200 MB. Reading the whole file, splitting it into lines and
    keeping every row, as before, takes more than 300 MB."""
    pad = "x" * 2000
    row = '{"time": %d, "angles": [180, 90, 270, 90, 90, %d], "note": "' + pad + '"}\n'
    frames = tmp_path / "big.jsonl"
    with frames.open("w") as f:
        f.writelines(row % (k, k % 360) for k in range(50_000))
    assert frames.stat().st_size > 100_000_000
    probe = (
        "import resource, subprocess, sys\n"
        "r = subprocess.run([sys.executable, '-m', 'treeik.cli', 'render', 'report-example', '--animation', sys.argv[1],"
        " '-o', sys.argv[2]], capture_output=True, text=True)\n"
        "print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n"
        "sys.stderr.write(r.stderr)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe, str(frames), str(tmp_path / "big.svg")], capture_output=True, text=True, timeout=280
    )
    status, peak_kb = map(int, out.stdout.split())
    assert status == 0, out.stderr
    assert peak_kb < 200 * 1024, f"peak RSS {peak_kb / 1024:.0f} MB"
    assert (tmp_path / "big.svg").read_text().endswith("</svg>\n")

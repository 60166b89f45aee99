"""Motions from Python: the bundled ones by name, positions over time, refusals
with their line, and the animated SVG of tracked frames."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import treeik

SVG = "{http://www.w3.org/2000/svg}"


def test_bundled_motions_by_name_and_path() -> None:
    assert treeik.bundled_motions() == ["behind-obstacle", "circle", "figure-eight"]
    for name in treeik.bundled_motions():
        m = treeik.Motion.load(name)
        assert m.name == str(treeik.bundled_motion_path(name))
        assert treeik.load_motion(treeik.bundled_motion_path(name)).parts == m.parts
        assert m.scenario in treeik.bundled_scenarios()  # each names the scenario it goes with
        sc = treeik.load_scenario(m.scenario)
        m.check(sc)
        assert np.allclose(m.scenario_at(sc, 0.0).targets, sc.targets, atol=1e-9)
    # The repository root has a `motions` link like `scenarios`.
    root = Path(__file__).resolve().parents[1]
    assert (root / "motions").resolve() == (root / "python" / "treeik" / "motions").resolve()
    assert sorted(p.stem for p in (root / "motions").glob("*.txt")) == treeik.bundled_motions()


def test_unknown_motion_name_lists_the_bundled_ones() -> None:
    with pytest.raises(treeik.ScenarioError, match="no bundled motion named 'spiral'; choose one of: behind-obstacle, circle"):
        treeik.Motion.load("spiral")


def test_scenario_at_moves_only_what_the_motion_names() -> None:
    sc = treeik.load_scenario("report-example")
    m = treeik.Motion.load("circle")
    assert m.duration == 4 and m.looping and m.parts == ["target 4"]
    s = m.scenario_at(sc, 1.0)
    assert s.targets[3] == pytest.approx((6.0, 4.0))
    assert s.targets[:3] == sc.targets[:3]
    assert (s.start, s.obstacles, s.paths) == (sc.start, sc.obstacles, sc.paths)
    assert m.scenario_at(sc, 5.0).targets == m.scenario_at(sc, 1.0).targets  # it loops
    assert m.local_time(9.5) == pytest.approx(1.5)
    with pytest.raises(treeik.TreeikError, match="finite"):
        m.scenario_at(sc, float("nan"))


def test_malformed_motion_is_refused_with_file_and_line(tmp_path: Path) -> None:
    p = tmp_path / "bad.txt"
    p.write_text("# a motion\nduration 2\ntarget 1 circle 1 1 x 2\n")
    with pytest.raises(treeik.ScenarioError) as e:
        treeik.Motion.load(p)
    assert str(e.value) == f'{p}:3: circle radius: "x" is not a number'
    assert (e.value.file, e.value.line) == (str(p), 3)  # type: ignore[attr-defined]
    with pytest.raises(treeik.ScenarioError, match="must be str or bytes"):
        treeik.Motion.parse(3)  # type: ignore[arg-type]


def test_motion_that_does_not_fit_is_refused_at_its_line() -> None:
    m = treeik.Motion.parse("duration 1\n\ntarget 7 circle 1 1 1 1\n", "m.txt")
    sc = treeik.load_scenario("report-example")
    with pytest.raises(treeik.ScenarioError, match=r"^m\.txt:3: target 7: the scenario has 4 targets$"):
        m.check(sc)
    with pytest.raises(treeik.ScenarioError, match="m.txt:3"):
        m.scenario_at(sc, 0.0)


def _frames_by_solving(sc: treeik.Scenario, m: treeik.Motion, n: int, fps: float) -> list[dict[str, object]]:
    rows = []
    for k in range(n):
        s = m.scenario_at(sc, k / fps)
        engine = treeik.Engine(s, seed=k)
        while engine.generation < 50 and not engine.solved(1e-6):
            engine.step()
        best = engine.best_feasible
        assert best is not None
        rows.append(
            {
                "frame": k,
                "time": k / fps,
                "angles": best.angles.tolist(),
                "feasible": True,
                "targets": [list(t) for t in s.targets],
                "start": list(s.start),
            }
        )
    return rows


def test_render_frames_writes_an_smil_animation(cli, tmp_path: Path) -> None:
    sc = treeik.load_scenario("report-example")
    m = treeik.Motion.load("circle")
    rows = _frames_by_solving(sc, m, 8, 2.0)
    frames = tmp_path / "f.jsonl"
    frames.write_text("".join(json.dumps(r) + "\n" for r in rows))
    r = cli("render", "report-example", "--frames", frames, "-o", tmp_path / "anim.svg")
    assert r.returncode == 0, r.stderr
    root = ET.parse(tmp_path / "anim.svg").getroot()
    limb = root.find(f"{SVG}path[@class='limb']")
    assert limb is not None
    (d,) = [a for a in limb.findall(f"{SVG}animate") if a.get("attributeName") == "d"]
    assert d.get("calcMode") == "discrete" and d.get("repeatCount") == "indefinite"
    assert d.get("dur") == "4s"  # 8 frames at 2 per second
    values = d.get("values", "").split(";")
    assert len(values) == 8
    # Target 4 (the circling one) is animated; its drawn position in frame k is the motion's.
    circles = root.findall(f"{SVG}circle[@class='target']")
    cx = [a for a in circles[3] if a.get("attributeName") == "cx"][0].get("values", "").split(";")
    assert len(cx) == 8
    assert not any(a.get("attributeName") == "cx" for a in circles[0])  # a still target is not animated
    # Each frame's RR edge ends on that frame's target (scale 75 = 600 / 8, padding 10).
    for k, path in enumerate(values):
        x, y = path.split("L")[-1].split()
        tx, ty = rows[k]["targets"][3]  # type: ignore[index]
        assert float(x) == pytest.approx(10 + 75 * tx, abs=0.01)
        assert float(y) == pytest.approx(10 + 75 * ty, abs=0.01)
        assert float(cx[k]) == pytest.approx(10 + 75 * tx, abs=0.01)


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("not json", "f.jsonl:2: not a JSON object"),
        ('{"angles": [1, 2]}', "f.jsonl:2: angles: needs a list of 6 numbers (one per edge)"),
        ('{"angles": [1, 2, 3, 4, 5, "x"]}', "f.jsonl:2: angles: edge RR: 'x' is not a finite number"),
        ('{"angles": [1, 2, 3, 4, 5, 6], "targets": [[1, 1]]}', "f.jsonl:2: targets: needs a list of 4 [x, y] pairs"),
        ('{"angles": [1, 2, 3, 4, 5, 6], "start": [1]}', "f.jsonl:2: start: needs an [x, y] pair"),
    ],
)
def test_render_refuses_malformed_frames_with_their_line(cli, tmp_path: Path, row: str, message: str) -> None:
    (tmp_path / "f.jsonl").write_text('{"angles": [180, 90, 270, 90, 90, 0]}\n' + row + "\n")
    r = cli("render", "report-example", "--frames", "f.jsonl", "-o", "a.svg")
    assert r.returncode == 2
    assert message in r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "a.svg").exists()

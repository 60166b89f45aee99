"""Round three, files and checkpoints (issue 25, failures 1, 3, 4, 5, 12 and the checkpoint
bullets): a report never replaces its folder's data, a checkpoint never chooses where output
goes, a checkpoint's strategy must be its preset's, echoed tokens are cut, duplicate keys and
short populations are refused alike, and ``bench`` leaves files it cannot update untouched."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import treeik
from treeik import DocumentError, Engine

REPORT = "report-example"


def _row(run_id: str, n: int) -> dict[str, Any]:
    return {
        "run_id": run_id,
        "scenario": REPORT,
        "seed": n,
        "combination": {"preset": "report"},
        "stop": {"max_generations": 3, "time_limit": None, "target_distance": 1e-6},
        "solved": False,
        "seconds": 1.0,
        "evaluations": 100,
        "generations": 3,
        "final": {"best_score": 1.5},
        "best_feasible": {"score": 1.5},
    }


def _results(folder: Path) -> dict[Path, bytes]:
    (folder / "histories").mkdir(parents=True)
    (folder / "runs.jsonl").write_text("".join(json.dumps(_row(f"r{n}", n)) + "\n" for n in (1, 2)))
    (folder / "spec.toml").write_text('name = "x"\n')
    for n in (1, 2):
        (folder / "histories" / f"r{n}.csv").write_text("generation,best_feasible_score,seconds\n0,,0\n1,2.5,0\n")
    return {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("target", ["D/runs.jsonl", "D/spec.toml", "D/histories/r1.csv", "D/histories/new.md", "D/./runs.jsonl"])
def test_report_refuses_an_output_over_its_folders_data(cli, tmp_path: Path, target: str) -> None:
    before = _results(tmp_path / "D")
    r = cli("report", "D", "-o", target)
    assert r.returncode == 2, r.stderr
    assert "is the results folder's own data" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert {p: p.read_bytes() for p in (tmp_path / "D").rglob("*") if p.is_file()} == before
    r = cli("report", "D")  # the folder still reports its runs
    assert r.returncode == 0 and "no finished runs" not in r.stderr, r.stderr


def test_report_elsewhere_is_written(cli, tmp_path: Path) -> None:
    _results(tmp_path / "D")
    r = cli("report", "D", "-o", "D/summary.md")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "D" / "summary.md").read_text().startswith("# Sweep report")


def _run_with_stats(cli, tmp_path: Path) -> tuple[Path, dict[str, Any]]:
    r = cli("run", REPORT, "--preset", "report", "--population", "20", "--seed", "3", "--generations", "2",
            "--checkpoint", "ck.json", "--stats", "run.csv")  # fmt: skip
    assert r.returncode == 0, r.stderr
    return tmp_path / "ck.json", json.loads((tmp_path / "ck.json").read_text())


def _with_stats(doc: dict[str, Any], stats: str) -> str:
    files = dict(doc["treeik_run_files"], stats=stats)
    rest = {k: v for k, v in doc.items() if k != "treeik_run_files"}
    return json.dumps({"treeik_run_files": files, **rest})


@pytest.mark.parametrize("where", ["outside", "parent", "beside-not-stats", "jsonl-outside"])
def test_a_hostile_checkpoint_cannot_make_a_resume_write_outside_the_users_files(cli, tmp_path: Path, where: str) -> None:
    ck, doc = _run_with_stats(cli, tmp_path)
    other = tmp_path / "other"
    other.mkdir()
    victim = {
        "outside": other / "important.csv",
        "parent": tmp_path.parent / f"{tmp_path.name}-important.csv",
        "beside-not-stats": tmp_path / "important.csv",
        "jsonl-outside": other / "log.jsonl",
    }[where]
    victim.write_text("precious,data\n1,2\n")
    named = str(victim) if where != "parent" else str(tmp_path / ".." / victim.name)
    ck.write_text(_with_stats(doc, named))
    before = ck.read_bytes()
    r = cli("run", "--resume", ck, "--generations", "1")
    assert r.returncode == 2, r.stderr
    assert "names the statistics file" in r.stderr and "--no-stats" in r.stderr, r.stderr
    assert victim.read_text() == "precious,data\n1,2\n"
    assert ck.read_bytes() == before  # refused before anything was written
    victim.unlink()


def test_the_control_a_resume_goes_on_writing_the_statistics_beside_its_checkpoint(cli, tmp_path: Path) -> None:
    ck, doc = _run_with_stats(cli, tmp_path)
    r = cli("run", "--resume", ck, "--generations", "1")
    assert r.returncode == 0, r.stderr
    assert len((tmp_path / "run.csv").read_text().splitlines()) == 1 + 4
    # told where on its command line, a resume writes there, wherever that is
    (tmp_path / "sub").mkdir()
    r = cli("run", "--resume", ck, "--generations", "1", "--stats", "sub/s.jsonl")
    assert r.returncode == 0 and (tmp_path / "sub" / "s.jsonl").exists(), r.stderr


def test_a_checkpoint_whose_strategy_is_not_its_presets_is_refused(tmp_path: Path) -> None:
    sc = treeik.load_scenario(REPORT)
    fast = Engine(sc, preset="fast", seed=1)
    fast.step(2)
    fast.save(tmp_path / "fast.json")
    report = Engine(sc, preset="report", seed=1, population=60, tournament=2)
    report.step(2)
    report.save(tmp_path / "report.json")
    doc = json.loads((tmp_path / "report.json").read_text())
    doc["strategy"] = "fast"
    doc["state"] = json.loads((tmp_path / "fast.json").read_text())["state"]
    (tmp_path / "mixed.json").write_text(json.dumps(doc))
    with pytest.raises(DocumentError, match=r'its strategy "fast" is not the strategy of its preset "report" \("report"\)'):
        Engine.load(tmp_path / "mixed.json")
    assert Engine.load(tmp_path / "report.json").preset == "report"  # the control


def test_a_five_million_character_strategy_name_is_cut(cli, tmp_path: Path) -> None:
    Engine(treeik.load_scenario(REPORT), preset="report", seed=1, population=8, tournament=2).save(tmp_path / "ck.json")
    doc = json.loads((tmp_path / "ck.json").read_text())
    doc["strategy"] = "x" * 5_000_000
    (tmp_path / "ck.json").write_text(json.dumps(doc))
    r = cli("run", "--resume", "ck.json", "--generations", "1")
    assert r.returncode == 2 and len(r.stderr) < 400 and "x" * 40 + "…" in r.stderr, r.stderr[:500]
    for key, value in (("format", "f" * 5_000_000), ("y" * 5_000_000, 1), ("seed", "s" * 5_000_000)):
        doc = json.loads(json.dumps(doc))
        doc["strategy"] = "report"
        doc[key] = value
        (tmp_path / "ck.json").write_text(json.dumps(doc))
        r = cli("run", "--resume", "ck.json", "--generations", "1")
        assert r.returncode == 2 and len(r.stderr) < 1200 and "Traceback" not in r.stderr, r.stderr[:500]


@pytest.mark.parametrize(
    ("text_of", "where"),
    [
        (lambda t: t.replace('"seed":', '"seed":7,"seed":', 1), '"seed"'),
        (lambda t: t.replace('"population":', '"population":1,"population":', 1), '"population"'),
        (lambda t: t.replace('"config":{', '"config":{"walls":false,', 1), '"walls"'),
        (lambda t: t.replace('{"', '{"treeik_run_files":{"stats":null},"treeik_run_files":{},"', 1), "treeik_run_files"),
    ],
)
def test_duplicate_keys_in_a_checkpoint_are_refused(tmp_path: Path, text_of: Any, where: str) -> None:
    path = tmp_path / "ck.json"
    Engine(treeik.load_scenario(REPORT), preset="report", seed=1, population=8, tournament=2).save(path)
    good = path.read_text()
    assert Engine.load(path).seed == 1  # the control
    path.write_text(text_of(good))
    assert path.read_text() != good
    with pytest.raises(DocumentError, match=f"duplicate key.*{where}"):
        Engine.load(path)


def test_a_short_population_is_refused_by_every_strategy_alike(tmp_path: Path) -> None:
    sc = treeik.load_scenario("unreachable")
    for preset in ("fast", "report"):
        e = Engine(sc, preset=preset, seed=1, population=60, tournament=2)
        e.step(2)
        path = tmp_path / f"{preset}.json"
        e.save(path)
        doc = json.loads(path.read_text())
        assert len(doc["population"]) == 60
        doc["population"] = doc["population"][:1]
        (tmp_path / "short.json").write_text(json.dumps(doc))
        with pytest.raises(DocumentError, match="holds 1 individuals, the population size is 60"):
            Engine.load(tmp_path / "short.json")
    # The control: a population the run itself saved short (fast, before its construction) resumes.
    e = Engine(treeik.load_scenario(REPORT), preset="fast", seed=1)
    e.save(tmp_path / "early.json")
    doc = json.loads((tmp_path / "early.json").read_text())
    assert len(doc["population"]) < doc["config"]["population"] and doc["short_population"] is True
    resumed = Engine.load(tmp_path / "early.json")
    resumed.step(3)
    whole = Engine(treeik.load_scenario(REPORT), preset="fast", seed=1)
    whole.step(3)
    assert resumed.best.score == whole.best.score


def test_bench_refuses_a_markdown_file_it_cannot_update_before_writing_anything(tmp_path: Path) -> None:
    """``bench --scaling --out docs/performance.md`` on a file that is not UTF-8 wrote the plot
    (docs/scaling.png) and then crashed with a traceback; now nothing is written."""
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "performance.md").write_bytes(b"\xff\xfe not text")
    (tmp_path / "docs" / "scaling.png").write_bytes(b"old plot")
    r = subprocess.run(
        [sys.executable, "-m", "treeik.cli", "bench", "--scaling", "--quick", "--scaling-max-edges", "6",
         "--out", "docs/performance.md"],
        cwd=tmp_path, capture_output=True, text=True, timeout=250,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr[-2000:]
    assert r.stderr.startswith("treeik: docs/performance.md: cannot put the section into it: not UTF-8"), r.stderr[-2000:]
    assert (tmp_path / "docs" / "scaling.png").read_bytes() == b"old plot"
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["docs", "performance.md", "scaling.png"]

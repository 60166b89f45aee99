"""The fast preset at scale: generated depth-7 trees solved exactly in the first generation, and runs too large
for memory refused up front with a located message (never an abort)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from treeik import ConfigError, Engine, Scenario
from treeik.generate import generate


@pytest.mark.parametrize(
    ("seed", "obstacles", "limits"),
    [(1, 0, None), (4, 70, None), (7, 70, None), (9, 140, None), (2, 70, 60.0)],
)
def test_generated_depth_7_trees_are_solved_exactly(
    seed: int, obstacles: int, limits: float | None, tmp_path: Path, cli: Callable[..., subprocess.CompletedProcess[str]]
) -> None:
    text, _ = generate("depth", 7, obstacles=obstacles, seed=seed, limits=limits)
    path = tmp_path / "d7.txt"
    path.write_text(text)
    r = cli("solve", path, "--seed", "1", "--json", "--max-generations", "5")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert len(doc["edges"]) == 254
    assert doc["max_distance"] <= 1e-6 and doc["violations"] == 0
    assert doc["generations"] == 1  # constructed, not evolved


def test_a_run_too_large_for_memory_is_refused_up_front(
    tmp_path: Path, cli: Callable[..., subprocess.CompletedProcess[str]]
) -> None:
    text, _ = generate("depth", 10, seed=3)
    path = tmp_path / "d10.txt"
    path.write_text(text)
    r = cli("solve", path, "--population", "1000000", "--tournament", "4")
    assert r.returncode == 2
    err = r.stderr
    assert "Traceback" not in err and "panicked" not in err
    assert "population" in err and "1000000" in err and "2046 edges" in err and "at most" in err
    sc = Scenario.parse(text, name="d10.txt")
    with pytest.raises(ConfigError) as info:
        Engine(sc, population=1_000_000, tournament=4)
    assert info.value.field == "population"
    Engine(sc)  # the preset's own population fits


def test_scaling_benchmark_writes_its_section(tmp_path: Path, cli: Callable[..., subprocess.CompletedProcess[str]]) -> None:
    out = tmp_path / "perf.md"
    out.write_text("# Performance\n\n## Other\n\nkept\n")
    plot = tmp_path / "scaling.png"
    r = cli("bench", "--scaling", "--quick", "--scaling-max-edges", "14", "--out", out, "--scaling-plot", plot, timeout=300)
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert "## Other\n\nkept" in text and "## Scaling" in text
    assert "treeik bench --scaling --quick --scaling-max-edges 14" in text
    rows = [line for line in text.splitlines() if line.startswith("| full tree")]
    # depth 2 and 3, fast and the report's preset; fast exact on both
    assert len(rows) == 4
    assert [row.split(" | ")[5] for row in rows if " | fast | " in row] == ["1/1", "1/1"]
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return
    assert plot.read_bytes().startswith(b"\x89PNG")


def test_scaling_benchmark_writes_into_the_out_folder_from_outside_the_checkout(tmp_path: Path) -> None:
    out = tmp_path / "results"  # a new folder: made
    r = subprocess.run(
        [sys.executable, "-m", "treeik.cli", "bench", "--scaling", "--quick", "--scaling-max-edges", "6", "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "## Scaling" in (out / "performance.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"], "nothing written elsewhere"


def test_scaling_benchmark_inside_the_checkout_leaves_git_status_clean() -> None:
    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        pytest.skip("not a git checkout")
    status = ["git", "status", "--porcelain", "--untracked-files=all"]
    before = subprocess.run(status, cwd=root, capture_output=True, text=True, check=True).stdout
    r = subprocess.run(
        [sys.executable, "-m", "treeik.cli", "bench", "--scaling", "--quick", "--scaling-max-edges", "6"],
        capture_output=True,
        text=True,
        cwd=root,
        timeout=300,
    )
    made = [line.split()[1] for line in r.stderr.splitlines() if line.startswith("wrote ")]
    try:
        assert r.returncode == 0, r.stderr
        assert made and all(m.startswith("bench-scaling-") for m in made), made
        after = subprocess.run(status, cwd=root, capture_output=True, text=True, check=True).stdout
        assert after == before, "the dated folder is ignored and no tracked file is touched"
    finally:
        for folder in {Path(m).parts[0] for m in made if m.startswith("bench-scaling-")}:
            shutil.rmtree(root / folder, ignore_errors=True)

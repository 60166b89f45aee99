"""Fingerprints of the solvers' results, to show that a change of shape keeps behaviour.

    pip install -e .
    python benchmarks/fingerprint_fast.py --out before.json          # on the old code
    python benchmarks/fingerprint_fast.py --out after.json --compare before.json

Records, each from seed 1 on one thread (so every figure is reproducible on any machine):

- for every bundled scenario (`scenarios/` and the package's copies), `treeik solve --preset fast
  --seed 1 --json`: evaluations, score and whether it was solved (a scenario without an exact pose
  runs to `--max-generations`, given here so the run ends);
- the same for generated trees (`treeik generate`, solvable and with targets moved out of reach),
  which reach the relaxed constructions, the split constructions and the grid restarts;
- for every bundled motion (`motions/`), `treeik track SCENARIO MOTION --budget-evals 100 --seed 1
  --threads 1 -o -`: a SHA-256 of the frames written, each without its `milliseconds`;
- the report preset's fingerprint, `treeik solve --preset report --seed 1 --max-generations 300
  --json` (evaluations 278263, score 0.00015561737869657444).

With `--compare`, exits 1 and names every entry that differs from the earlier file.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: The command line of the installed package (next to this interpreter, else on PATH).
_BESIDE = Path(sys.executable).with_name("treeik")
TREEIK = str(_BESIDE) if _BESIDE.exists() else (shutil.which("treeik") or "treeik")
#: Generations a run with no exact pose is given (the fast preset would go on until stopped).
NO_EXACT_GENERATIONS = 60
#: Runs long enough for many restarts: (scenario, generations).
LONG = [("scenarios/unreachable.txt", 400)]
#: Generated trees: (depth, obstacles, unreachable share, seed).
GENERATED = [
    (3, 20, 0.0, 1),
    (5, 40, 0.0, 2),
    (6, 60, 0.0, 3),
    (4, 40, 0.2, 1),
    (5, 50, 0.2, 2),
    (6, 60, 0.2, 3),
]


def treeik(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [TREEIK, *args],
        capture_output=True,
        text=True,
        check=False,
        cwd=ROOT,
    )


def solve(scenario: str, preset: str, generations: int | None) -> dict[str, object]:
    args = ["solve", scenario, "--preset", preset, "--seed", "1", "--threads", "1", "--json"]
    if generations is not None:
        args += ["--max-generations", str(generations)]
    done = treeik(*args)
    if done.returncode not in (0, 1):
        raise SystemExit(f"treeik {' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    out = json.loads(done.stdout)
    return {
        "evaluations": out["evaluations"],
        "score": out["score"],
        "solved": done.returncode == 0,
        "generations": out.get("generations"),
    }


def track(scenario: str, motion: Path) -> str:
    args = ["track", scenario, str(motion), "--budget-evals", "100", "--seed", "1"]
    done = treeik(*args, "--threads", "1", "-o", "-")
    if done.returncode != 0:
        raise SystemExit(f"treeik track {scenario} {motion} failed:\n{done.stderr}")
    # Every field but the wall-clock time of a frame (which differs from run to run).
    frames = []
    for line in done.stdout.splitlines():
        frame = json.loads(line)
        frame.pop("milliseconds", None)
        frames.append(json.dumps(frame, sort_keys=True))
    return hashlib.sha256("\n".join(frames).encode()).hexdigest()


def motion_scenario(path: Path) -> str:
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("scenario "):
            return line.split(None, 1)[1].strip()
    raise SystemExit(f"{path}: names no scenario")


def unsolvable(path: Path) -> bool:
    """Whether the scenario's file says it has no exact pose (the generator's header)."""
    head = path.read_text(encoding="utf-8", errors="replace")[:2000].lower()
    return "no exact pose" in head or "unreachable" in path.name


def fingerprint() -> dict[str, object]:
    out: dict[str, object] = {}
    folders = [ROOT / "scenarios", ROOT / "python" / "treeik" / "scenarios"]
    for folder in folders:
        for path in sorted(folder.glob("*.txt")):
            gens = NO_EXACT_GENERATIONS if unsolvable(path) else None
            key = f"solve fast {path.relative_to(ROOT)}"
            out[key] = solve(str(path), "fast", gens)
            print(key, out[key], flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for depth, obstacles, unreachable, seed in GENERATED:
            path = Path(tmp) / f"d{depth}-o{obstacles}-u{unreachable}-s{seed}.txt"
            args = ["generate", "--depth", str(depth), "--obstacles", str(obstacles)]
            args += ["--seed", str(seed), "-o", str(path)]
            if unreachable:
                args += ["--unreachable", str(unreachable)]
            done = treeik(*args)
            if done.returncode != 0:
                raise SystemExit(f"treeik {' '.join(args)} failed:\n{done.stderr}")
            gens = NO_EXACT_GENERATIONS if unreachable else None
            key = f"solve fast {path.name}"
            out[key] = solve(str(path), "fast", gens)
            print(key, out[key], flush=True)
    # Long runs with no exact pose reach the later restarts (the grid programme again at 8, 16).
    for scenario, generations in LONG:
        key = f"solve fast {scenario} {generations}"
        out[key] = solve(str(ROOT / scenario), "fast", generations)
        print(key, out[key], flush=True)
    for path in sorted((ROOT / "motions").glob("*.txt")):
        key = f"track {path.relative_to(ROOT)}"
        out[key] = track(motion_scenario(path), path)
        print(key, out[key], flush=True)
    out["solve report report-example 300"] = solve("report-example", "report", 300)
    print("report", out["solve report report-example 300"], flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="JSON file to write")
    parser.add_argument("--compare", type=Path, help="an earlier file to compare with")
    args = parser.parse_args(argv)
    now = fingerprint()
    args.out.write_text(json.dumps(now, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    if args.compare is None:
        return 0
    before = json.loads(args.compare.read_text(encoding="utf-8"))
    differ = [k for k in sorted(set(before) | set(now)) if before.get(k) != now.get(k)]
    for k in differ:
        print(f"differs: {k}: {before.get(k)} -> {now.get(k)}")
    print("identical" if not differ else f"{len(differ)} entries differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())

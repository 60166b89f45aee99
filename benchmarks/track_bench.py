"""The tracking benchmark behind docs/performance.md ("Tracking moving targets"):
restart vs warm vs predict at equal per-frame budgets on the bundled motions,
several seeds each, one loop of each motion at 30 frames per second.

    pip install -e .
    python benchmarks/track_bench.py                       # evaluations 10, 30, 100 and 0.2, 1, 5 ms; 5 seeds
    python benchmarks/track_bench.py --evals 30 --ms "" --seeds 2

Prints one markdown table per budget kind. Tracking error is the largest leaf
distance of a frame's answer; mean and 95th percentile pool all frames of all
seeds; "exact" is a feasible answer within 1e-6; "jumps" are frames in which some
joint turns by more than 20 degrees from the previous frame. Evaluation budgets
are reproducible; millisecond budgets (and every time column) depend on the
machine and on what else runs on it.
"""

from __future__ import annotations

import argparse
import math
import sys

import treeik
from treeik.track import summarise

MOTIONS = ["circle", "figure-eight", "behind-obstacle"]


def run(motion: str, strategy: str, seed: int, budget: dict[str, float]) -> list[dict]:
    m = treeik.Motion.load(motion)
    assert m.scenario is not None
    sc = treeik.load_scenario(m.scenario)
    t = treeik.Tracker(sc, m, strategy=strategy, seed=seed, threads=1, **budget)  # type: ignore[arg-type]
    return [t.step().to_dict() for _ in range(math.ceil(m.duration * 30))]


def table(kind: str, budgets: list[float], seeds: int) -> str:
    unit = "evaluations" if kind == "budget_evals" else "ms"
    lines = [
        f"| Motion | Budget ({unit}) | Strategy | Mean error | p95 error | Feasible | Exact | Jumps "
        "| Evaluations / frame | ms / frame |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for motion in MOTIONS:
        sc = treeik.load_scenario(treeik.Motion.load(motion).scenario or "")
        for b in budgets:
            for strategy in treeik.TRACK_STRATEGIES:
                rows: list[dict] = []
                jumps = 0.0
                for seed in range(seeds):
                    r = run(motion, strategy, seed, {kind: int(b) if kind == "budget_evals" else b})
                    jumps += summarise(sc, r)["jumps"] / seeds
                    rows += r
                s = summarise(sc, rows)
                lines.append(
                    f"| {motion} | {b:g} | {strategy} | {s['mean_error']:.2g} | {s['p95_error']:.2g} | "
                    f"{100 * s['feasible']:.1f}% | {100 * s['exact']:.1f}% | {100 * jumps:.1f}% | "
                    f"{s['evaluations']:.1f} | {s['milliseconds']:.3f} |"
                )
                print(lines[-1], file=sys.stderr)
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--evals", default="10,30,100", help="evaluation budgets, comma-separated ('' for none)")
    p.add_argument("--ms", default="0.2,1,5", help="millisecond budgets, comma-separated ('' for none)")
    p.add_argument("--seeds", type=int, default=5, help="seeds per configuration (0..N-1)")
    a = p.parse_args()
    for kind, text in [("budget_evals", a.evals), ("budget_ms", a.ms)]:
        budgets = [float(x) for x in text.split(",") if x.strip()]
        if budgets:
            print(table(kind, budgets, a.seeds))
            print()


if __name__ == "__main__":
    main()

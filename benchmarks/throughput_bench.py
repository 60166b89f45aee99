"""The evaluation throughput table of docs/performance.md ("Evaluation throughput: poses per second
per core"): ``Scenario.evaluate_many`` (treeik's batch kernel: kinematics, leaf distances, obstacle and
wall contacts) against a plain numpy forward kinematics of the same poses, in the same run.

    pip install -e .
    python benchmarks/throughput_bench.py                 # one core (RAYON_NUM_THREADS=1) and all cores
    python benchmarks/throughput_bench.py --poses 200000 --repeats 7

Each figure is the best of ``--repeats`` timed calls on the same random poses (uniform within the joint
limits, drawn from a fixed seed), in poses per second. numpy's forward kinematics computes only the
leaf end points (no distances, no obstacles): one sine and cosine per edge and a few adds, level by level
of the tree (``treeik.Objective.leaf_positions``), so it is a floor for what a batch evaluation costs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from functools import partial

import numpy as np

#: A chain of 12 edges of length 2 from the middle of a 100 x 100 board (the Rust bench's
#: ``chain12_walls_only``): random poses rarely reach a wall.
ROOMY_CHAIN = "100\n100\n50 50\n70 70\n" + "".join(f"{'L' * (i + 1)} 2 0 360\n" for i in range(12))

#: The scenarios: (name, scenario text or treeik generate arguments). No obstacles but the walls, except
#: the tree. A generated chain's board is tight around its reference pose, so most random poses cross
#: a wall (about 88% of them for the 12-edge chain) and need the full segment test.
CASES = (
    ("chain of 12 edges, 100 x 100 board, no obstacles", ROOMY_CHAIN),
    ("chain of 12 edges, generated (tight board), no obstacles", dict(mode="chain", size=12, obstacles=0)),
    ("chain of 50 edges, generated, no obstacles", dict(mode="chain", size=50, obstacles=0)),
    ("full tree of depth 6 (126 edges), generated, 60 obstacles", dict(mode="depth", size=6, obstacles=60)),
)


def best_rate(fn, poses: np.ndarray, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(poses)
        best = min(best, time.perf_counter() - t0)
    return len(poses) / best


def measure(n_poses: int, repeats: int) -> list[dict[str, object]]:
    import treeik
    from treeik.generate import generate
    from treeik.objective import Objective

    rows = []
    for name, g in CASES:
        if isinstance(g, str):
            text = g
        else:
            text, _ = generate(g["mode"], g["size"], obstacles=g["obstacles"], seed=1, scenario_name="bench")
        sc = treeik.Scenario.parse(text, name="bench")
        obj = Objective(sc)
        poses = obj.random(np.random.default_rng(1), n_poses)
        treeik_rate = best_rate(partial(sc.evaluate_many, objective="squared"), poses, repeats)
        numpy_rate = best_rate(obj.leaf_positions, poses, repeats)
        rows.append({"case": name, "edges": sc.dof, "treeik": treeik_rate, "numpy": numpy_rate})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--poses", type=int, default=100_000, help="poses per timed call (default 100,000)")
    ap.add_argument("--repeats", type=int, default=5, help="timed calls per figure; the best is kept (default 5)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(measure(args.poses, args.repeats)))
        return 0
    results = {}
    for label, threads in (("one core", "1"), ("all cores", str(os.cpu_count() or 1))):
        # numpy's BLAS threads stay off either way (they would spin beside the timed calls).
        env = dict(os.environ, RAYON_NUM_THREADS=threads, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        cmd = [sys.executable, __file__, "--child", "--poses", str(args.poses), "--repeats", str(args.repeats)]
        out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
        results[label] = json.loads(out)
    print(f"poses per second, best of {args.repeats} calls of {args.poses:,} poses; {os.cpu_count()} cores\n")
    print("| scenario | edges | treeik, one core | numpy, one core | treeik / numpy | treeik, all cores |")
    print("|---|---:|---:|---:|---:|---:|")
    for one, every in zip(results["one core"], results["all cores"], strict=True):
        ratio = one["treeik"] / one["numpy"]
        print(
            f"| {one['case']} | {one['edges']} | {one['treeik'] / 1e6:.2f} M | {one['numpy'] / 1e6:.2f} M | "
            f"{ratio:.1f}x | {every['treeik'] / 1e6:.2f} M |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

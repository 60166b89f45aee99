"""The no-exact-pose benchmark behind docs/performance.md ("Scenarios with no exact pose: time to
the best score"): how close the `fast` preset gets, and how fast, to the best score any run finds
on generated trees whose targets were moved out of reach.

    pip install -e .
    python benchmarks/no_exact_bench.py run --seconds 10 --jobs 2 --out runs.jsonl       # depths 4-7, 5 trees, seeds 1-3
    python benchmarks/no_exact_bench.py run --seconds 120 --seeds 1 --first-seed 4 --jobs 2 --out long.jsonl
    python benchmarks/no_exact_bench.py report runs.jsonl long.jsonl [--before OLD.jsonl] [--also OLDER.jsonl] --plot curves.png

Tree `T` of depth `D` is `treeik generate --depth D --obstacles 10*D --unreachable 0.2 --seed T`
(no exact pose: two sibling targets pulled apart, one target pushed beyond its reach; every pose
scores at least the bound in the file's header). Each run minimises the linear score (the sum of
leaf distances) with `--objective linear` and records the best feasible score at fixed wall-clock
times. The reference for a tree is the lowest score any run of any file given to `report` reached
(and the generator's own pose, an upper bound); the gap of a run at time t is
`score(t) / reference - 1`. Times depend on the machine and on what else runs on it; scores at a
time depend on both too, which is why the reference pools every run.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import treeik
from treeik.generate import generate

#: Wall-clock times (seconds) at which a run's best feasible score is recorded.
MARKS = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 80.0, 160.0)
#: The issue's budgets: 5 s up to depth 6, 10 s at depth 7 and beyond.
BUDGET = {4: 5.0, 5: 5.0, 6: 5.0}


def budget(depth: int) -> float:
    return BUDGET.get(depth, 10.0)


def one_run(task: tuple[int, int, int, float]) -> dict:
    depth, tree, seed, seconds = task
    text, pose = generate("depth", depth, obstacles=10 * depth, seed=tree, unreachable=0.2, scenario_name=f"d{depth}-t{tree}")
    assert pose is not None
    reference = pose["score"]
    sc = treeik.Scenario.parse(text, f"d{depth}-t{tree}")
    t0 = time.perf_counter()
    engine = treeik.Engine(sc, preset="fast", seed=seed, objective="linear", threads=1)
    marks = [m for m in MARKS if m <= seconds] + [seconds]
    curve: dict[str, float | None] = {}
    best: float | None = None
    while marks:
        engine.step()
        now = time.perf_counter() - t0
        bf = engine.best_feasible
        score = None if bf is None else bf.score
        while marks and now >= marks[0]:
            curve[f"{marks.pop(0):g}"] = best if best is not None else score
        best = score
    return {
        "depth": depth,
        "tree": tree,
        "seed": seed,
        "seconds": seconds,
        "generator_pose": reference,
        "final": best,
        "generations": engine.generation,
        "evaluations": engine.evaluations,
        "curve": curve,
        "treeik": treeik.__version__,
    }


def run(args: argparse.Namespace) -> int:
    tasks = [
        (d, t, s, args.seconds)
        for d in args.depths
        for t in range(1, args.trees + 1)
        for s in range(args.first_seed, args.first_seed + args.seeds)
    ]
    out = Path(args.out)
    with out.open("a") as f, ProcessPoolExecutor(args.jobs) as pool:
        for row in pool.map(one_run, tasks):
            f.write(json.dumps(row) + "\n")
            f.flush()
            print(f"depth {row['depth']} tree {row['tree']} seed {row['seed']}: {row['final']}", file=sys.stderr)
    return 0


def load(paths: list[str]) -> list[dict]:
    rows = []
    for p in paths:
        rows.extend(json.loads(line) for line in Path(p).read_text().splitlines() if line.strip())
    return rows


def at(row: dict, t: float) -> float | None:
    """The best feasible score of a run at time `t` (the last mark at or before it)."""
    best = None
    for k, v in row["curve"].items():
        if float(k) <= t + 1e-9:
            best = v
    return best


def report(args: argparse.Namespace) -> int:
    after = load(args.files)
    before = load(args.before) if args.before else []
    also = load(args.also) if args.also else []
    reference: dict[tuple[int, int], float] = {}
    for r in after + before + also:
        key = (r["depth"], r["tree"])
        scores = [v for v in r["curve"].values() if v is not None] + [r["generator_pose"]]
        reference[key] = min([reference.get(key, math.inf), *scores])

    def gap(r: dict, t: float) -> float:
        s = at(r, t)
        return math.inf if s is None else s / reference[(r["depth"], r["tree"])] - 1

    def rows_of(rows: list[dict], depth: int) -> list[dict]:
        return [r for r in rows if r["depth"] == depth]

    depths = sorted({r["depth"] for r in after})
    lines = [
        "| depth | edges | trees x seeds | budget | runs within 1% at the budget | median gap | worst gap "
        + ("| before: within 1% | before: median gap | before: worst gap " if before else "")
        + "| median gap at 1 s | generator's pose vs reference |",
        "|---:|---:|---:|---:|---:|---:|---:|" + ("---:|---:|---:|" if before else "") + "---:|---:|",
    ]
    for d in depths:
        b = budget(d)
        rs = rows_of(after, d)
        gaps = sorted(gap(r, b) for r in rs)
        gens = sorted(r["generator_pose"] / reference[(r["depth"], r["tree"])] - 1 for r in rs)
        cells = [
            str(d),
            f"{2 ** (d + 1) - 2:,}",
            f"{len({r['tree'] for r in rs})} x {len({r['seed'] for r in rs})}",
            f"{b:g} s",
            f"{sum(g <= 0.01 for g in gaps)}/{len(gaps)}",
            pct(gaps[len(gaps) // 2]),
            pct(gaps[-1]),
        ]
        if before:
            bs = rows_of(before, d)
            bg = sorted(gap(r, b) for r in bs)
            cells += [f"{sum(g <= 0.01 for g in bg)}/{len(bg)}", pct(bg[len(bg) // 2]), pct(bg[-1])] if bg else ["—"] * 3
        one = sorted(gap(r, 1.0) for r in rs)
        cells += [pct(one[len(one) // 2]), f"+{pct(gens[len(gens) // 2])} (median)"]
        lines.append("| " + " | ".join(cells) + " |")
    print("\n".join(lines))
    if args.detail:
        print()
        print("| depth | tree | reference | " + " | ".join(f"seed {s}" for s in sorted({r["seed"] for r in after})) + " |")
        print("|---:|---:|---:|" + "---:|" * len({r["seed"] for r in after}))
        for key in sorted(reference):
            rs = sorted((r for r in after if (r["depth"], r["tree"]) == key), key=lambda r: r["seed"])
            if not rs:
                continue
            b = budget(key[0])
            print(f"| {key[0]} | {key[1]} | {reference[key]:.6g} | " + " | ".join(pct(gap(r, b)) for r in rs) + " |")
    if args.plot:
        plot(after, before, reference, args.plot)
    return 0


def pct(g: float) -> str:
    if math.isinf(g):
        return "no feasible pose"
    return f"{100 * g:.2f}%" if g >= 0.0001 else "0.00%"


def plot(after: list[dict], before: list[dict], reference: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    depths = sorted({r["depth"] for r in after})
    fig, axes = plt.subplots(1, len(depths), figsize=(4 * len(depths), 3.6), sharey=True, squeeze=False)
    for ax, d in zip(axes[0], depths, strict=True):
        for rows, style in ((before, ":"), (after, "-")):
            for r in (r for r in rows if r["depth"] == d):
                ts, gs = [], []
                ref = reference[(r["depth"], r["tree"])]
                for k, v in r["curve"].items():
                    if v is not None:
                        ts.append(float(k))
                        gs.append(max(v / ref - 1, 1e-6))
                ax.plot(ts, gs, style, color=f"C{r['tree'] - 1}", alpha=0.7, lw=1, label=None)
        ax.axhline(0.01, color="k", lw=0.8, ls="--")
        ax.axvline(budget(d), color="grey", lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"depth {d} ({2 ** (d + 1) - 2} edges)")
        ax.set_xlabel("seconds")
    axes[0][0].set_ylabel("score / best score - 1")
    handles = [plt.Line2D([], [], color="k", ls="-", label="now")]
    if before:
        handles.append(plt.Line2D([], [], color="k", ls=":", label="before"))
    handles.append(plt.Line2D([], [], color="k", ls="--", lw=0.8, label="1%"))
    axes[0][-1].legend(handles=handles, loc="upper right", fontsize=8)
    fig.suptitle(
        "fast preset, linear score, no exact pose: one line per tree and seed (colour: tree; gaps under 1e-6 drawn at 1e-6)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run the solver and append one JSON row per run")
    r.add_argument("--depths", type=int, nargs="+", default=[4, 5, 6, 7])
    r.add_argument("--trees", type=int, default=5, help="trees per depth (generator seeds 1..T)")
    r.add_argument("--seeds", type=int, default=3, help="solver seeds per tree")
    r.add_argument("--first-seed", type=int, default=1, help="the first solver seed (default 1)")
    r.add_argument("--seconds", type=float, default=40.0, help="length of every run")
    r.add_argument("--jobs", type=int, default=1, help="runs at once (each on one thread)")
    r.add_argument("--out", required=True, help="JSONL file to append to")
    q = sub.add_parser("report", help="table (and plot) from JSONL files")
    q.add_argument("files", nargs="+")
    q.add_argument("--before", nargs="*", help="runs of an earlier version, for comparison")
    q.add_argument("--also", nargs="*", help="runs of other versions that count only for the reference")
    q.add_argument("--plot", help="PNG file for the convergence curves")
    q.add_argument("--detail", action="store_true", help="also one row per tree")
    args = p.parse_args(argv)
    return run(args) if args.command == "run" else report(args)


if __name__ == "__main__":
    sys.exit(main())

"""The motion benchmark for tracking (issue 21): every tracking planner at an equal
per-frame budget on generated motions that have an exact, continuous answer
(treeik.bench.motions: full trees of depth 3-8, chains of 30 and 100 edges, an
unbalanced tree with joint limits, a chain beside a moving obstacle) and on the
three bundled motions, every row re-checked here against the scenario at its
frame's time.

    pip install -e .
    python benchmarks/track_bench.py                      # the default grid: 2 seeds, 100 evaluations a frame
    python benchmarks/track_bench.py --quick              # small classes and the bundled motions: seconds
    python benchmarks/track_bench.py --classes depth5,chain30,behind-obstacle --seeds 3 --json out.json

Columns, per instance and planner (pooled over the tracker seeds 0..N-1):
exact % (feasible and every leaf within 1e-6, by the re-check); mean error (the
re-checked largest leaf distance, mean over frames); offline error (the
dynamic-optimisation measure: mean over frames of the error less the best
reachable error; the best reachable error is 0 in every frame of these motions,
so it equals the mean error here, except for a hair at the bundled motions'
contact instants); largest step and its 95th percentile (the largest joint change
from the previous frame, degrees, free joints on the circle); jumps (steps over 20
degrees); swept crossings (moves from the previous frame whose straight
joint-space interpolation, at --substeps sub-steps with obstacles where the motion
puts them at the sub-step's time, meets an obstacle); forced transitions (rows
whose `transition` field is true, when the tracker writes one); median and mean
ms per frame (the rows' own `milliseconds`); re-check (rows whose own feasible or
max_distance disagree with the re-check). The rows' own `step` and `swept` fields,
if any, are not used. Ref. step is the reference motion's largest step. The
verdict applies the issue's criteria to the default planner on generated motions:
exact >= 99%, 0 jumps, 0 swept crossings, largest step <= 2 x ref. step + 1
degree, median ms <= restart's median ms in the same run. Times depend on the
machine and its load; everything else is reproducible.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import treeik
from treeik.bench import motions

BUNDLED = ["circle", "figure-eight", "behind-obstacle"]
QUICK = ["depth3", "depth4", "chain30", "limits", "moving", *BUNDLED]
QUICK_FRAMES = 120  # generated motions only; the bundled ones run one loop


def planners() -> list[str]:
    """The tracker's planner names."""
    return list(treeik.TRACK_PLANNERS)


def default_planner() -> str:
    """The planner a Tracker uses when none is named."""
    return str(treeik.Tracker(treeik.load_scenario("report-example"), budget_evals=1).planner)


@dataclass(frozen=True)
class Case:
    """One motion of the benchmark: a scenario, a motion, frames to track, the reference step if known."""

    name: str
    scenario: treeik.Scenario
    motion: treeik.Motion
    frames: int
    reference_step: float | None
    generated: bool
    initial: list[float] | None = None  # the reference's first pose (generated motions)


def cases(names: list[str], seed: int, frames: int | None, generated_frames: int | None = None) -> list[Case]:
    """The benchmark's motions, by name: generated classes (instance ``seed``, ``generated_frames`` or
    ``frames`` long, default the class's length) and bundled motions (``frames``, default one loop)."""
    out = []
    for n in names:
        if n in motions.CLASSES:
            inst = motions.instance(n, seed, frames=frames or generated_frames)
            first = [float(a) for a in inst.reference[0]]
            out.append(Case(n, inst.scenario, inst.motion, inst.frames, inst.reference_step, True, first))
        elif n in BUNDLED:
            m = treeik.Motion.load(n)
            count = math.ceil(m.duration * motions.FPS - 1e-9)
            out.append(Case(n, treeik.load_scenario(m.scenario or ""), m, min(count, frames or count), None, False))
        else:
            known = ", ".join([*motions.CLASSES, *BUNDLED])
            raise SystemExit(f"unknown class {n!r}; known: {known}")
    return out


def run(case: Case, planner: str, seed: int, budget: int, substeps: int, cold: bool = False) -> dict[str, Any]:
    """Track ``case`` once and re-check every row; per-frame figures. A generated motion starts from
    its reference's first pose (the limb's known configuration) unless ``cold``."""
    initial = None if cold else case.initial
    t = treeik.Tracker(
        case.scenario, case.motion, planner=planner, budget_evals=budget, seed=seed, threads=1, fps=motions.FPS,
        initial_pose=initial,
    )  # fmt: skip
    rows = [t.step().to_dict() for _ in range(case.frames)]
    r = motions.recheck(case.scenario, case.motion, rows, substeps=substeps)
    return {
        "planner": planner,
        "seed": seed,
        "error": r.max_distance.tolist(),
        "exact": r.exact.tolist(),
        "feasible": (r.violations == 0).tolist(),
        "steps": r.steps.tolist(),
        "swept": r.swept.tolist(),
        "transitions": int(t.transitions),
        "transition_frames": sum(1 for row in rows if row["transition"]),
        "milliseconds": [float(row["milliseconds"]) for row in rows],
        "evaluations": [int(row["evaluations"]) for row in rows],
        "mismatches": r.mismatches,
    }


def summary(case: Case, runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Figures of one planner on one case, pooled over its runs."""
    err = np.concatenate([r["error"] for r in runs])
    steps = np.concatenate([r["steps"] for r in runs])
    ms = np.concatenate([r["milliseconds"] for r in runs])
    return {
        "case": case.name,
        "planner": runs[0]["planner"],
        "runs": len(runs),
        "frames": int(len(err)),
        "exact": float(np.mean(np.concatenate([r["exact"] for r in runs]))),
        "feasible": float(np.mean(np.concatenate([r["feasible"] for r in runs]))),
        "mean_error": float(err.mean()),
        "offline_error": float(np.mean([np.mean(r["error"]) for r in runs])),  # best reachable error: 0
        "max_step": float(steps.max()) if len(steps) else 0.0,
        "p95_step": float(np.percentile(steps, 95)) if len(steps) else 0.0,
        "jumps": int((steps > motions.JUMP_DEGREES).sum()),
        "swept": int(sum(np.sum(r["swept"]) for r in runs)),
        "transitions": int(sum(r["transitions"] for r in runs)),
        "median_ms": float(np.median(ms)),
        "mean_ms": float(ms.mean()),
        "evaluations": float(np.mean(np.concatenate([r["evaluations"] for r in runs]))),
        "mismatches": int(sum(r["mismatches"] for r in runs)),
        "reference_step": case.reference_step,
    }


def verdict(s: dict[str, Any], restart_ms: float | None) -> str:
    """PASS, or FAIL with the criteria missed (issue 21's, for a generated motion)."""
    missed = []
    if s["exact"] < 0.99:
        missed.append("exact")
    if s["jumps"]:
        missed.append("jumps")
    if s["swept"]:
        missed.append("swept")
    if s["max_step"] > 2 * s["reference_step"] + 1:
        missed.append("step")
    if restart_ms is not None and s["median_ms"] > restart_ms:
        missed.append("time")
    return "PASS" if not missed else "FAIL: " + ", ".join(missed)


def table(summaries: list[dict[str, Any]], default: str) -> str:
    """The markdown table of every case and planner."""
    lines = [
        "| Motion | Planner | Exact | Mean error | Offline error | Largest step | p95 step | Jumps | Swept "
        "| Forced transitions | Median ms | Mean ms | Re-check | Ref. step | Criteria |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    restart = {s["case"]: s["median_ms"] for s in summaries if s["planner"] == "restart"}
    for s in summaries:
        ref = s["reference_step"]
        ok = "—"
        if ref is not None and s["planner"] == default:
            ok = verdict(s, restart.get(s["case"]))
        lines.append(
            f"| {s['case']} | {s['planner']}{' (default)' if s['planner'] == default else ''} | "
            f"{100 * s['exact']:.1f}% | {s['mean_error']:.2g} | {s['offline_error']:.2g} | "
            f"{s['max_step']:.2f}° | {s['p95_step']:.2f}° | {s['jumps']} | {s['swept']} | {s['transitions']} | "
            f"{s['median_ms']:.3f} | {s['mean_ms']:.3f} | {'ok' if s['mismatches'] == 0 else s['mismatches']} | "
            f"{'—' if ref is None else f'{ref:.2f}°'} | {ok} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--classes", help="comma-separated generated classes and bundled motions (default: all)")
    p.add_argument("--seeds", type=int, default=2, help="tracker seeds per planner, 0..N-1 (2)")
    p.add_argument("--budget-evals", type=int, default=100, help="evaluations per frame, every planner (100)")
    p.add_argument("--frames", type=int, help="frames per motion (default: one loop; generated motions are made this long)")
    p.add_argument("--instance-seed", type=int, default=0, help="seed of the generated instances (0)")
    p.add_argument("--substeps", type=int, default=motions.SUBSTEPS, help="sub-steps of the swept check (8)")
    p.add_argument("--planners", help="comma-separated planners (default: all)")
    p.add_argument("--quick", action="store_true", help=f"small classes ({QUICK_FRAMES} frames) and the bundled motions")
    p.add_argument("--json", metavar="OUT", help="write the summaries and every run's per-frame figures here")
    p.add_argument(
        "--cold",
        action="store_true",
        help="generated motions start from scratch (the first frame searches) instead of from the reference's first pose",
    )
    a = p.parse_args(argv)
    names = a.classes.split(",") if a.classes else (QUICK if a.quick else [*motions.CLASSES, *BUNDLED])
    names_p = a.planners.split(",") if a.planners else planners()
    default = default_planner()
    began = time.perf_counter()
    summaries, raw = [], []
    for case in cases([n.strip() for n in names if n.strip()], a.instance_seed, a.frames, QUICK_FRAMES if a.quick else None):
        for planner in names_p:
            runs = [run(case, planner, seed, a.budget_evals, a.substeps, a.cold) for seed in range(a.seeds)]
            s = summary(case, runs)
            summaries.append(s)
            raw.append({"case": case.name, "planner": planner, "runs": runs})
            print(
                f"{case.name:16} {planner:8} exact {100 * s['exact']:5.1f}% jumps {s['jumps']:4} swept {s['swept']:4} "
                f"largest step {s['max_step']:6.2f} median {s['median_ms']:.3f} ms",
                file=sys.stderr,
                flush=True,
            )
    print(
        f"Tracking, {a.budget_evals} evaluations a frame, 1 thread, {a.seeds} seed(s), swept check {a.substeps} sub-steps, "
        f"generated motions started {'from scratch' if a.cold else 'from the reference pose'}, "
        f"generated instances of seed {a.instance_seed}; treeik {treeik.__version__}; "
        f"{time.perf_counter() - began:.0f} s\n"
    )
    print(table(summaries, default))
    gen = [s for s in summaries if s["reference_step"] is not None and s["planner"] == default]
    restart = {s["case"]: s["median_ms"] for s in summaries if s["planner"] == "restart"}
    passed = sum(verdict(s, restart.get(s["case"])) == "PASS" for s in gen)
    print(f"\nDefault planner {default}: meets the criteria on {passed} of {len(gen)} generated motions.")
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump({"args": vars(a), "default": default, "summaries": summaries, "runs": raw}, f)
        print(f"wrote {a.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

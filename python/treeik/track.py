"""``treeik track``: follow a motion frame by frame and write one JSON row per
frame (docs/format.md, "Frames JSONL"), with a summary of the tracking error
on standard error. The tracker itself is ``treeik.Tracker`` (Rust)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from treeik._core import TRACK_STRATEGIES, Scenario, Tracker, TrackFrame

#: A frame counts as exact when its tracking error is at most this.
EXACT = 1e-6
#: A frame "jumps" when some joint turns by more than this many degrees from the previous frame.
JUMP_DEGREES = 20.0


def joint_changes(scenario: Scenario, angles: Sequence[Sequence[float]]) -> np.ndarray:
    """The largest joint change (degrees, on the circle for free joints) from each frame to the next."""
    a = np.asarray(angles, dtype=float)
    if len(a) < 2:
        return np.zeros(0)
    d = np.abs(np.diff(a, axis=0))
    free = np.array([e.free for e in scenario.edges])
    d[:, free] = np.minimum(d[:, free] % 360.0, 360.0 - d[:, free] % 360.0)
    return np.asarray(d.max(axis=1))


def summarise(scenario: Scenario, rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Figures of a tracked run: tracking error (mean, 95th percentile, max), shares of
    frames feasible and exact, evaluations and milliseconds per frame, joint changes."""
    err = np.array([r["max_distance"] for r in rows], dtype=float)
    jumps = joint_changes(scenario, [r["angles"] for r in rows])
    return {
        "frames": float(len(rows)),
        "mean_error": float(err.mean()),
        "p95_error": float(np.percentile(err, 95)),
        "max_error": float(err.max()),
        "feasible": float(np.mean([r["feasible"] for r in rows])),
        "exact": float(np.mean([r["feasible"] and r["max_distance"] <= EXACT for r in rows])),
        "evaluations": float(np.mean([r["evaluations"] for r in rows])),
        "milliseconds": float(np.mean([r["milliseconds"] for r in rows])),
        "mean_joint_change": float(jumps.mean()) if len(jumps) else 0.0,
        "jumps": float(np.mean(jumps > JUMP_DEGREES)) if len(jumps) else 0.0,
    }


def row(frame: TrackFrame) -> dict[str, Any]:
    """The frames-JSONL row of a frame."""
    return frame.to_dict()


def cmd_track(args: argparse.Namespace) -> int:
    from treeik._atomic import write_atomic
    from treeik._files import check_outputs
    from treeik.bundled import load_motion, load_scenario
    from treeik.cli import EXIT_OK

    check_outputs([args.output], inputs=[args.scenario, args.motion])
    sc = load_scenario(args.scenario)
    motion = load_motion(args.motion)
    motion.check(sc)
    budget: dict[str, Any] = {}
    if args.budget_ms is not None:
        budget["budget_ms"] = args.budget_ms
    elif args.budget_evals is not None:
        budget["budget_evals"] = args.budget_evals
    tracker = Tracker(
        sc,
        motion,
        strategy=args.strategy,
        seed=args.seed,
        fps=args.fps,
        population=args.population,
        walls=not args.no_walls,
        threads=args.threads,
        **budget,
    )
    n = args.frames if args.frames is not None else max(1, math.ceil(motion.duration * args.fps - 1e-9))
    rows: list[dict[str, Any]] = []
    out = None if args.output else sys.stdout
    for _ in range(n):
        r = row(tracker.step())
        rows.append(r)
        if out is not None:
            out.write(json.dumps(r) + "\n")
    if args.output:
        write_atomic(args.output, "".join(json.dumps(r) + "\n" for r in rows))
    s = summarise(sc, rows)
    what = f"{tracker.budget_evals} evaluations" if tracker.budget_ms is None else f"{tracker.budget_ms:g} ms"
    print(
        f"{args.scenario} + {args.motion}: strategy {tracker.strategy}, seed {tracker.seed}, "
        f"{n} frames at {args.fps:g} fps, budget {what} per frame\n"
        f"tracking error (largest leaf distance): mean {s['mean_error']:.3g}, 95th percentile {s['p95_error']:.3g}, "
        f"max {s['max_error']:.3g}; frames feasible {round(s['feasible'] * n)}/{n}, "
        f"exact (<= {EXACT:g}) {round(s['exact'] * n)}/{n}\n"
        f"per frame: {s['evaluations']:.1f} evaluations, {s['milliseconds']:.3f} ms; "
        f"largest joint change between frames: mean {s['mean_joint_change']:.2f} degrees, "
        f"{round(s['jumps'] * max(n - 1, 0))} jumps over {JUMP_DEGREES:g}",
        file=sys.stderr,
    )
    if args.output:
        print(f"wrote {args.output}", file=sys.stderr)
    return EXIT_OK


def add_parser(sub: Any) -> None:
    """Register the ``track`` subcommand on the CLI's subparsers."""
    from treeik.cli import _nonneg_int, _positive_float, _seed

    def _at_least_one(text: str) -> int:
        v = _nonneg_int(text)
        if v < 1:
            raise argparse.ArgumentTypeError(f"{text!r} must be at least 1")
        return v

    t = sub.add_parser(
        "track",
        help="follow a motion frame by frame under a per-frame budget (frames JSONL)",
        description="Track SCENARIO's targets as MOTION moves them, one frame at a time, each under the same "
        "budget; write one JSON row per frame and a summary on stderr. SCENARIO and MOTION are files or "
        "the names of bundled ones (e.g. report-example circle).",
    )
    t.add_argument("scenario", metavar="SCENARIO")
    t.add_argument("motion", metavar="MOTION")
    t.add_argument("--frames", type=_at_least_one, metavar="N", help="frames to track (default: the motion's duration)")
    t.add_argument("--fps", type=_positive_float, default=30.0, metavar="F", help="frames per second (30)")
    b = t.add_mutually_exclusive_group()
    b.add_argument("--budget-evals", type=_at_least_one, metavar="E", help="evaluations per frame (default 100; reproducible)")
    b.add_argument(
        "--budget-ms",
        type=_positive_float,
        metavar="B",
        help="milliseconds per frame (results then depend on the machine's speed)",
    )
    t.add_argument("--strategy", choices=TRACK_STRATEGIES, default="predict", help="tracking strategy (predict)")
    t.add_argument("--seed", type=_seed, help="64-bit seed (random if omitted; always reported)")
    t.add_argument("--population", type=_at_least_one, default=16, metavar="P", help="population of the evolution stage (16)")
    t.add_argument("--threads", type=_at_least_one, metavar="T", help="worker threads (results do not depend on it)")
    t.add_argument("--no-walls", action="store_true", help="do not count the board's borders as obstacles")
    t.add_argument("-o", "--output", metavar="FRAMES.jsonl", help="write the frames here (default: standard output)")
    t.set_defaults(func=cmd_track)

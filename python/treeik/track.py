"""``treeik track``: follow a motion frame by frame through the one driver and write one JSON
row per frame (docs/format.md, "Frames JSONL"), with a summary on standard error: the tracking
error, the motion's continuity (largest step, jumps, swept crossings, forced transitions) and the
cost. The tracker itself is ``treeik.Tracker`` (Rust); the run is ``treeik.tracking.track``."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from treeik import schema, tracking

# Kept for callers of the older module layout.
EXACT = tracking.EXACT
JUMP_DEGREES = tracking.JUMP_DEGREES
joint_changes = tracking.joint_changes
summarise = tracking.summarise

#: Tracking parameters whose flags this command writes by hand (a budget is one or the other).
_BUDGET = ("budget_evals", "budget_ms")


def _table_type(p: schema.Parameter) -> Any:
    """The argparse type of a tracking parameter: parse the text, then the core's own check (the
    same bounds as the API and the workbench)."""

    def parse(text: str) -> Any:
        v: Any
        try:
            v = int(text) if p.type == "int" else float(text) if p.type == "float" else text
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if p.type == 'int' else 'a number'}") from None
        try:
            schema.check_track({p.name: v})
        except schema.ConfigError as e:
            raise argparse.ArgumentTypeError(str(e).split(": ", 1)[-1]) from None
        return v

    parse.__name__ = p.type
    return parse


def _params(args: argparse.Namespace) -> dict[str, Any]:
    """The tracking parameters given on the command line (None: the table's default)."""
    out = {p.name: getattr(args, p.name, None) for p in schema.track_parameters()}
    out["walls"] = False if args.no_walls else None
    return out


def cmd_track(args: argparse.Namespace) -> int:
    from treeik._args import EXIT_INPUT, EXIT_OK
    from treeik._atomic import AtomicStream
    from treeik._files import check_outputs, for_terminal
    from treeik.bundled import load_motion, load_scenario
    from treeik.driver import deferred_interrupt

    to_stdout = args.output == "-"
    path = None if to_stdout or args.output is None else args.output
    check_outputs([path], inputs=[args.scenario, args.motion, *([args.initial_pose] if args.initial_pose else [])])
    sc = load_scenario(args.scenario)
    motion = load_motion(args.motion)
    motion.check(sc)
    other = tracking.written_for(motion, args.scenario)
    if other is not None and not args.any_scenario:
        print(
            f"treeik: motion {for_terminal(args.motion)} was written for scenario {for_terminal(other)} "
            f"(its scenario line), not {for_terminal(args.scenario)}: track it with {for_terminal(other)}, "
            "or give --any-scenario to use it with this one",
            file=sys.stderr,
        )
        return EXIT_INPUT
    if args.output is None and sys.stdout.isatty():
        # A terminal gets the summary only: frames go to the screen when asked (-o -).
        rows_out = None
    else:
        rows_out = sys.stdout if (to_stdout or args.output is None) else None
    initial = None
    if args.initial_pose is not None:
        from treeik.solution import read_solution

        initial = read_solution(args.initial_pose, sc)
    tracker = tracking.make_tracker(sc, motion, _params(args), seed=args.seed, initial_pose=initial)
    n = args.frames if args.frames is not None else tracking.motion_frames(motion, tracker.fps)
    # the frames go to the file as they come (nothing is kept), which is put in place at the end
    out = AtomicStream(path) if path is not None else None
    frames = tracking.Frames(rows_out, out)
    observers = [frames, tracking.Progress("track", n)]
    label = f"{for_terminal(args.scenario)} + {for_terminal(args.motion)}"
    try:
        try:
            outcome = tracking.track(tracker, n, observers, time_limit=args.time_limit)
        except KeyboardInterrupt:
            with deferred_interrupt():  # a second Ctrl+C waits until the frames so far are in place
                kept = ""
                if out is not None and out.lines:
                    out.commit()
                    kept = f"; the {out.lines} frames tracked are in {for_terminal(str(path))}"
                print(tracking.summary_text(label, tracker, frames.summary), file=sys.stderr)
                print(f"treeik: interrupted after {frames.count} of {n} frames{kept}", file=sys.stderr)
            return 130
        if out is not None:
            with deferred_interrupt():
                out.commit()
    finally:
        if out is not None:
            out.discard()  # a failure (or an interrupt with no frame): the temporary file goes, PATH stays
    print(tracking.summary_text(label, tracker, frames.summary), file=sys.stderr)
    if outcome.reason == "time-limit":
        print(f"stopped at the time limit after {frames.count} of {n} frames", file=sys.stderr)
    if path is not None:
        print(f"wrote {for_terminal(str(path))}", file=sys.stderr)
    elif rows_out is None:
        print("frames not written: give -o FRAMES.jsonl (or -o - for the terminal)", file=sys.stderr)
    return EXIT_OK


def add_parser(sub: Any) -> None:
    """Register the ``track`` subcommand on the CLI's subparsers; its tracking flags and their
    bounds come from the tracking parameter table (``treeik.schema.track_parameters()``)."""
    from treeik import _args

    def _at_least_one(text: str) -> int:
        v = _args.nonneg_int(text)
        if v < 1:
            raise argparse.ArgumentTypeError(f"{text!r} must be at least 1")
        return v

    t = sub.add_parser(
        "track",
        help="follow a motion frame by frame under a per-frame budget (frames JSONL)",
        description="Track SCENARIO's targets as MOTION moves them, one frame at a time, each under the same "
        "budget and the continuity contract (docs/algorithm.md): every frame's answer is feasible and reachable "
        "from the previous one by a move that clears the obstacles, within the joint-speed limit. Writes one JSON "
        "row per frame and a summary on stderr. SCENARIO and MOTION are files or the names of bundled ones "
        "(e.g. report-example circle).",
    )
    t.add_argument("scenario", metavar="SCENARIO")
    t.add_argument("motion", metavar="MOTION")
    t.add_argument("--frames", type=_at_least_one, metavar="N", help="frames to track (default: the motion's duration)")
    t.add_argument(
        "--time-limit", type=_args.positive_float, metavar="S", help="stop after S seconds (the frames so far are kept)"
    )
    table = {p.name: p for p in schema.track_parameters()}
    b = t.add_mutually_exclusive_group()
    for name in _BUDGET:
        p = table[name]
        b.add_argument(
            "--" + name.replace("_", "-"),
            type=_table_type(p),
            metavar="E" if p.type == "int" else "B",
            help=f"{p.help}; range {p.bounds_text()}",
        )
    for p in table.values():
        if p.name in _BUDGET or p.name == "walls":
            continue
        default = p.defaults["track"]
        shown = "none" if default is None else default
        flags = ["--" + p.name.replace("_", "-")]
        extra = ""
        if p.name == "planner":
            flags.append("--strategy")  # the older name, kept working
            extra = "; --strategy is its older name"
        metavar = "{" + ",".join(p.choices) + "}" if p.type == "choice" else ("N" if p.type == "int" else "X")
        bounds = f"; range {p.bounds_text()}" if p.bounds_text() else ""
        t.add_argument(
            *flags,
            dest=p.name,
            type=_table_type(p),
            metavar=metavar,
            help=f"{p.help} (default {shown}{bounds}{extra})",
        )
    t.add_argument("--seed", type=_args.seed, help="64-bit seed (random if omitted; always reported)")
    t.add_argument(
        "--initial-pose",
        metavar="SOLUTION.json",
        help="start the limb from this pose (a solution file, e.g. treeik solve -o): the first frame follows it "
        "instead of searching from scratch",
    )
    t.add_argument("--no-walls", action="store_true", help="do not count the board's borders as obstacles")
    t.add_argument(
        "--any-scenario",
        action="store_true",
        help="track a motion whose scenario line names another scenario (refused otherwise)",
    )
    t.add_argument(
        "-o",
        "--output",
        metavar="FRAMES.jsonl",
        help="write the frames here; - for standard output (default: standard output unless it is a terminal)",
    )
    t.set_defaults(func=cmd_track)

"""The ``treeik`` command line.

Exit status: 0 success, 1 a run ended without meeting its goal, 2 bad input
(a malformed file, an unknown option value), 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from treeik._core import Scenario, TreeikError

EXIT_OK = 0
EXIT_UNSOLVED = 1
EXIT_INPUT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own errors also exit 2, without a traceback
        self.print_usage(sys.stderr)
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def _summary(sc: Scenario) -> str:
    edges = sc.edges
    free = sum(e.free for e in edges)
    return (
        f"{sc.name}: ok: {sc.dof} edges, {len(sc.leaves)} leaves, depth {sc.depth}, "
        f"{len(sc.obstacles)} obstacles, {free} free and {len(edges) - free} limited joints, "
        f"board {sc.width:g} x {sc.height:g}"
    )


def cmd_validate(args: argparse.Namespace) -> int:
    status = EXIT_OK
    for f in args.files:
        try:
            sc = Scenario.load(f)
        except TreeikError as e:
            print(str(e), file=sys.stderr)
            status = EXIT_INPUT
            continue
        print(_summary(sc))
        reach = sc.reach
        for leaf, (tx, ty), r in zip(sc.leaves, sc.targets, reach, strict=True):
            d = ((tx - sc.start[0]) ** 2 + (ty - sc.start[1]) ** 2) ** 0.5
            if d > r + 1e-9:
                print(
                    f"{sc.name}: warning: target ({tx:g}, {ty:g}) of leaf {leaf} is {d:.6g} from the start, "
                    f"farther than the {r:.6g} its path can reach: no pose touches it",
                    file=sys.stderr,
                )
        sx, sy = sc.start
        if sx in (0, sc.width) or sy in (0, sc.height):
            print(f"{sc.name}: warning: the start point lies on the border (a wall)", file=sys.stderr)
    return status


def cmd_render(args: argparse.Namespace) -> int:
    from treeik import render
    from treeik._atomic import write_atomic
    from treeik.bundled import load_scenario
    from treeik.solution import read_solution

    sc = load_scenario(args.file)
    limbs = []
    if args.solution:
        angles = read_solution(args.solution, sc)
        ev = sc.evaluate(angles, walls=not args.no_walls)
        limbs.append((ev.segments.tolist(), ev.feasible))
    if args.frames:  # an animation of tracked frames (treeik track's output)
        from treeik.frames import read_frames

        text = render.animation(sc, read_frames(args.frames, sc), walls=not args.no_walls)
    else:
        text = render.svg(sc, limbs, walls=not args.no_walls)
    try:
        write_atomic(args.output, text)
    except OSError as e:
        print(f"treeik: {args.output}: cannot write: {e.strerror or e}", file=sys.stderr)
        return EXIT_INPUT
    print(f"wrote {args.output}", file=sys.stderr)
    return EXIT_OK


def _unit(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    return v


def _nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must not be negative")
    return v


def _seed(text: str) -> int:
    v = _nonneg_int(text)
    if v >= 2**64:
        raise argparse.ArgumentTypeError("a seed must be below 2**64")
    return v


def add_engine_options(p: argparse.ArgumentParser) -> None:
    """The parameters every run takes (the same names as the Python API, with dashes)."""
    from treeik import CROSSOVERS, MUTATIONS, OBJECTIVES, PRESETS, SELECTIONS

    g = p.add_argument_group("run parameters (defaults come from the preset)")
    g.add_argument(
        "--preset", choices=[*PRESETS, "seed"], default="fast", help="fast (default) or report (the 2012 report; alias: seed)"
    )
    g.add_argument("--seed", type=_seed, help="64-bit seed (random if omitted; always reported)")
    g.add_argument("--population", type=_nonneg_int, help="population size (seed preset: 500)")
    g.add_argument("--infeasible-share", type=_unit, help="share of places kept for infeasible individuals (0.1)")
    g.add_argument("--mutation", choices=MUTATIONS, help="mutation operator (one-depth)")
    g.add_argument("--mutation-chance", type=_unit, help="mutation chance (0.5)")
    g.add_argument("--mutation-angle", type=_unit, help="mutation angle alpha, degrees (36)")
    g.add_argument("--generations-per-level", type=_nonneg_int, help="one-depth: generations per tree level (100)")
    g.add_argument("--crossover", choices=CROSSOVERS, help="crossover operator (random-child)")
    g.add_argument("--crossover-paths", help="comma-separated subtree paths to cross (default: L,R)")
    g.add_argument("--tournament", type=_nonneg_int, help="tournament (sample) size (20)")
    g.add_argument("--direct-inheritance", type=_unit, help="direct inheritance probability (0.4)")
    g.add_argument("--objective", choices=OBJECTIVES, help="linear or squared distances")
    g.add_argument("--selection", choices=[*SELECTIONS, "seed"], help="survivor selection (idea; alias: seed)")
    g.add_argument("--no-walls", action="store_true", help="do not count the board's borders as obstacles")
    g.add_argument("--threads", type=_nonneg_int, help="worker threads (results do not depend on it)")


def engine_params(args: argparse.Namespace) -> dict[str, object]:
    """Engine keyword arguments from parsed options (only those given)."""
    from treeik.engine import PARAMETERS

    params: dict[str, object] = {}
    for name in PARAMETERS:
        if name == "walls":
            if getattr(args, "no_walls", False):
                params["walls"] = False
            continue
        v = getattr(args, name, None)
        if v is None:
            continue
        if name == "crossover_paths":
            v = [x.strip() for x in str(v).split(",") if x.strip()]
        params[name] = v
    return params


class _Progress:
    """A one-line progress indicator on stderr, only when it is a terminal."""

    def __init__(self, total: int | None, label: str):
        self.on = sys.stderr.isatty()
        self.total = total
        self.label = label

    def update(self, engine: object, stats: object) -> None:
        if not self.on:
            return
        g = stats.generation  # type: ignore[attr-defined]
        best = stats.best_feasible_score  # type: ignore[attr-defined]
        part = f"{g}/{self.total}" if self.total else f"{g}"
        b = "-" if best is None else f"{best:.6g}"
        sys.stderr.write(f"\r{self.label}: generation {part}  best feasible {b}   ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.on:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _summary_line(engine: object, target_distance: float | None = None) -> str:
    e = engine
    st = e.statistics()  # type: ignore[attr-defined]
    bf = "none" if st.best_feasible_score is None else f"{st.best_feasible_score:.6g}"
    tail = ""
    if target_distance is not None:
        tail = ", solved" if e.solved(target_distance) else ", not solved"  # type: ignore[attr-defined]
    return (
        f"{e.scenario.name}: preset {e.preset}, seed {e.seed}: generation {e.generation}, "  # type: ignore[attr-defined]
        f"{e.evaluations} evaluations, {e.seconds:.3f} s; best feasible score {bf}, "  # type: ignore[attr-defined]
        f"max leaf distance {st.best_max_distance:.3g}, best score {st.best_score:.6g} "
        f"({st.best_violations} violations){tail}"
    )


def cmd_run(args: argparse.Namespace) -> int:
    from treeik.engine import Engine
    from treeik.statsio import stats_format, write_stats

    if args.stats:
        stats_format(args.stats)
    if args.resume:
        given = sorted(engine_params(args)) + (["seed"] if args.seed is not None else [])
        if given or args.preset != "fast":
            names = ", ".join("--" + g.replace("_", "-") for g in (given or ["preset"]))
            raise_input(f"run: {names}: a resumed run keeps the parameters of its checkpoint")
        if args.file:
            sc = Scenario.load(args.file)
            engine = Engine.load(args.resume, sc)
        else:
            engine = Engine.load(args.resume)
    else:
        if not args.file:
            raise_input("run: give a scenario FILE (or --resume CHECKPOINT)")
        sc = Scenario.load(args.file)
        engine = Engine(sc, preset=args.preset, seed=args.seed, **engine_params(args))
    if args.generations is None:
        raise_input("run: --generations G is required")
    every = args.checkpoint_every
    progress = _Progress(engine.generation + args.generations, "run")
    try:
        for _ in range(args.generations):
            (st,) = engine.step(1)
            progress.update(engine, st)
            if args.checkpoint and every and engine.generation % every == 0:
                engine.save(args.checkpoint)
                if args.stats:
                    write_stats(args.stats, engine.history, {"seed": engine.seed})
    finally:
        progress.close()
        if args.checkpoint:
            engine.save(args.checkpoint)
        if args.stats:
            write_stats(args.stats, engine.history, {"seed": engine.seed})
    print(_summary_line(engine))
    return EXIT_OK


def cmd_solve(args: argparse.Namespace) -> int:
    import json
    import time

    from treeik._atomic import write_atomic
    from treeik.bundled import DEFAULT_SCENARIO, bundled_path
    from treeik.engine import Engine
    from treeik.statsio import stats_format, write_stats

    if args.stats:
        stats_format(args.stats)
    path = args.file or str(bundled_path(DEFAULT_SCENARIO))
    sc = Scenario.load(path)
    engine = Engine(sc, preset=args.preset, seed=args.seed, **engine_params(args))
    limit = args.max_generations
    deadline = None if args.time_limit is None else time.monotonic() + args.time_limit
    progress = _Progress(limit, "solve")
    try:
        while not engine.solved(args.target_distance):
            if limit is not None and engine.generation >= limit:
                break
            if deadline is not None and time.monotonic() >= deadline:
                break
            (st,) = engine.step(1)
            progress.update(engine, st)
    finally:
        progress.close()
    doc = engine.solution(scenario_name=args.file or f"{DEFAULT_SCENARIO} (bundled)")
    solved = engine.solved(args.target_distance)
    text = json.dumps(doc, indent=2) + "\n"
    if args.output:
        write_atomic(args.output, text)
    if args.stats:
        write_stats(args.stats, engine.history, {"seed": engine.seed})
    if args.json:
        sys.stdout.write(text)
    else:
        print(_summary_line(engine, args.target_distance))
        for e in doc["edges"]:
            print(f"  {e['path']:<8} angle {e['angle']:12.6f}   end ({e['end'][0]:.6f}, {e['end'][1]:.6f})")
        if args.output:
            print(f"wrote {args.output}", file=sys.stderr)
    return EXIT_OK if solved else EXIT_UNSOLVED


def raise_input(message: str) -> None:
    """Stop with a usage error (exit status 2)."""
    from treeik._core import ConfigError

    raise ConfigError(message)


def _positive_float(text: str) -> float:
    v = _unit(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="treeik", description="Inverse kinematics for planar binary-tree limbs.")
    p.add_argument("--version", action="version", version=f"treeik {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    v = sub.add_parser("validate", help="check scenario files and summarise them")
    v.add_argument("files", nargs="+", metavar="FILE")
    v.set_defaults(func=cmd_validate)

    r = sub.add_parser("render", help="draw a scenario (and a solution) as SVG")
    r.add_argument("file", metavar="FILE")
    r.add_argument("--solution", metavar="SOLUTION.json", help="a solution JSON to draw on the board")
    r.add_argument("--frames", metavar="FRAMES.jsonl", help="tracked frames (treeik track -o): write an animated SVG")
    r.add_argument("-o", "--output", required=True, metavar="OUT.svg")
    r.add_argument("--no-walls", action="store_true", help="do not count the board's borders as obstacles")
    r.set_defaults(func=cmd_render)

    run = sub.add_parser("run", help="evolve a fixed number of generations, with statistics and checkpoints")
    run.add_argument("file", nargs="?", metavar="FILE", help="scenario file (optional with --resume)")
    run.add_argument("--generations", type=_nonneg_int, metavar="G", help="generations to run")
    run.add_argument("--stats", metavar="OUT.csv|OUT.jsonl", help="per-generation statistics file")
    run.add_argument("--checkpoint", metavar="FILE", help="write a checkpoint here (at the end and every G)")
    run.add_argument("--checkpoint-every", type=_nonneg_int, metavar="G", help="checkpoint every G generations")
    run.add_argument("--resume", metavar="CHECKPOINT", help="continue a checkpointed run")
    add_engine_options(run)
    run.set_defaults(func=cmd_run)

    so = sub.add_parser("solve", help="run until every leaf touches its target (default: the report example)")
    so.add_argument("file", nargs="?", metavar="FILE", help="scenario file (default: the bundled report example)")
    so.add_argument("--max-generations", type=_nonneg_int, default=2000, metavar="G", help="stop after G generations (2000)")
    so.add_argument("--time-limit", type=_positive_float, default=None, metavar="S", help="seconds")
    so.add_argument(
        "--target-distance",
        type=_positive_float,
        default=1e-6,
        metavar="D",
        help="solved when every leaf is within D of its target (1e-6)",
    )
    so.add_argument("--json", action="store_true", help="print the solution JSON instead of a summary")
    so.add_argument("-o", "--output", metavar="OUT.json", help="write the solution JSON here")
    so.add_argument("--stats", metavar="OUT.csv|OUT.jsonl", help="per-generation statistics file")
    add_engine_options(so)
    so.set_defaults(func=cmd_solve)

    from treeik import bench, generate, track
    from treeik.gui import add_parser as add_gui_parser

    generate.add_parser(sub)
    bench.add_parser(sub)
    track.add_parser(sub)
    add_gui_parser(sub)

    from treeik.sweep import report, runner

    runner.add_parser(sub)
    report.add_parser(sub)
    return p


def _version() -> str:
    from treeik import __version__

    return __version__


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``treeik`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except TreeikError as e:
        print(f"treeik: {e}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("treeik: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except OSError as e:  # an output (or input) file that cannot be written or read
        where = f"{e.filename}: " if e.filename else ""
        print(f"treeik: {where}{e.strerror or e}", file=sys.stderr)
        return EXIT_INPUT


if __name__ == "__main__":
    sys.exit(main())

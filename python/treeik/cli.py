"""The ``treeik`` command line.

Exit status: 0 success, 1 a run ended without meeting its goal, 2 bad input
(a malformed file, an unknown option value), 3 a Python strategy's own code failed
(``solve --strategy``), 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from treeik import _args, driver, schema
from treeik._args import EXIT_INPUT as EXIT_INPUT  # the exit statuses, re-exported: treeik.cli.EXIT_*
from treeik._args import EXIT_OK as EXIT_OK
from treeik._args import EXIT_STRATEGY as EXIT_STRATEGY
from treeik._args import EXIT_UNSOLVED as EXIT_UNSOLVED
from treeik._core import Scenario, TreeikError
from treeik._files import check_outputs, cut, for_terminal
from treeik._options import add_engine_options, engine_params, preset_in, show_default
from treeik.strategy_errors import StrategyFailed


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own errors also exit 2, without a traceback
        if message.startswith("unrecognized arguments"):
            import difflib

            flags = [p.flag for p in schema.parameters()]
            near = [m for w in message.split()[2:] for m in difflib.get_close_matches(w, flags, n=1)]
            if near:
                message += f" (did you mean {', '.join(near)}? the run parameters are: {', '.join(flags)})"
        # the reason first, then this (sub)command's own usage: a long usage must not bury the reason
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        self.print_usage(sys.stderr)
        self.exit(EXIT_INPUT, f"({self.prog} --help describes every option)\n")


class NextStep(KeyboardInterrupt):
    """Ctrl+C, with the sentence that tells the user what to do next (``main`` prints it)."""

    def __init__(self, next_step: str) -> None:
        super().__init__(next_step)
        self.next_step = next_step


#: Warnings of one kind ``validate`` prints for a file; the rest are counted in one more line.
MAX_WARNINGS = 20


def _summary(sc: Scenario) -> str:
    edges = sc.edges
    free = sum(e.free for e in edges)
    return (
        f"{for_terminal(sc.name)}: ok: {sc.dof} edges, {len(sc.leaves)} leaves, depth {sc.depth}, "
        f"{len(sc.obstacles)} obstacles, {free} free and {len(edges) - free} limited joints, "
        f"board {sc.width:g} x {sc.height:g}"
    )


def cmd_validate(args: argparse.Namespace) -> int:
    status = EXIT_OK
    from treeik.bundled import load_scenario

    for f in args.files:
        try:
            sc = load_scenario(f)
        except TreeikError as e:
            print(f"treeik: {for_terminal(str(e))}", file=sys.stderr)
            status = EXIT_INPUT
            continue
        print(_summary(sc))
        reach = sc.reach
        far = 0
        for leaf, (tx, ty), r in zip(sc.leaves, sc.targets, reach, strict=True):
            d = ((tx - sc.start[0]) ** 2 + (ty - sc.start[1]) ** 2) ** 0.5
            if d > r + 1e-9:
                far += 1
                if far <= MAX_WARNINGS:
                    print(
                        f"{for_terminal(sc.name)}: warning: target ({tx:g}, {ty:g}) of leaf {cut(leaf)} is {d:.6g} "
                        f"from the start, farther than the {r:.6g} its path can reach: no pose touches it",
                        file=sys.stderr,
                    )
        if far > MAX_WARNINGS:
            print(
                f"{for_terminal(sc.name)}: warning: and {far - MAX_WARNINGS} more targets out of reach "
                f"({far} of {len(sc.leaves)} in all)",
                file=sys.stderr,
            )
        sx, sy = sc.start
        if sx in (0, sc.width) or sy in (0, sc.height):
            print(f"{for_terminal(sc.name)}: warning: the start point lies on the border (a wall)", file=sys.stderr)
    return status


def cmd_render(args: argparse.Namespace) -> int:
    from treeik import render
    from treeik._atomic import write_atomic, write_atomic_with
    from treeik._core import DocumentError
    from treeik.bundled import load_scenario
    from treeik.solution import read_solution

    if args.frames and args.solution:
        raise_input("render: --animation draws tracked frames and --solution one pose: give one of them")
    check_outputs([args.output], inputs=[args.file, args.solution, args.frames])
    sc = load_scenario(args.file)
    limbs = []
    if args.solution:
        angles = read_solution(args.solution, sc)
        ev = sc.evaluate(angles, walls=not args.no_walls)
        limbs.append((ev.segments.tolist(), ev.feasible))
    try:
        if args.frames:  # an animation of tracked frames (treeik track's output), read and written as it goes
            from treeik.frames import iter_frames

            rows = (row for _, row in iter_frames(args.frames, sc))
            write_atomic_with(args.output, lambda f: render.write_animation(f, sc, rows, walls=not args.no_walls))
        else:
            write_atomic(args.output, render.svg(sc, limbs, walls=not args.no_walls))
    except ValueError as e:
        if isinstance(e, TreeikError):
            raise
        raise DocumentError(f"{args.frames or args.solution}: {e}") from None
    except OSError as e:
        print(f"treeik: {for_terminal(str(args.output))}: cannot write: {e.strerror or e}", file=sys.stderr)
        return EXIT_INPUT
    print(f"wrote {for_terminal(str(args.output))}", file=sys.stderr)
    return EXIT_OK


def _summary_line(engine: Any, target_distance: float | None = None) -> str:
    e = engine
    st = e.history[-1]  # the current population's (a cancel may have left its originality NaN: unused here)
    bf = "none" if st.best_feasible_score is None else f"{st.best_feasible_score:.6g}"
    tail = ""
    if target_distance is not None:
        tail = ", solved" if e.solved(target_distance) else ", not solved"
    return (
        f"{for_terminal(e.scenario.name)}: preset {e.preset}, seed {e.seed}: generation {e.generation}, "
        f"{e.evaluations} evaluations, {e.seconds:.3f} s; best feasible score {bf}, "
        f"max leaf distance {st.best_max_distance:.3g}, best score {st.best_score:.6g} "
        f"({st.best_violations} violations){tail}"
    )


def cmd_run(args: argparse.Namespace) -> int:
    from treeik.engine import Engine

    if args.resume:
        given = sorted(engine_params(args)) + (["seed"] if args.seed is not None else [])
        if given or args.preset != schema.DEFAULT_PRESET:
            names = ", ".join("--" + g.replace("_", "-") for g in (given or ["preset"]))
            raise_input(f"run: {names}: a resumed run keeps the parameters of its checkpoint")
    elif not args.file:
        raise_input("run: give a scenario FILE (or --resume CHECKPOINT)")
    if args.stats:
        driver.StatisticsFile(args.stats)  # a bad extension is refused before the checkpoint is read
    import time

    t0 = time.perf_counter()  # the time limit counts the construction too
    interrupted: driver.Interrupted | None = None
    from treeik.bundled import load_scenario

    if args.resume:
        on = load_scenario(args.file) if args.file else None
        try:  # the checkpoint's load (seconds for a huge population) stops at Ctrl+C and at the time limit
            loaded = driver.build(
                lambda cancel: Engine.load(args.resume, on, cancel=cancel), time_limit=args.time_limit, started=t0
            )
        except driver.Interrupted as e:
            if e.engine is None:
                _load_cut(args.resume, "interrupted")
                raise KeyboardInterrupt from None
            loaded, interrupted = e.engine, e  # loaded in full just before: ends at once, as below
        if loaded is None:
            _load_cut(args.resume, "the time limit was reached")
            return EXIT_OK
        engine = loaded
        _resume_outputs(args, engine)
    else:
        sc = load_scenario(args.file)
        if args.checkpoint or args.stats:
            check_outputs([args.checkpoint, args.stats], inputs=[args.file])  # before a long construction
            _refuse_overwrite(args)
        try:
            engine = driver.build(
                lambda cancel: Engine(sc, preset=args.preset, seed=args.seed, cancel=cancel, **engine_params(args)),
                time_limit=args.time_limit,
                started=t0,
            )
        except driver.Interrupted as e:  # Ctrl+C during the construction: the checkpoint still holds what was drawn
            engine, interrupted = e.engine, e
    _run_outputs(args, engine)
    observers: list[Any] = []
    if args.checkpoint:
        observers.append(driver.Checkpoints(args.checkpoint, args.checkpoint_every))
    if args.stats:
        observers.append(driver.StatisticsFile(args.stats, args.checkpoint_every if args.checkpoint else None))
    total = engine.generation + args.generations
    stop = driver.Stop(max_generations=total, time_limit=args.time_limit)
    observers = [driver.Progress("run", total), *observers]
    try:
        if interrupted is not None:
            driver.run(engine, stop, observers, interrupted.token)  # ends at once: the observers write their files
            raise KeyboardInterrupt
        driver.run(engine, stop, observers, started=t0)
    except KeyboardInterrupt:
        raise NextStep(_run_next_step(args, engine, total)) from None
    print(_summary_line(engine))
    return EXIT_OK


def _run_next_step(args: argparse.Namespace, engine: Any, total: int) -> str:
    """What an interrupted ``run`` says: where its checkpoint is and the command that resumes it."""
    import shlex

    if not args.checkpoint:
        return f"stopped at generation {engine.generation}; no checkpoint was written (--checkpoint FILE keeps one)"
    left = max(total - engine.generation, 1)
    cmd = f"treeik run --resume {shlex.quote(for_terminal(args.checkpoint))} --generations {left}"
    return f"checkpoint of generation {engine.generation} written to {for_terminal(args.checkpoint)}; resume with: {cmd}"


def _refuse_overwrite(args: argparse.Namespace) -> None:
    """A new run does not silently replace the files of an earlier one: ``--force`` or ``--resume``."""
    import os
    import shlex

    if args.force:
        return
    files = ((args.checkpoint, "checkpoint"), (args.stats, "statistics file"))
    taken = [(f, what) for f, what in files if f and os.path.isfile(f)]
    if not taken:
        return
    names = " and ".join(f"{for_terminal(f)} (the {what} of an earlier run)" for f, what in taken)
    resume = ""
    if args.checkpoint and os.path.isfile(args.checkpoint):
        n = args.generations if args.generations is not None else "G"
        resume = f"to continue that run: treeik run --resume {shlex.quote(for_terminal(args.checkpoint))} --generations {n}; "
    exist = "exist" if len(taken) > 1 else "exists"
    raise_input(f"run: {names} already {exist}; {resume}to start over and replace it, add --force")


def _load_cut(checkpoint: str, why: str) -> None:
    """Say that a checkpoint's load was cut short: nothing new was computed and nothing written."""
    name = for_terminal(checkpoint)
    print(f"run: {why} while {name} was loaded; nothing new was computed, {name} is left as it was", file=sys.stderr)


def _resume_outputs(args: argparse.Namespace, engine: Any) -> None:
    """A resumed run goes on writing the checkpoint and statistics files it was started with, unless
    told otherwise (``--checkpoint``/``--stats`` elsewhere, ``--no-checkpoint``, ``--no-stats``)."""
    from treeik import _runfiles

    files = engine.run_files
    kept = []
    if args.checkpoint is None and not args.no_checkpoint and _runfiles.wrote_checkpoint(files):
        args.checkpoint = args.resume
        kept.append(f"checkpoint {args.checkpoint}")
    if args.checkpoint_every is None:
        args.checkpoint_every = _runfiles.checkpoint_every(files)
    if args.stats is None and not args.no_stats and _runfiles.stats_path(files):
        remembered = _runfiles.stats_path(files)
        assert remembered is not None
        why = _runfiles.refuse_stats(remembered, args.resume)
        if why:
            raise_input(
                f"run: {args.resume}: the checkpoint names the statistics file {cut(remembered, 200)}, {why}; "
                "a resume writes only beside its checkpoint: give --stats FILE or --no-stats"
            )
        args.stats = remembered
        kept.append(f"statistics {args.stats}")
    if kept:
        print(f"run: resumed; writing {' and '.join(map(for_terminal, kept))} as the run did", file=sys.stderr)


def _run_outputs(args: argparse.Namespace, engine: Any) -> None:
    """Check the run's outputs before any generation, and remember them in its checkpoints."""
    import os

    from treeik.statsio import stats_format

    if args.stats:
        stats_format(args.stats)
    check_outputs([args.checkpoint, args.stats], inputs=[args.file])
    if args.checkpoint:
        engine.run_files = {
            "checkpoint": True,
            "checkpoint_every": args.checkpoint_every,
            "stats": os.path.abspath(args.stats) if args.stats else None,
        }


def _solve_engine(args: argparse.Namespace, sc: Scenario, cancel: Any = None, deadline: float | None = None) -> Any:
    """The engine ``treeik solve`` runs: the preset's (treeik.Engine, looking at ``cancel`` while it
    draws its initial population), or a Python strategy's."""
    from treeik.engine import Engine

    if not args.strategy:
        return Engine(sc, preset=args.preset, seed=args.seed, cancel=cancel, **engine_params(args))
    from treeik.strategy import build_engine

    kept = {"objective", "walls"}
    other = [n for n in engine_params(args) if n not in kept] + (["preset"] if args.preset != schema.DEFAULT_PRESET else [])
    if other:
        raise_input(f"solve: {', '.join('--' + n.replace('_', '-') for n in other)}: does not apply to a Python strategy")
    chosen = {k: v for k, v in engine_params(args).items() if k in kept}
    return build_engine(args.strategy, sc, seed=args.seed, params=chosen, cancel=cancel, deadline=deadline)


def cmd_solve(args: argparse.Namespace) -> int:
    import time

    from treeik._atomic import write_atomic
    from treeik.bundled import DEFAULT_SCENARIO, load_scenario
    from treeik.engine import solution_parts

    observers: list[Any] = [driver.Progress("solve", args.max_generations)]
    if args.stats:
        observers.append(driver.StatisticsFile(args.stats))
    check_outputs([args.output, args.stats], inputs=[args.file])
    sc = load_scenario(args.file or DEFAULT_SCENARIO)
    stop = driver.Stop(
        max_generations=args.max_generations,
        max_evaluations=args.max_evaluations,
        time_limit=args.time_limit,
        target_distance=args.target_distance,
    )
    t0 = time.perf_counter()  # the time limit counts the construction (the initial population) too
    outcome = None
    engine: Any = None
    try:
        try:
            deadline = None if args.time_limit is None else t0 + args.time_limit
            engine = driver.build(lambda c: _solve_engine(args, sc, c, deadline), time_limit=args.time_limit, started=t0)
        except driver.Interrupted as e:  # Ctrl+C while the initial population was drawn: keep what was drawn
            engine = e.engine
            driver.run(engine, stop, observers, e.token)  # ends at once (cancelled): the observers write their files
            raise
        outcome = driver.run(engine, stop, observers, started=t0)
    except KeyboardInterrupt:  # Ctrl+C: the best pose so far is still written, then exit 130
        if engine is None:
            raise
    except StrategyFailed as e:  # the user's strategy raised: its best pose so far is still written
        if engine is not None and args.output:
            with driver.deferred_interrupt():
                write_atomic(args.output, solution_parts(engine).text())
            e.line += f"; the best pose so far (generation {engine.generation}) is written to {for_terminal(args.output)}"
        raise
    with driver.deferred_interrupt():  # a second Ctrl+C waits until the best pose is written or printed
        solution = solution_parts(engine)
        text = solution.text()
        if args.output:
            write_atomic(args.output, text)
            print(f"wrote {for_terminal(str(args.output))}", file=sys.stderr)
        if outcome is None:  # interrupted: the best pose so far is not lost
            if not args.output:
                _print_solution(args, engine, solution, text)
            kept = f"written to {for_terminal(args.output)}" if args.output else "printed above"
            raise NextStep(f"the best pose so far (generation {engine.generation}) is {kept}")
    _print_solution(args, engine, solution, text)
    return EXIT_OK if outcome.solved else EXIT_UNSOLVED


def _print_solution(args: argparse.Namespace, engine: Any, solution: Any, text: str) -> None:
    """``solve``'s answer on stdout: the solution JSON (``--json``) or a summary and the joint angles."""
    if args.json:
        sys.stdout.write(text)
    else:
        print(_summary_line(engine, args.target_distance))
        for e in solution.document()["edges"]:
            print(f"  {e['path']:<8} angle {e['angle']:12.6f}   end ({e['end'][0]:.6f}, {e['end'][1]:.6f})")


def cmd_config(args: argparse.Namespace) -> int:
    """``treeik config``: the parameter table, or the full checked configuration of a preset with overrides."""
    import json

    params = engine_params(args)
    if args.json or params:
        cfg = schema.check(args.preset, params)
        print(json.dumps(cfg, indent=2))
        return EXIT_OK
    preset = schema.preset_name(args.preset)
    for p in schema.parameters():
        bounds = f" {p.bounds_text()}" if p.bounds_text() else ""
        choices = f" {{{','.join(p.choices)}}}" if p.choices else ""
        print(f"{p.flag:<24} {show_default(p.default(preset)):<16} {p.type}{bounds}{choices}: {p.help}")
    return EXIT_OK


def raise_input(message: str) -> None:
    """Stop with a usage error (exit status 2)."""
    from treeik._core import ConfigError

    raise ConfigError(message)


def build_parser(preset: str = schema.DEFAULT_PRESET) -> argparse.ArgumentParser:
    """The ``treeik`` parser; the run parameters' help shows ``preset``'s defaults."""
    p = _Parser(prog="treeik", description="Inverse kinematics for planar binary-tree limbs.")
    p.add_argument("--version", action="version", version=f"treeik {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    v = sub.add_parser("validate", help="check scenario files and summarise them")
    v.add_argument("files", nargs="+", metavar="FILE", help="scenario files or bundled scenario names")
    v.set_defaults(func=cmd_validate)

    r = sub.add_parser("render", help="draw a scenario (and a solution) as SVG")
    r.add_argument("file", metavar="FILE", help="scenario file or bundled scenario name")
    r.add_argument("--solution", metavar="SOLUTION.json", help="a solution JSON to draw on the board")
    r.add_argument(
        "--animation",
        "--frames",  # its older spelling (--frames is a count in treeik track)
        dest="frames",
        metavar="FRAMES.jsonl",
        help="tracked frames (treeik track -o): write an animated SVG (older spelling: --frames)",
    )
    r.add_argument("-o", "--output", required=True, metavar="OUT.svg")
    r.add_argument("--no-walls", action="store_true", help="do not count the board's borders as obstacles")
    r.set_defaults(func=cmd_render)

    run = sub.add_parser("run", help="evolve a fixed number of generations, with statistics and checkpoints")
    run.add_argument("file", nargs="?", metavar="FILE", help="scenario file or bundled name (optional with --resume)")
    run.add_argument("--generations", type=_args.nonneg_int, required=True, metavar="G", help="generations to run (required)")
    run.add_argument("--force", action="store_true", help="replace an existing --checkpoint or --stats file")
    run.add_argument("--stats", metavar="OUT.csv|OUT.jsonl", help="per-generation statistics file")
    run.add_argument("--checkpoint", metavar="FILE", help="write a checkpoint here (at the end and every G)")
    run.add_argument("--checkpoint-every", type=_args.nonneg_int, metavar="G", help="checkpoint every G generations")
    run.add_argument("--resume", metavar="CHECKPOINT", help="continue a checkpointed run (writing its files again)")
    run.add_argument("--no-checkpoint", action="store_true", help="with --resume: do not write the checkpoint")
    run.add_argument("--no-stats", action="store_true", help="with --resume: do not write the statistics file")
    run.add_argument(
        "--time-limit",
        type=_args.positive_float,
        default=None,
        metavar="S",
        help="stop after S seconds (the checkpoint then resumes from the generation reached)",
    )
    add_engine_options(run, preset)
    run.set_defaults(func=cmd_run)

    so = sub.add_parser("solve", help="run until every leaf touches its target (default: the report example)")
    so.add_argument("file", nargs="?", metavar="FILE", help="scenario file or bundled name (default: the bundled report example)")
    so.add_argument(
        "--max-generations",
        "--generations",  # run's spelling, same meaning: the generations this command runs at most
        dest="max_generations",
        type=_args.nonneg_int,
        default=2000,
        metavar="G",
        help="stop after G generations (2000; --generations is the same option)",
    )
    so.add_argument("--max-evaluations", type=_args.nonneg_int, default=None, metavar="E", help="stop after E evaluations")
    so.add_argument("--time-limit", type=_args.positive_float, default=None, metavar="S", help="stop after S seconds")
    so.add_argument(
        "--target-distance",
        type=_args.positive_float,
        default=1e-6,
        metavar="D",
        help="solved when every leaf is within D of its target (1e-6)",
    )
    so.add_argument("--json", action="store_true", help="print the solution JSON instead of a summary")
    so.add_argument("-o", "--output", metavar="OUT.json", help="write the solution JSON here")
    so.add_argument("--stats", metavar="OUT.csv|OUT.jsonl", help="per-generation statistics file")
    so.add_argument(
        "--strategy",
        metavar="MODULE:CLASS",
        help="run a strategy written in Python (MODULE:CLASS or FILE.py:CLASS, see docs/extending.md) instead of a preset",
    )
    so.add_argument(
        "--debug", action="store_true", help="when a Python strategy fails, also print its full traceback (or TREEIK_DEBUG=1)"
    )
    add_engine_options(so, preset)
    so.set_defaults(func=cmd_solve)

    c = sub.add_parser("config", help="show the run parameters, or the full configuration a preset and options give")
    c.add_argument("--json", action="store_true", help="print the full checked configuration as JSON")
    add_engine_options(c, preset)
    c.set_defaults(func=cmd_config)

    from treeik import bench, generate, track
    from treeik.gui import add_parser as add_gui_parser

    generate.add_parser(sub)
    bench.add_parser(sub)
    track.add_parser(sub)
    add_gui_parser(sub)
    from treeik.suite.cli import add_parser as add_suite_parser

    add_suite_parser(sub)

    from treeik.sweep import report, runner

    runner.add_parser(sub)
    report.add_parser(sub)
    p.set_defaults(_subcommands=sub.choices)
    return p


def _version() -> str:
    from treeik import __version__

    return __version__


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``treeik`` command."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(preset_in(argv))
    args, extra = parser.parse_known_args(argv)
    if extra:  # refused by the subcommand's parser, so that its own usage is shown
        args._subcommands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        return int(args.func(args))
    except TreeikError as e:
        print(f"treeik: {for_terminal(str(e))}", file=sys.stderr)
        return EXIT_INPUT
    except StrategyFailed as e:  # one located line; the traceback with --debug or TREEIK_DEBUG=1
        from treeik.strategy_errors import debug_wanted, traceback_text

        if e.error is not None and debug_wanted(getattr(args, "debug", False)):
            sys.stderr.write(traceback_text(e.error))
        print(f"treeik: {for_terminal(e.line)}", file=sys.stderr)
        return EXIT_STRATEGY
    except KeyboardInterrupt as e:
        step = getattr(e, "next_step", None)
        print(f"treeik: interrupted{'; ' + step if step else ''}", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except OSError as e:  # an output (or input) file that cannot be written or read
        where = f"{e.filename}: " if e.filename else ""
        print(f"treeik: {for_terminal(where + str(e.strerror or e))}", file=sys.stderr)
        return EXIT_INPUT


if __name__ == "__main__":
    sys.exit(main())

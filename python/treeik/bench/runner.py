"""Runs every solver on every benchmark scenario and seed, in one process, and times each solve."""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from treeik import schema
from treeik._core import PRESETS, Scenario, TreeikError
from treeik._files import for_terminal
from treeik.bench.baselines import TARGET_DISTANCE, Outcome
from treeik.bench.common import BenchError as BenchError  # re-exported: runner.BenchError
from treeik.bench.common import environment
from treeik.bench.suite import Case, full_suite, quick_suite

#: The generic optimisers treeik's presets are compared with.
BASELINES = ("cma-es", "de")

#: Solver names, in table order: every preset of the core's registry, then the baselines.
SOLVERS = (*PRESETS, *BASELINES)

#: A solver: (scenario, seed, evaluation budget, seconds allowed) -> outcome.
Solver = Callable[[Scenario, int, int, float], Outcome]


@dataclass
class Record:
    """One run: a solver on a scenario with a seed."""

    case: str
    solver: str
    seed: int
    solvable: bool
    edges: int
    obstacles: int
    budget: int
    solved: bool
    seconds: float
    evaluations: int
    best_score: float | None
    best_max_distance: float | None
    reference_score: float | None
    note: str = ""


def engine_solver(preset: str, factory: Callable[..., Any] | None = None) -> Solver:
    """A solver that builds ``factory(scenario, preset=preset, seed=seed)`` (``treeik.Engine`` by
    default) and steps it one generation at a time until it is solved or the budget is spent.

    Success is checked independently of the engine: the best feasible pose is
    evaluated again and must have every leaf within 1e-6 and no violations.
    """
    if factory is None:
        import treeik

        factory = getattr(treeik, "Engine", None)
        if factory is None:
            raise BenchError("treeik.Engine is not available in this build; run only --solvers cma-es,de")

    def run(scenario: Scenario, seed: int, budget: int, max_seconds: float) -> Outcome:
        from treeik.driver import Stop
        from treeik.driver import run as drive

        t0 = time.perf_counter()
        engine = factory(scenario, preset=preset, seed=seed)
        stop = Stop(max_evaluations=budget, time_limit=max_seconds, target_distance=TARGET_DISTANCE)
        outcome = drive(engine, stop, started=t0)
        solved, elapsed = outcome.solved, time.perf_counter() - t0
        evaluations = int(engine.evaluations)
        best = engine.best_feasible
        score = max_distance = None
        note = f"{engine.generation} generations"
        if best is not None:
            try:
                ev = scenario.evaluate([float(a) for a in best.angles], objective="squared")
            except TreeikError as e:
                note += f"; best feasible pose refused: {e}"
                solved = False
            else:
                score, max_distance = float(ev.score), float(ev.max_distance)
                if solved and not (ev.feasible and ev.max_distance <= TARGET_DISTANCE):
                    note += "; engine claimed success but the pose does not pass the check"
                    solved = False
        elif solved:
            note += "; engine claimed success without a feasible pose"
            solved = False
        return Outcome(bool(solved), elapsed, evaluations, score, max_distance, note)

    return run


def solvers(names: Sequence[str], engine_factory: Callable[..., Any] | None = None) -> dict[str, Solver]:
    """The named solvers (from ``SOLVERS``)."""
    out: dict[str, Solver] = {}
    for name in names:
        if name in schema.preset_choices():  # a preset (or an older name of one), run by treeik.Engine
            out[name] = engine_solver(name, engine_factory)
        elif name in BASELINES:
            try:
                if name == "cma-es":
                    import cma  # noqa: F401
                else:
                    import scipy.optimize  # noqa: F401
            except ImportError as e:
                raise BenchError(f"solver {name} needs {e.name}: pip install 'treeik[bench]'") from None
            from treeik.bench import baselines

            out[name] = baselines.cma_es if name == "cma-es" else baselines.differential_evolution
        else:
            raise BenchError(f"unknown solver {name!r}; choose from {', '.join(SOLVERS)}")
    return out


def run(
    cases: Sequence[Case],
    seeds: int,
    chosen: dict[str, Solver],
    *,
    max_seconds: float = 30.0,
    progress: Callable[[str], None] | None = None,
) -> list[Record]:
    """Run every solver on every case for seeds 0..seeds-1.

    A generated case makes a new scenario per seed (the generator's seed is the
    run's seed); each solver gets the same scenario, seed and evaluation budget.
    """
    records: list[Record] = []
    with _one_blas_thread():
        _run(cases, seeds, chosen, max_seconds, progress, records)
    return records


def _one_blas_thread() -> Any:
    """Limit BLAS to one thread: pycma's small eigendecompositions are many times slower when
    OpenBLAS threads compete with each other and the engine's threads on a small machine."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def _run(
    cases: Sequence[Case],
    seeds: int,
    chosen: dict[str, Solver],
    max_seconds: float,
    progress: Callable[[str], None] | None,
    records: list[Record],
) -> None:
    for case in cases:
        for seed in range(seeds):
            scenario, reference = case.scenario(seed)
            for name, solve in chosen.items():
                out = solve(scenario, seed, case.budget, max_seconds)
                records.append(
                    Record(
                        case.name,
                        name,
                        seed,
                        case.solvable,
                        scenario.dof,
                        len(scenario.obstacles),
                        case.budget,
                        out.solved,
                        out.seconds,
                        out.evaluations,
                        out.best_score,
                        out.best_max_distance,
                        reference,
                        out.note,
                    )
                )
        if progress is not None:
            mine = [r for r in records if r.case == case.name]
            parts = [
                f"{n} {sum(r.solved for r in mine if r.solver == n)}/{seeds}"
                + f" {sum(r.seconds for r in mine if r.solver == n):.1f}s"
                for n in chosen
            ]
            progress(f"{case.name}: " + ", ".join(parts))


def command(args: argparse.Namespace) -> str:
    """The ``treeik bench`` command line that reproduces this run."""
    parts = ["treeik", "bench"]
    if args.quick:
        parts.append("--quick")
    parts += ["--seeds", str(args.seeds)]
    if args.solvers != ",".join(SOLVERS):
        parts += ["--solvers", args.solvers]
    if args.only:
        parts += ["--only", args.only]
    if args.max_seconds != DEFAULT_MAX_SECONDS:
        parts += ["--max-seconds", f"{args.max_seconds:g}"]
    parts += ["--out", str(args.out), "--plot", str(args.plot)]
    if args.raw:
        parts += ["--raw", str(args.raw)]
    return " ".join(shlex.quote(p) for p in parts)


DEFAULT_MAX_SECONDS = 30.0


def default_outputs(out: str | None, plot: str | None) -> tuple[str, str]:
    """Where the Markdown and the plot go: as given, else a new ``bench-DATE-TIME/`` folder (never the tracked
    docs/ unless ``--out`` names them); the plot defaults to ``bench.png`` beside the Markdown."""
    from treeik._files import markdown_output

    out = str(markdown_output(out, "bench"))  # --out: a folder, as in sweep (a .md file: the older spelling)
    if plot is None:
        plot = str(Path(out).with_name("bench.png"))
    return out, plot


def cmd_bench(args: argparse.Namespace, engine_factory: Callable[..., Any] | None = None) -> int:
    """Run ``treeik bench``: all runs, then the Markdown section, the plot and (optionally) raw JSON."""
    from treeik.bench import report, scaling

    if getattr(args, "scaling", False):
        return scaling.cmd_scaling(args)
    if getattr(args, "suite", None) or getattr(args, "compare", None):
        from treeik.suite import bench as suite_bench

        return suite_bench.cmd_compare(args) if args.compare else suite_bench.cmd_suite(args)

    if args.seeds is None:
        args.seeds = 2 if args.quick else 20
    if args.seeds < 1:
        raise BenchError("--seeds must be at least 1")
    if not (args.max_seconds > 0 and math.isfinite(args.max_seconds)):
        raise BenchError("--max-seconds must be a positive number")
    names = [n.strip() for n in args.solvers.split(",") if n.strip()]
    if not names:
        raise BenchError("--solvers names no solver")
    chosen = solvers(names, engine_factory)
    cases = quick_suite() if args.quick else full_suite()
    if args.only:
        cases = [c for c in cases if args.only in c.name]
        if not cases:
            raise BenchError(f"--only {args.only!r} matches no benchmark scenario")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise BenchError("the plot needs matplotlib: pip install 'treeik[bench]'") from None

    from treeik._files import check_outputs

    args.out, args.plot = default_outputs(args.out, args.plot)
    check_outputs([args.out, args.plot, args.raw])
    report.section_file_text(args.out)  # an existing --out it cannot update is refused before the runs
    t0 = time.perf_counter()
    records = run(cases, args.seeds, chosen, max_seconds=args.max_seconds, progress=lambda s: print(s, file=sys.stderr))
    wall = time.perf_counter() - t0
    if args.raw:
        from treeik._atomic import write_atomic

        write_atomic(args.raw, json.dumps([asdict(r) for r in records], indent=1) + "\n")
        print(f"wrote {for_terminal(str(args.raw))}", file=sys.stderr)
    report.plot(records, args.plot)
    print(f"wrote {for_terminal(str(args.plot))}", file=sys.stderr)
    section = report.markdown(
        records,
        cases,
        command=command(args),
        environment=environment(),
        wall_seconds=wall,
        plot=os.path.relpath(args.plot, Path(args.out).parent or "."),
    )
    report.write_section(args.out, section)
    print(f"wrote {for_terminal(str(args.out))} (section '{report.HEADING}') in {wall:.0f} s", file=sys.stderr)
    return 0


def add_parser(sub: Any) -> None:
    """Register the ``bench`` subcommand on the CLI's subparsers."""
    b = sub.add_parser(
        "bench",
        help="compare the presets with CMA-ES and differential evolution",
        description="Run treeik's presets, CMA-ES and differential evolution side by side on the bundled and "
        "generated scenarios; write a Markdown section (tables and the command) and a plot.",
    )
    b.add_argument("--quick", action="store_true", help="a few small scenarios, small budgets, 2 seeds")
    b.add_argument("--seeds", type=int, metavar="N", help="runs per scenario and solver, seeds 0..N-1 (default 20)")
    b.add_argument(
        "--solvers",
        default=",".join(SOLVERS),
        metavar="LIST",
        help=f"comma-separated solvers (default {','.join(SOLVERS)})",
    )
    b.add_argument("--only", metavar="TEXT", help="only the scenarios whose name contains TEXT")
    b.add_argument(
        "--max-seconds",
        type=float,
        default=DEFAULT_MAX_SECONDS,
        metavar="S",
        help=f"stop a run after S seconds even within its budget (default {DEFAULT_MAX_SECONDS:g})",
    )
    b.add_argument(
        "--out",
        metavar="DIR",
        help="folder whose performance.md gets the 'Solver comparison' section (made if new; default: a new "
        "folder bench-DATE-TIME/); a FILE.md is written itself (the older spelling; the project's page is docs/performance.md)",
    )
    b.add_argument("--plot", metavar="FILE.png", help="plot of success against time (default: bench.png beside --out)")
    b.add_argument("--raw", metavar="FILE.json", help="also write every run as JSON")
    from treeik.bench import scaling

    scaling.add_arguments(b)
    from treeik.suite.bench import add_arguments as add_suite_arguments

    add_suite_arguments(b)
    b.set_defaults(func=cmd_bench)

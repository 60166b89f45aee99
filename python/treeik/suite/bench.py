"""``treeik bench --suite NAME --solver SPEC``: any solver on the frozen suite under the TRAC-IK-style
protocol (an evaluation budget, a time limit, failures timed at their whole run), every run a row of a
sweep-style results folder (``runs.jsonl``), then the standard report (``treeik.suite.report``); and
``treeik bench --compare A B``, two results folders side by side.

Runs are in-process and one at a time by default, so times are one thread's with engine construction
included; ``--workers N`` runs them on N local processes and ``--scheduler ADDR`` on the Dask cluster at
ADDR (the sweep's own execution path), which share the cores and so measure slower times.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from treeik._core import ConfigError, TreeikError
from treeik._files import for_terminal
from treeik.suite.classes import INSTANCES, SUITES, SuiteError, find_class, instances

#: The protocol's defaults: evaluations and seconds per run.
DEFAULT_BUDGET = 200_000
DEFAULT_TIME_LIMIT = 1.0


def run_id(solver: str, instance: str, seed: int) -> str:
    """A row's id: solver, instance and run seed, safe as a file name."""
    return re.sub(r"[^A-Za-z0-9_.+-]", "_", f"{solver}~{instance}~{seed}")


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task (solver, instance, run seed, budget, time limit) and return its row. Importable by worker
    processes and Dask workers; the instance is rebuilt from its class and seed there (not timed)."""
    from treeik.suite.solvers import run_one, solver

    cls = find_class(task["class"], task["suite"])
    scenario, _ = cls.scenario(task["instance_seed"])
    solve = solver(task["solver"])
    result = run_one(task["solver"], solve, scenario, task["seed"], task["budget"], task["time_limit"])
    from treeik.suite.report import tol_key

    return {
        **task,
        "edges": scenario.dof,
        "obstacles": len(scenario.obstacles),
        "evaluations": result.evaluations,
        "seconds": result.seconds,
        "reached": {tol_key(t): [e, s] for t, (e, s) in sorted(result.reached.items(), reverse=True)},
        "best_score": result.best_score,
        "best_max_distance": result.best_max_distance,
        "note": result.note,
        "worker": f"{os.uname().nodename}:{os.getpid()}" if hasattr(os, "uname") else str(os.getpid()),
    }


def tasks(args: argparse.Namespace, specs: Sequence[str]) -> list[dict[str, Any]]:
    """Every (solver, instance, run seed) of the run asked for, with the leaderboard's record of each instance
    (the best-known score when the run started)."""
    from treeik.suite import leaderboard

    classes = None if not args.classes else [c.strip() for c in args.classes.split(",") if c.strip()]
    chosen = instances(args.suite, classes, args.per_class)
    records = leaderboard.read(args.leaderboard)
    out = []
    for spec in specs:
        for inst in chosen:
            rec = records.get((args.suite, inst.name))
            for seed in range(1, args.seeds + 1):
                out.append(
                    {
                        "run_id": run_id(spec, inst.name, seed),
                        "suite": args.suite,
                        "class": inst.cls.name,
                        "instance": inst.name,
                        "instance_seed": inst.seed,
                        "reachable": inst.cls.reachable,
                        "solver": spec,
                        "seed": seed,
                        "budget": args.budget,
                        "time_limit": args.time_limit,
                        "best_known": None if rec is None else rec.best_score,
                    }
                )
    return out


def _results(todo: list[dict[str, Any]], args: argparse.Namespace, say: Any) -> Any:
    """(task, row or exception) pairs: in-process one by one, or on local processes, or on Dask."""
    from treeik.sweep.runner import _dask_results, _local_results

    if args.scheduler:
        return _dask_results(todo, args.scheduler, None, say, fn=run_task)
    if args.workers and args.workers > 1:
        return _local_results(todo, args.workers, None, say, fn=run_task)

    def inline() -> Any:
        for t in todo:
            try:
                res: Any = run_task(t)
            except TreeikError:
                raise
            except Exception as e:  # noqa: BLE001 - a run's own failure is reported, the rest go on
                res = e
            yield t, res

    return inline()


def command(args: argparse.Namespace) -> str:
    """The command line that reproduces this run."""
    parts = ["treeik", "bench", "--suite", args.suite]
    for s in args.solver:
        parts += ["--solver", s]
    if args.classes:
        parts += ["--classes", args.classes]
    if args.per_class is not None:
        parts += ["--per-class", str(args.per_class)]
    if args.seeds != 1:
        parts += ["--seeds", str(args.seeds)]
    if args.budget != DEFAULT_BUDGET:
        parts += ["--budget", str(args.budget)]
    if args.time_limit != DEFAULT_TIME_LIMIT:
        parts += ["--time-limit", f"{args.time_limit:g}"]
    parts += ["--results", str(args.results)]
    if args.workers:
        parts += ["--workers", str(args.workers)]
    if args.scheduler:
        parts += ["--scheduler", args.scheduler]
    return " ".join(shlex.quote(p) for p in parts)


def protocol(args: argparse.Namespace) -> str:
    """One paragraph saying how the runs were made."""
    where = (
        f"on the Dask cluster at {args.scheduler}"
        if args.scheduler
        else f"on {args.workers} local processes"
        if args.workers and args.workers > 1
        else "in-process, one run at a time, one thread"
    )
    return (
        f"Suite `{args.suite}` ({INSTANCES} instances per class, `treeik suite list`). Each run: at most "
        f"{args.budget:,} evaluations and {args.time_limit:g} s, {where}, solver construction included; it "
        "stops once a feasible pose has every leaf within 1e-9. A run that never gets to a tolerance counts "
        "with the time and evaluations of its whole run (TRAC-IK style)."
    )


def _default_results() -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    folder = Path(f"suite-{stamp}")
    n = 1
    while folder.exists():
        n += 1
        folder = Path(f"suite-{stamp}-{n}")
    return folder


def write_report(rows: list[dict[str, Any]], args: argparse.Namespace) -> None:
    """The Markdown section and the ECDF plot of ``rows``."""
    from treeik._files import markdown_output
    from treeik.bench.common import environment
    from treeik.bench.report import write_section
    from treeik.suite import report

    # --out as for treeik bench: a folder (its performance.md) or a FILE.md; by default the results folder's.
    out = markdown_output(args.out, "suite") if args.out else Path(args.results) / "report.md"
    plot = Path(args.plot) if args.plot else out.with_name("suite-ecdf.png")
    report.plot(rows, plot, args.time_limit)
    section = report.markdown(
        rows,
        command=command(args),
        environment=environment(),
        protocol=protocol(args),
        plot=os.path.relpath(plot, out.parent),
    )
    write_section(out, section, heading=report.HEADING)
    print(f"wrote {for_terminal(str(out))} (section '{report.HEADING}') and {for_terminal(str(plot))}", file=sys.stderr)


def cmd_suite(args: argparse.Namespace) -> int:
    """Run ``treeik bench --suite``: every run into the results folder, then the report and, if asked, the
    leaderboard's new records."""
    from treeik.suite import leaderboard
    from treeik.suite.solvers import solver
    from treeik.sweep.store import RunStore, read_rows

    if args.suite not in SUITES:
        raise SuiteError(f"--suite {args.suite!r}: unknown suite; known suites: {', '.join(SUITES)}")
    if not args.solver:
        raise ConfigError("--suite needs at least one --solver SPEC (e.g. --solver fast)")
    if args.budget < 1:
        raise ConfigError(f"--budget must be at least 1, not {args.budget}")
    if not (args.time_limit > 0 and args.time_limit < float("inf")):
        raise ConfigError(f"--time-limit must be a positive number of seconds, not {args.time_limit:g}")
    if args.seeds is None:
        args.seeds = 1
    if args.seeds < 1:
        raise ConfigError(f"--seeds must be at least 1, not {args.seeds}")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise ConfigError("the ECDF plot needs matplotlib: pip install 'treeik[bench]'") from None
    for spec in args.solver:
        solver(spec)  # refuse an unknown or unavailable solver before any run
    todo_all = tasks(args, args.solver)
    args.results = Path(args.results) if args.results else _default_results()
    RunStore.check(args.results, resume=args.resume)
    failed = 0
    with RunStore(args.results, resume=args.resume) as store:
        todo = [t for t in todo_all if t["run_id"] not in store.done]

        def say(msg: str) -> None:
            store.log(msg)
            print(f"treeik bench: {for_terminal(msg)}", file=sys.stderr)

        say(f"{len(todo_all)} runs ({len(todo_all) - len(todo)} already done) into {args.results}")
        last = None
        for task, res in _results(todo, args, say):
            if isinstance(res, BaseException):
                failed += 1
                say(f"run {task['run_id']} failed: {type(res).__name__}: {res}")
                continue
            store.add(res, None)
            if task["class"] != last:
                last = task["class"]
                print(f"treeik bench: {task['solver']} on {last}...", file=sys.stderr)
    wanted = {t["run_id"] for t in todo_all}
    rows = [r for r in read_rows(args.results) if r["run_id"] in wanted]
    write_report(rows, args)
    if args.update_leaderboard:
        new = leaderboard.update(rows, command(args), args.leaderboard)
        print(
            f"leaderboard {args.leaderboard}: {len(new)} new records"
            + "".join(f"\n  {r.instance}: {r.best_score:.6g} by {r.solver}" for r in new),
            file=sys.stderr,
        )
    return 1 if failed else 0


def cmd_compare(args: argparse.Namespace) -> int:
    """``treeik bench --compare A B``: two results folders side by side (Markdown on stdout or into --out)."""
    from treeik.suite import report
    from treeik.sweep.store import read_rows

    a, b = args.compare
    sets = []
    for folder in (a, b):
        if not (Path(folder) / "runs.jsonl").is_file():
            raise SuiteError(f"{folder}: not a results folder of treeik bench --suite (no runs.jsonl)")
        rows = read_rows(folder)
        missing = [k for k in ("class", "solver", "reached", "seconds") if rows and k not in rows[0]]
        if missing:
            raise SuiteError(f"{folder}/runs.jsonl: not suite rows (no {', '.join(missing)})")
        sets.append(rows)
    text = f"## Comparison\n\n`{a}` against `{b}`.\n\n" + report.compare(sets[0], sets[1], Path(a).name, Path(b).name)
    if args.out:
        from treeik.bench.report import write_section

        write_section(args.out, text, heading="## Comparison")
        print(f"wrote {for_terminal(str(args.out))}", file=sys.stderr)
    else:
        print(text, end="")
    return 0


def add_arguments(b: argparse.ArgumentParser) -> None:
    """The ``--suite`` and ``--compare`` options of ``treeik bench``."""
    from treeik.suite import leaderboard

    g = b.add_argument_group("suite", "run solvers on the frozen benchmark suite (treeik suite list)")
    g.add_argument("--suite", metavar="NAME", help=f"instead: run --solver on suite NAME ({', '.join(SUITES)})")
    g.add_argument(
        "--solver",
        action="append",
        default=[],
        metavar="SPEC",
        help="--suite: a preset (fast, report), MODULE:CLASS or FILE.py:CLASS, cma, pymoo:DE, nevergrad:NGOpt, "
        "scipy-de; repeat for several",
    )
    g.add_argument("--classes", metavar="LIST", help="--suite: only these classes (comma-separated names)")
    g.add_argument(
        "--per-class", type=int, metavar="N", help=f"--suite: only the first N instances of each class (of {INSTANCES})"
    )
    g.add_argument(
        "--budget",
        type=int,
        default=DEFAULT_BUDGET,
        metavar="N",
        help=f"--suite: evaluations per run (default {DEFAULT_BUDGET:,})",
    )
    g.add_argument(
        "--time-limit",
        type=float,
        default=DEFAULT_TIME_LIMIT,
        metavar="S",
        help=f"--suite: seconds per run (default {DEFAULT_TIME_LIMIT:g})",
    )
    g.add_argument("--results", metavar="DIR", help="--suite: results folder (default: a new suite-DATE-TIME/)")
    g.add_argument("--resume", action="store_true", help="--suite: go on with the runs not yet in --results")
    g.add_argument("--workers", type=int, metavar="N", help="--suite: run on N local processes (times share the cores)")
    g.add_argument("--scheduler", metavar="ADDR", help="--suite: run on the Dask cluster at ADDR")
    g.add_argument(
        "--update-leaderboard",
        action="store_true",
        help="--suite: put every run that beat its instance's record into the leaderboard",
    )
    g.add_argument(
        "--leaderboard",
        default=str(leaderboard.DEFAULT),
        metavar="FILE.csv",
        help="--suite: the leaderboard read for best-known scores and updated by --update-leaderboard "
        "(default: the package's own)",
    )
    g.add_argument("--compare", nargs=2, metavar=("A", "B"), help="instead: two results folders side by side")

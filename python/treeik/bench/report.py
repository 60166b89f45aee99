"""The benchmark's Markdown section (tables and the command) and its plot of success against time."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from treeik import schema
from treeik.bench.suite import Case

#: The heading of the section this module writes in docs/performance.md.
HEADING = "## Solver comparison"


def quantile(values: Sequence[float], q: float) -> float:
    """The ``q``-quantile (nearest rank, 0 < q <= 1) of ``values``; inf counts as a failed run."""
    v = sorted(values)
    if not v:
        return math.inf
    return v[max(0, math.ceil(q * len(v)) - 1)]


def duration(s: float | None) -> str:
    """A time for a table: µs, ms or s with three digits; a dash for none (an unsolved run)."""
    if s is None or not math.isfinite(s):
        return "—"
    if s < 1e-3:
        return f"{s * 1e6:.0f} µs"
    if s < 1:
        return f"{s * 1e3:.3g} ms"
    return f"{s:.3g} s"


def _count(n: float) -> str:
    return "—" if not math.isfinite(n) else f"{int(n):,}"


def _score(s: float | None) -> str:
    return "—" if s is None or not math.isfinite(s) else f"{s:.4g}"


def _stats(rows: Sequence[Any]) -> dict[str, Any]:
    """Success share and run-length quantiles; an unsolved run counts as infinitely long."""
    times = [r.seconds if r.solved else math.inf for r in rows]
    evals = [float(r.evaluations) if r.solved else math.inf for r in rows]
    scores = [r.best_score if r.best_score is not None else math.inf for r in rows]
    dists = [r.best_max_distance if r.best_max_distance is not None else math.inf for r in rows]
    return {
        "runs": len(rows),
        "solved": sum(r.solved for r in rows),
        "t50": quantile(times, 0.5),
        "t90": quantile(times, 0.9),
        "e50": quantile(evals, 0.5),
        "e90": quantile(evals, 0.9),
        "s50": quantile(scores, 0.5),
        "s90": quantile(scores, 0.9),
        "d50": quantile(dists, 0.5),
        "feasible": sum(r.best_score is not None for r in rows),
        "used50": quantile([float(r.evaluations) for r in rows], 0.5),
    }


def _solvers(records: Sequence[Any]) -> list[str]:
    return list(dict.fromkeys(r.solver for r in records))


def _names(names: Sequence[str]) -> str:
    quoted = [f"`{n}`" for n in names]
    return " and ".join(quoted) if len(quoted) < 3 else ", ".join(quoted[:-1]) + " and " + quoted[-1]


def _objectives(solvers: Sequence[str]) -> str:
    """What each solver minimises, from the presets' ``objective`` (the baselines minimise the squared score)."""
    objective = schema.parameter("objective")
    presets = [s for s in solvers if s in schema.preset_choices()]
    squared = [s for s in presets if objective.default(s) == "squared"]
    linear = [s for s in presets if objective.default(s) != "squared"]
    text = "what " + ", ".join([*(f"`{s}`" for s in squared), "CMA-ES and DE"]) + " minimise"
    if linear:
        text += f"; {_names(linear)} {'minimises' if len(linear) == 1 else 'minimise'} the linear one"
    return text


def markdown(
    records: Sequence[Any],
    cases: Sequence[Case],
    *,
    command: str,
    environment: str,
    wall_seconds: float,
    plot: str | None = None,
) -> str:
    """The "Solver comparison" section: method, command, summary, per-scenario tables and the plot."""
    solvers = _solvers(records)
    per_budget: dict[int, list[int]] = {}
    for r in records:
        per_budget.setdefault(r.budget, []).append(r.edges)
    budgets = "; ".join(
        f"{b:,} evaluations per run for scenarios of {min(e)}–{max(e)} edges" for b, e in sorted(per_budget.items())
    )
    seeds = len({r.seed for r in records})
    by_case = {c.name: c for c in cases}
    names = list(dict.fromkeys(r.case for r in records))
    solvable = [n for n in names if by_case[n].solvable]
    unsolvable = [n for n in names if not by_case[n].solvable]
    out = [
        HEADING,
        "",
        f"treeik's presets {_names([s for s in solvers if s in schema.preset_choices()])} against two generic "
        "black-box optimisers on the same scenarios,",
        "in one process on one machine, one run after another: CMA-ES (pycma, IPOP restarts: the",
        "population doubles at each restart) and scipy's differential evolution (best1bin, restarted when",
        "it converges).",
        "Both baselines minimise the squared score plus a penalty per violation (number of leaves times the",
        "board's squared diagonal, so any feasible pose beats any infeasible one) over angles encoded in",
        "[0, 1] per joint, mapped onto the joint's limits (or [0, 360) for a free joint). A run **succeeds**",
        "when every leaf is within 1e-6 of its target with no violations, checked by evaluating the",
        "solver's best feasible pose again. Time is measured inside the process around the solve",
        "(engine construction included, imports and scenario loading excluded); evaluations are the",
        "pose evaluations the solver made (`Engine.evaluations` for the presets). Every solver gets the",
        "same evaluation budget per run (below; the presets may overshoot it by one generation), and a",
        "run also stops after the `--max-seconds` limit. Generated scenarios are made anew for every",
        "seed (the generator's seed is the run's seed), so each seed is a different scenario of the same",
        'kind. Quantiles count an unsolved run as infinitely long: a "—" means fewer runs succeeded',
        "than the quantile needs. BLAS runs on one thread (pycma's small eigendecompositions are much",
        "slower with competing OpenBLAS threads); the presets use their own default threads.",
        "",
        f"Budgets: {budgets}.",
        "",
        *command_block(command, wall_seconds),
        f"Machine: {environment}. Seeds per scenario and solver: {seeds}.",
        "",
    ]
    if plot:
        out += [f"![Share of runs solved against time, one curve per solver]({plot})", ""]

    out += ["### Summary over all solvable scenarios", ""]
    out += [
        "| solver | runs | success | median time | 90% time | median evaluations | 90% evaluations |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for s in solvers:
        st = _stats([r for r in records if r.solver == s and r.solvable])
        if st["runs"]:
            out.append(
                f"| {s} | {st['runs']} | {100 * st['solved'] / st['runs']:.0f}% | {duration(st['t50'])} | "
                f"{duration(st['t90'])} | {_count(st['e50'])} | {_count(st['e90'])} |"
            )
    out.append("")

    if solvable:
        out += [
            "### Solvable scenarios",
            "",
            "Success share, time and evaluations to success; the last column is the median over runs of the "
            "largest leaf distance of the best feasible pose (how close a solver got).",
            "",
            "| scenario | edges | obstacles | budget | solver | success | median time | 90% time "
            "| median evals | 90% evals | median max distance |",
            "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|",
        ]
        for n in solvable:
            rows = [r for r in records if r.case == n]
            edges, obst = _span([r.edges for r in rows]), _span([r.obstacles for r in rows])
            for s in solvers:
                st = _stats([r for r in rows if r.solver == s])
                out.append(
                    f"| {n} | {edges} | {obst} | {_count(by_case[n].budget)} | {s} | "
                    f"{st['solved']}/{st['runs']} | "
                    f"{duration(st['t50'])} | {duration(st['t90'])} | {_count(st['e50'])} | {_count(st['e90'])} | "
                    f"{_score(st['d50'])} |"
                )
        out.append("")

    if unsolvable:
        out += [
            "### Scenarios with no exact pose",
            "",
            f"The squared score (sum of squared leaf distances: {_objectives(solvers)}) of the best "
            "feasible pose at the end of the budget (lower is better); for "
            "generated scenarios the last column is the median score of the generator's pose from before the "
            "targets were moved (feasible, an upper bound of the optimum).",
            "",
            "| scenario | edges | obstacles | budget | solver | runs with a feasible pose | median score "
            "| 90% score | median evaluations used | generator's pose |",
            "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|",
        ]
        for n in unsolvable:
            rows = [r for r in records if r.case == n]
            edges, obst = _span([r.edges for r in rows]), _span([r.obstacles for r in rows])
            refs = [r.reference_score for r in rows if r.reference_score is not None]
            ref = _score(float(np.median(refs))) if refs else "—"
            for s in solvers:
                st = _stats([r for r in rows if r.solver == s])
                out.append(
                    f"| {n} | {edges} | {obst} | {_count(by_case[n].budget)} | {s} | "
                    f"{st['feasible']}/{st['runs']} | "
                    f"{_score(st['s50'])} | {_score(st['s90'])} | {_count(st['used50'])} | {ref} |"
                )
        out.append("")

    default = schema.DEFAULT_PRESET
    failed = [r for r in records if r.solver == default and r.solvable and not r.solved]
    if failed:
        out += [
            f"### Unsolved runs of `{default}`",
            "",
            f"Each can be reproduced with `treeik solve FILE --preset {default} --seed S`"
            " on the scenario named (made by the generator command below with the same seed S).",
            "",
        ]
        out += [
            f"- `{r.solver}` seed {r.seed} on `{r.case}`: best max distance {_score(r.best_max_distance)}, "
            f"{r.evaluations:,} evaluations"
            for r in failed[:40]
        ]
        if len(failed) > 40:
            out.append(f"- … and {len(failed) - 40} more (see the raw JSON)")
        out.append("")

    gen = [c for c in cases if c.bundled is None and c.name in names]
    if gen:
        out += ["### Generated scenarios", "", "Each is made per seed S by:", ""]
        out += [f"- `{c.name}`: `{c.source(0).replace('--seed 0', '--seed S')} -o FILE`" for c in gen]
        out.append("")
    return "\n".join(out) + "\n"


def _span(values: Sequence[int]) -> str:
    lo, hi = min(values), max(values)
    return str(lo) if lo == hi else f"{lo}–{hi}"


def command_block(command: str, wall_seconds: float) -> list[str]:
    """Markdown lines giving the command that measured a section and how long it took."""
    return [f"Command (took {wall_seconds / 60:.1f} min):", "", "```sh", command, "```", ""]


#: Largest Markdown file a benchmark puts its section into.
MAX_MARKDOWN_BYTES = 64 * 1024 * 1024


def section_file_text(path: str | Path) -> str:
    """The text of the Markdown file a section goes into (a new file's first line if it does not
    exist); ``OutputError`` for one that is not a regular UTF-8 text file within 64 MiB. Called
    before the benchmark runs, so nothing (not even the plot) is written for a file it cannot update."""
    from treeik._files import InputError, OutputError, read_input

    p = Path(path)
    if not p.exists():
        return "# Performance\n\n"
    try:
        return read_input(p, MAX_MARKDOWN_BYTES, what="Markdown file").decode("utf-8")
    except InputError as e:
        raise OutputError(f"{e.file}: cannot put the section into it: {e.reason}") from None
    except UnicodeDecodeError as e:
        raise OutputError(f"{p}: cannot put the section into it: not UTF-8 text (byte {e.start})") from None


def write_section(path: str | Path, section: str, heading: str = HEADING) -> None:
    """Put ``section`` into the Markdown file ``path`` in place of its ``heading`` section ("Solver
    comparison" by default; from that heading to the next level-2 heading), or append it; the rest of
    the file is kept."""
    from treeik._atomic import write_atomic

    p = Path(path)
    text = section_file_text(p)
    lines = text.splitlines(keepends=True)
    start = next((i for i, line in enumerate(lines) if line.rstrip() == heading), None)
    if start is None:
        body = text if text.endswith("\n") else text + "\n"
        if not body.endswith("\n\n"):
            body += "\n"
        write_atomic(p, body + section)
        return
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    tail = "".join(lines[end:])
    write_atomic(p, "".join(lines[:start]) + section + ("\n" + tail if tail else ""))


def plot(records: Sequence[Any], path: str | Path) -> None:
    """A PNG: share of runs on solvable scenarios solved within a time (left) and within a number of
    evaluations (right), one curve per solver."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    fig = Figure(figsize=(11, 4.2), dpi=110)
    ax_t, ax_e = fig.subplots(1, 2)
    solvable = [r for r in records if r.solvable]
    for ax, key, label in (
        (ax_t, "seconds", "time to success (s)"),
        (ax_e, "evaluations", "evaluations to success"),
    ):
        every = [max(float(getattr(r, key)), 1e-7) for r in solvable] or [1.0]
        lo, hi = min(every) / 2, max(every) * 2  # the longest run, solved or not, ends the axis
        for s in _solvers(records):
            rows = [r for r in solvable if r.solver == s]
            if not rows:
                continue
            xs = np.sort([max(float(getattr(r, key)), 1e-7) for r in rows if r.solved])
            ys = np.arange(1, len(xs) + 1) / len(rows)
            final = ys[-1] if len(ys) else 0.0
            ax.step(
                np.concatenate([[lo], xs, [hi]]),
                np.concatenate([[0.0], ys, [final]]),
                where="post",
                label=f"{s} ({100 * final:.0f}%)",
            )
        ax.set_xscale("log")
        ax.set_xlim(lo, hi)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(label)
        ax.set_ylabel("share of runs solved")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="upper left", fontsize="small")
    fig.suptitle("treeik bench: runs on solvable scenarios solved (max leaf distance <= 1e-6, no violations)")
    fig.tight_layout()
    save_png(fig, path)


def save_png(fig: Any, path: str | Path) -> None:
    """Write a matplotlib figure as PNG, atomically (a reader never sees half a file)."""
    import io

    from treeik._atomic import write_atomic

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    write_atomic(path, buf.getvalue())

"""The suite's standard report: per class and solver, success at tolerances 1e-3, 1e-6 and 1e-9, the shifted
geometric means of time and evaluations (failures counted at their whole run, TRAC-IK style), and a COCO-style
ECDF plot of runtime to target. It reads the rows ``treeik bench --suite`` stores (``runs.jsonl``)."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from treeik.objective import TOLERANCES

#: The heading of the section written into a Markdown page (docs/performance.md).
HEADING = "## Suite"

#: The shifts of the shifted geometric means: 1 ms of time, 10 evaluations.
TIME_SHIFT = 1e-3
EVAL_SHIFT = 10.0

#: The tolerance the times, evaluations and the 5 ms share are given for.
MAIN = 1e-6

#: A no-exact run counts as "within best known" when its score is at most this share above the record.
WITHIN = 0.01


def tol_key(t: float) -> str:
    """How a tolerance is written in a row's ``reached``: ``1e-06``."""
    return f"{t:.0e}"


def sgm(values: Sequence[float], shift: float) -> float:
    """The shifted geometric mean ``exp(mean(log(v + shift))) - shift``."""
    if not values:
        return math.nan
    return float(math.exp(sum(math.log(v + shift) for v in values) / len(values)) - shift)


def _reached(row: dict[str, Any], t: float) -> tuple[int, float] | None:
    hit = row["reached"].get(tol_key(t))
    return None if hit is None else (int(hit[0]), float(hit[1]))


def run_time(row: dict[str, Any], t: float = MAIN) -> float:
    """Seconds to tolerance ``t``, or the whole run's seconds for a run that did not reach it."""
    hit = _reached(row, t)
    return row["seconds"] if hit is None else hit[1]


def run_evaluations(row: dict[str, Any], t: float = MAIN) -> float:
    """Evaluations to tolerance ``t``, or the whole run's for a run that did not reach it."""
    hit = _reached(row, t)
    return float(row["evaluations"] if hit is None else hit[0])


def _ms(s: float) -> str:
    if not math.isfinite(s):
        return "—"
    if s < 1e-3:
        return f"{s * 1e3:.3f} ms"
    if s < 1:
        return f"{s * 1e3:.3g} ms"
    return f"{s:.3g} s"


def _pct(k: int, n: int) -> str:
    return "—" if n == 0 else f"{100 * k / n:.1f}%"


def _groups(rows: Sequence[dict[str, Any]]) -> tuple[list[str], list[str]]:
    classes: list[str] = []
    solvers: list[str] = []
    for r in rows:
        if r["class"] not in classes:
            classes.append(r["class"])
        if r["solver"] not in solvers:
            solvers.append(r["solver"])
    return classes, solvers


def _per_class(
    rows: Sequence[dict[str, Any]], classes: Sequence[str], solvers: Sequence[str]
) -> Iterator[tuple[str, str, dict[str, Any]]]:
    """``(class, solver, class_stats)`` for each class and solver that has rows, in order."""
    for c in classes:
        for s in solvers:
            mine = [r for r in rows if r["class"] == c and r["solver"] == s]
            if mine:
                yield c, s, class_stats(mine)


def class_stats(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The figures of one (class, solver) cell."""
    n = len(rows)
    times = [run_time(r) for r in rows]
    solved_times = sorted(t for r, t in zip(rows, times, strict=True) if _reached(r, MAIN) is not None)
    scores = [r["best_score"] for r in rows if r["best_score"] is not None]
    within = 0
    for r in rows:
        best = r.get("best_known")
        if r["best_score"] is not None and best is not None and r["best_score"] <= best * (1 + WITHIN) + 1e-12:
            within += 1
    return {
        "runs": n,
        "success": {t: sum(_reached(r, t) is not None for r in rows) for t in TOLERANCES},
        "sgm_time": sgm(times, TIME_SHIFT),
        "sgm_evaluations": sgm([run_evaluations(r) for r in rows], EVAL_SHIFT),
        "median_time": float(np.median(times)) if n else math.nan,
        "p99_time": float(np.quantile(times, 0.99, method="inverted_cdf")) if n else math.nan,
        "within_5ms": sum(1 for t in solved_times if t <= 5e-3),
        "median_score": float(np.median(scores)) if scores else math.nan,
        "feasible": len(scores),
        "within_best": within,
    }


def markdown(rows: Sequence[dict[str, Any]], *, command: str, environment: str, protocol: str, plot: str | None) -> str:
    """The report as a Markdown section (heading ``HEADING``)."""
    classes, solvers = _groups(rows)
    reachable = [c for c in classes if all(r["reachable"] for r in rows if r["class"] == c)]
    others = [c for c in classes if c not in reachable]
    out = [HEADING, "", protocol, "", "```sh", command, "```", "", environment, ""]
    if plot:
        out += [f"![Share of (run, tolerance) pairs reached against time, per class]({plot})", ""]
    if reachable:
        out += [
            "### Reachable classes",
            "",
            "Success: the share of runs whose best feasible pose had every leaf within the tolerance. Time and "
            "evaluations are to 1e-6; a run that did not get there counts with its whole run (shifted geometric "
            f"means, shifts {TIME_SHIFT * 1e3:g} ms and {EVAL_SHIFT:g} evaluations). ≤ 5 ms: runs at 1e-6 within "
            "5 ms.",
            "",
            "| class | solver | runs | 1e-3 | 1e-6 | 1e-9 | SGM time | SGM evaluations | median time | p99 time | ≤ 5 ms |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for c, s, st in _per_class(rows, reachable, solvers):
            n = st["runs"]
            succ = " | ".join(_pct(st["success"][t], n) for t in TOLERANCES)
            out.append(
                f"| {c} | {s} | {n} | {succ} | {_ms(st['sgm_time'])} | {st['sgm_evaluations']:,.0f} | "
                f"{_ms(st['median_time'])} | {_ms(st['p99_time'])} | {_pct(st['within_5ms'], n)} |"
            )
        out.append("")
    if others:
        out += [
            "### Classes with no exact pose",
            "",
            f"Squared score of the best feasible pose at the end of the run; within 1%: runs at most {WITHIN:.0%} "
            "above the instance's best-known score (the leaderboard's record when the run started).",
            "",
            "| class | solver | runs | feasible | median score | within 1% of best known | SGM time |",
            "|---|---|---:|---:|---:|---:|---:|",
        ]
        for c, s, st in _per_class(rows, others, solvers):
            n = st["runs"]
            out.append(
                f"| {c} | {s} | {n} | {st['feasible']}/{n} | {st['median_score']:.4g} | "
                f"{_pct(st['within_best'], n)} | {_ms(st['sgm_time'])} |"
            )
        out.append("")
    return "\n".join(out)


def compare(a: Sequence[dict[str, Any]], b: Sequence[dict[str, Any]], label_a: str, label_b: str) -> str:
    """Two result sets side by side, per class and solver: success at 1e-6 and SGM time (or, with no exact
    pose, the median score)."""
    keys: list[tuple[str, str]] = []
    for r in [*a, *b]:
        k = (r["class"], r["solver"])
        if k not in keys:
            keys.append(k)
    out = [
        f"| class | solver | {label_a}: 1e-6 | {label_a}: SGM time | {label_a}: median score | "
        f"{label_b}: 1e-6 | {label_b}: SGM time | {label_b}: median score |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for c, s in keys:
        cells = []
        for rows in (a, b):
            mine = [r for r in rows if r["class"] == c and r["solver"] == s]
            if not mine:
                cells += ["—", "—", "—"]
                continue
            st = class_stats(mine)
            cells += [_pct(st["success"][MAIN], st["runs"]), _ms(st["sgm_time"]), f"{st['median_score']:.4g}"]
        out.append(f"| {c} | {s} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def plot(rows: Sequence[dict[str, Any]], path: str | Path, time_limit: float) -> None:
    """A PNG of COCO-style ECDFs: per class, the share of (run, tolerance) pairs reached within a time, one
    curve per solver (the three tolerances pooled), and the same over every reachable class."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    classes, solvers = _groups(rows)
    reachable = [c for c in classes if all(r["reachable"] for r in rows if r["class"] == c)]
    panels = ["all reachable classes", *reachable] if reachable else []
    cols = min(4, max(1, len(panels)))
    nrows = max(1, math.ceil(len(panels) / cols))
    fig = Figure(figsize=(3.2 * cols, 2.6 * nrows), dpi=100)
    lo = 1e-5
    hi = max(time_limit, max((r["seconds"] for r in rows), default=1.0))
    grid = np.logspace(math.log10(lo), math.log10(hi), 200)
    for i, name in enumerate(panels):
        ax = fig.add_subplot(nrows, cols, i + 1)
        mine = [r for r in rows if r["reachable"]] if i == 0 else [r for r in rows if r["class"] == name]
        for s in solvers:
            runs = [r for r in mine if r["solver"] == s]
            if not runs:
                continue
            hits = [h[1] for r in runs for t in TOLERANCES if (h := _reached(r, t)) is not None]
            total = len(runs) * len(TOLERANCES)
            y = np.searchsorted(np.sort(hits), grid, side="right") / total
            ax.step(grid, y, where="post", label=s)
        ax.set_xscale("log")
        ax.set_ylim(0, 1.02)
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=7)
        if i == 0:
            ax.legend(fontsize=7, loc="upper left")
        if i % cols == 0:
            ax.set_ylabel("share of (run, target)", fontsize=7)
        if i >= len(panels) - cols:
            ax.set_xlabel("seconds", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)

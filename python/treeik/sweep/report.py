"""``treeik report``: a Markdown page summarising a sweep's results folder, with tables
(median and quartiles across seeds per combination) and PNG plots (convergence curves with
an interquartile band across seeds, and the share of runs solved against time)."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from treeik._atomic import write_atomic
from treeik.sweep.store import RUNS, SPEC_COPY, StoreError, read_history, read_rows

#: Table cell of a key the combination leaves to its preset.
UNSET = "–"

#: Scores below this are drawn at it on the logarithmic axis (a solved run can reach 0).
LOG_FLOOR = 1e-9


@dataclass
class Combination:
    """The runs of one scenario and one combination (everything but the seed)."""

    scenario: str
    values: dict[str, Any]
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def label(self) -> str:
        """Short name for legends: the values of the varying keys."""
        return " / ".join(str(v) for v in self.values.values() if v is not UNSET) or "all runs"


def _quartiles(values: Sequence[float]) -> tuple[float, float, float]:
    arr = np.asarray(values, dtype=float)
    if arr.size == 0:
        return (math.nan, math.nan, math.nan)
    # "inverted_cdf" picks observed values, so a quartile is inf only if that many runs had no feasible pose
    q = np.percentile(arr, [25, 50, 75], method="inverted_cdf") if np.isinf(arr).any() else np.percentile(arr, [25, 50, 75])
    return float(q[1]), float(q[0]), float(q[2])


def _fmt(x: float, digits: int = 3) -> str:
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "none"
    return f"{x:.{digits}g}"


def _cell(values: Sequence[float], digits: int = 3, whole: bool = False) -> str:
    med, q1, q3 = _quartiles(values)
    if math.isnan(med):
        return "n/a"
    if whole:  # counts: plain whole numbers (a median of two may end in .5)

        def count(x: float) -> str:
            return f"{x:.0f}" if x == int(x) else f"{x:.1f}"

        return f"{count(med)} [{count(q1)}, {count(q3)}]"
    return f"{_fmt(med, digits)} [{_fmt(q1, digits)}, {_fmt(q3, digits)}]"


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower() or "scenario"


def group_rows(rows: Sequence[dict[str, Any]]) -> tuple[list[str], dict[str, list[Combination]]]:
    """The combination keys whose value varies across ``rows`` and, per scenario, the combinations in
    first-seen order."""
    keys = sorted({k for r in rows for k in r["combination"]}, key=lambda k: (k != "preset", k))
    varying = [k for k in keys if len({json.dumps(r["combination"].get(k), sort_keys=True) for r in rows}) > 1]
    out: dict[str, dict[str, Combination]] = {}
    for r in sorted(rows, key=lambda r: (r.get("spec_index", 0), r["run_id"])):  # the spec's order
        values = {k: r["combination"].get(k, UNSET) for k in varying}
        key = json.dumps(values, sort_keys=True)
        combos = out.setdefault(r["scenario"], {})
        combos.setdefault(key, Combination(r["scenario"], values)).rows.append(r)
    return varying, {s: list(c.values()) for s, c in out.items()}


def _feasible_score(row: dict[str, Any]) -> float:
    bf = row.get("best_feasible")
    return math.inf if bf is None else float(bf["score"])


def _curves(folder: Path, combo: Combination) -> np.ndarray:
    """Best feasible score per generation (rows: runs; inf before a run has a feasible pose), each run
    carried forward past its last generation so that runs that stopped early (solved) keep their value."""
    series = []
    for row in combo.rows:
        try:
            hist = read_history(folder, row["run_id"])
        except FileNotFoundError:
            continue
        series.append([math.inf if h.get("best_feasible_score") is None else h["best_feasible_score"] for h in hist])
    if not series:
        return np.empty((0, 0))
    length = max(len(s) for s in series)
    out = np.full((len(series), length), math.inf)
    for i, s in enumerate(series):
        out[i, : len(s)] = s
        out[i, len(s) :] = s[-1] if s else math.inf
    return out


def _plot_convergence(folder: Path, combos: Sequence[Combination], path: Path, title: str) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.5), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colours = _colours(len(combos))
    drawn = False
    for combo, colour in zip(combos, colours, strict=True):
        curves = _curves(folder, combo)
        if curves.size == 0:
            continue
        gens = np.arange(curves.shape[1])
        q1, med, q3 = (np.percentile(curves, q, axis=0, method="inverted_cdf") for q in (25, 50, 75))
        med = np.where(np.isfinite(med), np.maximum(med, LOG_FLOOR), np.nan)
        lo = np.where(np.isfinite(q1), np.maximum(q1, LOG_FLOOR), np.nan)
        hi = np.where(np.isfinite(q3), np.maximum(q3, LOG_FLOOR), np.nan)
        if np.isfinite(med).any():
            short = len(gens) <= 10  # e.g. solved in a generation or two: show the points
            ax.plot(
                gens,
                med,
                color=colour,
                label=f"{combo.label} (n={curves.shape[0]})",
                linewidth=1.4,
                marker="o" if short else None,
                markersize=4,
            )
            drawn = True
        if np.isfinite(lo).any():
            ax.fill_between(
                gens,
                lo,
                np.where(np.isnan(hi), np.nanmax(lo), hi),
                where=np.isfinite(lo),
                color=colour,
                alpha=0.15,
                linewidth=0,
            )
    if drawn:
        ax.set_yscale("log")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    else:
        ax.text(0.5, 0.5, "no run found a feasible pose", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("generation")
    ax.set_ylabel("best feasible score (median, IQR band)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, format="png", metadata={"Software": None})


def _plot_success(combos: Sequence[Combination], path: Path, title: str) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.5), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    longest = max((float(r["seconds"]) for c in combos for r in c.rows), default=1.0)
    shortest = min((float(r["seconds"]) for c in combos for r in c.rows), default=1e-3)
    for combo, colour in zip(combos, _colours(len(combos)), strict=True):
        n = len(combo.rows)
        times = sorted(float(r["seconds"]) for r in combo.rows if r["solved"])
        xs = [max(shortest, 1e-4) * 0.9, *times, longest * 1.1]
        ys = [0.0, *[(i + 1) / n for i in range(len(times))], len(times) / n]
        ax.step(xs, ys, where="post", color=colour, label=f"{combo.label} ({len(times)}/{n})", linewidth=1.4)
    ax.set_xscale("log")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel("seconds of the run")
    ax.set_ylabel("share of runs solved")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout()
    fig.savefig(path, format="png", metadata={"Software": None})


def _colours(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


def _spec_info(folder: Path) -> tuple[str, str]:
    try:
        from treeik.sweep.spec import tomllib

        doc = tomllib.loads((folder / SPEC_COPY).read_text(encoding="utf-8"))
        return str(doc.get("name", folder.name)), str(doc.get("description", ""))
    except (OSError, ValueError):
        return folder.name, ""


def write_report(folder: str | os.PathLike[str], output: str | os.PathLike[str] | None = None) -> Path:
    """Write the Markdown report of the results ``folder`` (default ``folder/report.md``) and its PNG plots
    beside it; returns the report's path."""
    folder = Path(folder)
    if not (folder / RUNS).exists():
        raise StoreError(f"{folder}: no {RUNS} here; is this the --out folder of a sweep?")
    rows = read_rows(folder)
    if not rows:
        raise StoreError(f"{folder / RUNS}: no finished runs yet")
    out = Path(output) if output is not None else folder / "report.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    name, description = _spec_info(folder)
    varying, by_scenario = group_rows(rows)
    stops = {json.dumps(r["stop"], sort_keys=True) for r in rows}
    seeds = sorted({r["seed"] for r in rows})
    cpu = sum(float(r["seconds"]) for r in rows)

    lines = [f"# Sweep report: {name}", ""]
    if description:
        lines += [description.strip(), ""]
    lines += [
        f"{len(rows)} runs: {len(by_scenario)} scenarios, {sum(len(c) for c in by_scenario.values())} "
        f"combinations, {len(seeds)} seeds ({_seed_text(seeds)}); {cpu:.0f} s of run time in total.",
        "",
        "Stopping rule: " + "; ".join(_stop_text(json.loads(s)) for s in sorted(stops)) + ".",
        "",
        "Each cell is the median across seeds with the first and third quartiles in brackets. *Score* is the "
        "best individual's score at the end of the run, *feasible* its best feasible (collision-free) "
        'individual\'s score ("none": no feasible pose in that share of runs), *solved* the share of runs '
        "whose best feasible pose put every leaf on its target, *seconds* the run's time on one core; "
        f"{UNSET} marks a parameter left to the preset.",
        "",
        "## Solved share per scenario and combination",
        "",
    ]
    combo_labels: list[str] = []
    for combos in by_scenario.values():
        for c in combos:
            if c.label not in combo_labels:
                combo_labels.append(c.label)
    lines.append("| combination | " + " | ".join(by_scenario) + " |")
    lines.append("|---|" + "---|" * len(by_scenario))
    for label in combo_labels:
        cells = []
        for combos in by_scenario.values():
            c = next((c for c in combos if c.label == label), None)
            cells.append("" if c is None else f"{sum(r['solved'] for r in c.rows)}/{len(c.rows)}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append("")

    stem = out.stem
    for scenario, combos in by_scenario.items():
        lines += [f"## {scenario}", ""]
        head = [
            *(k.replace("_", " ") for k in varying),
            "runs",
            "solved",
            "score",
            "feasible",
            "seconds",
            "evaluations",
            "generations",
        ]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for c in combos:
            n = len(c.rows)
            solved = sum(r["solved"] for r in c.rows)
            cells = [
                *(str(v) for v in c.values.values()),
                str(n),
                f"{solved / n:.0%}",
                _cell([float(r["final"]["best_score"]) if r.get("final") else math.nan for r in c.rows]),
                _cell([_feasible_score(r) for r in c.rows]),
                _cell([float(r["seconds"]) for r in c.rows]),
                _cell([float(r["evaluations"]) for r in c.rows], whole=True),
                _cell([float(r["generations"]) for r in c.rows], whole=True),
            ]
            lines.append("| " + " | ".join(cells) + " |")
        conv = out.parent / f"{stem}-{_slug(scenario)}-convergence.png"
        succ = out.parent / f"{stem}-{_slug(scenario)}-success.png"
        _plot_convergence(folder, combos, conv, f"{scenario}: best feasible score per generation")
        _plot_success(combos, succ, f"{scenario}: share of runs solved against time")
        lines += [
            "",
            f"![convergence on {scenario}]({conv.name})",
            "",
            f"![success on {scenario}]({succ.name})",
            "",
        ]
    write_atomic(out, "\n".join(lines).rstrip("\n") + "\n")
    return out


def _seed_text(seeds: Sequence[int]) -> str:
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}..{seeds[-1]}"
    return ", ".join(map(str, seeds))


def _stop_text(stop: dict[str, Any]) -> str:
    parts = []
    if stop.get("max_generations") is not None:
        parts.append(f"{stop['max_generations']} generations")
    if stop.get("time_limit") is not None:
        parts.append(f"{stop['time_limit']:g} s")
    parts.append(f"or solved (every leaf within {stop.get('target_distance', 1e-6):g} of its target)")
    return ", ".join(parts[:-1]) + (" " if len(parts) > 1 else "") + parts[-1]


def cmd_report(args: argparse.Namespace) -> int:
    """``treeik report``: write the Markdown report of a sweep's results folder."""
    path = write_report(args.dir, args.output)
    print(f"wrote {path}", file=sys.stderr)
    return 0


def add_parser(sub: Any) -> None:
    """Register ``treeik report`` on the subcommand parsers ``sub``."""
    p = sub.add_parser(
        "report",
        help="summarise a sweep's results folder as Markdown with PNG plots",
        description="Write a Markdown report (tables of median and quartiles across seeds, "
        "convergence and success plots as PNG beside it) of a sweep's --out folder.",
    )
    p.add_argument("dir", metavar="DIR", help="the --out folder of treeik sweep")
    p.add_argument("-o", "--output", metavar="REPORT.md", help="where to write the report (default DIR/report.md)")
    p.set_defaults(func=cmd_report)

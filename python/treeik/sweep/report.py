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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from treeik._atomic import write_atomic
from treeik._files import MAX_SPEC_BYTES, InputError, check_output, cut, read_input
from treeik._seed import is_seed
from treeik.sweep.store import HISTORIES, LOG, RUNS, SPEC_COPY, StoreError, history_path, read_history, scan_rows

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
        """Short name for legends: the values of the varying keys (plain text; ``md()`` it for Markdown)."""
        return " / ".join(cut(v, 60) for v in self.values.values() if v is not UNSET) or "all runs"


_MD_SPECIAL = re.compile(r"([\\`*_\[\]|~!#$])")


def md(text: Any) -> str:
    """``text`` safe inside a Markdown line (a table cell, a heading, image alt text): HTML's ``< > &``
    become entities, Markdown's punctuation is backslash-escaped, line ends and control characters
    become spaces, so a label can neither inject HTML nor change the page's structure."""
    s = "".join(" " if (not c.isprintable()) else c for c in str(text))
    s = s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return _MD_SPECIAL.sub(r"\\\1", s)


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


# --- reading the results folder: every bad row is reported (FILE:LINE) and skipped ---------------------


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_count(v: Any) -> bool:
    return _is_number(v) and v >= 0 and float(v).is_integer()


def _opt(check: Any) -> Any:
    return lambda v: v is None or check(v)


_RUN_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,127}")

#: The fields the report reads, each with its check and what it must be.
_ROW_FIELDS: dict[str, tuple[Any, str]] = {
    "run_id": (lambda v: isinstance(v, str) and _RUN_ID.fullmatch(v) is not None, "a run id (letters, digits, . _ -)"),
    "scenario": (lambda v: isinstance(v, str) and v != "", "a scenario name (a string)"),
    "seed": (is_seed, "an integer seed"),
    "combination": (lambda v: isinstance(v, dict), "an object of parameter values"),
    "stop": (lambda v: isinstance(v, dict), "an object (the stopping rule)"),
    "solved": (lambda v: isinstance(v, bool), "true or false"),
    "seconds": (lambda v: _is_number(v) and v >= 0, "a number of seconds"),
    "evaluations": (_is_count, "a whole number"),
    "generations": (_is_count, "a whole number"),
    "final": (lambda v: v is None or isinstance(v, dict), "an object or null"),
    "best_feasible": (lambda v: v is None or isinstance(v, dict), "an object or null"),
}
_NESTED: dict[tuple[str, str], tuple[Any, str, bool]] = {  # (field, key): check, what, required
    ("stop", "max_generations"): (_opt(_is_count), "a whole number or null", False),
    ("stop", "time_limit"): (_opt(lambda v: _is_number(v) and v > 0), "a positive number or null", False),
    ("stop", "target_distance"): (lambda v: _is_number(v) and v > 0, "a positive number", False),
    ("final", "best_score"): (_opt(_is_number), "a number", False),
    ("best_feasible", "score"): (_is_number, "a number", True),
}


def _shown(v: Any) -> str:
    try:
        text = json.dumps(v)
    except (TypeError, ValueError, RecursionError):
        text = repr(v)
    return cut(text)


def row_problem(row: Any) -> str | None:
    """What is wrong with one row of ``runs.jsonl`` for the report, or ``None``."""
    if not isinstance(row, dict):
        return f"a row must be a JSON object, not {type(row).__name__}"
    for key, (ok, what) in _ROW_FIELDS.items():
        if key not in row:
            return f"missing key {key!r}"
        if not ok(row[key]):
            return f"{key}: must be {what}, got {_shown(row[key])}"
    for (outer, key), (ok, what, required) in _NESTED.items():
        inner = row[outer]
        if not isinstance(inner, dict):
            continue
        if key not in inner:
            if required:
                return f"{outer}: missing key {key!r}"
            continue
        if not ok(inner[key]):
            return f"{outer}.{key}: must be {what}, got {_shown(inner[key])}"
    if "spec_index" in row and not _is_count(row["spec_index"]):
        return f"spec_index: must be a whole number, got {_shown(row['spec_index'])}"
    return None


def load_rows(folder: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], list[str]]:
    """The usable rows of a results folder (first row per run id) and a ``FILE:LINE: message`` for every
    row skipped."""
    path = Path(folder) / RUNS
    lines, problems = scan_rows(folder)
    rows: list[dict[str, Any]] = []
    seen: set[str] = set()
    for lineno, row in lines:
        why = row_problem(row)
        if why is not None:
            problems.append(f"{path}:{lineno}: {why}; row skipped")
            continue
        if row["run_id"] in seen:
            continue  # a run stored twice (two drivers, an edit): the first row counts
        seen.add(row["run_id"])
        rows.append(row)
    return rows, problems


def _feasible_score(row: dict[str, Any]) -> float:
    bf = row.get("best_feasible")
    return math.inf if bf is None else float(bf["score"])


def _history_curve(folder: Path, run_id: str, problems: list[str]) -> list[float] | None:
    """One run's best feasible score per generation, or ``None`` (missing file, or a damaged one: then a
    problem is noted and the run is left out of the plot)."""
    try:
        hist = read_history(folder, run_id)
    except FileNotFoundError:
        return None
    except StoreError as e:
        problems.append(f"{e}; history left out of the plot")
        return None
    if hist and "best_feasible_score" not in hist[0]:
        problems.append(f"{history_path(folder, run_id)}:1: no column 'best_feasible_score'; history left out of the plot")
        return None
    out = []
    for h in hist:
        v = h.get("best_feasible_score")
        out.append(math.inf if v is None or v != v else v)
    return out


def _curves(folder: Path, combo: Combination, problems: list[str] | None = None) -> np.ndarray:
    """Best feasible score per generation (rows: runs; inf before a run has a feasible pose), each run
    carried forward past its last generation so that runs that stopped early (solved) keep their value."""
    series = []
    for row in combo.rows:
        curve = _history_curve(folder, row["run_id"], problems if problems is not None else [])
        if curve is not None:
            series.append(curve)
    if not series:
        return np.empty((0, 0))
    length = max(len(s) for s in series)
    out = np.full((len(series), length), math.inf)
    for i, s in enumerate(series):
        out[i, : len(s)] = s
        out[i, len(s) :] = s[-1] if s else math.inf
    return out


def _png(fig: Any, path: Path) -> None:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    write_atomic(path, buf.getvalue())


def _plot_convergence(
    folder: Path, combos: Sequence[Combination], path: Path, title: str, problems: list[str] | None = None
) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.5), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colours = _colours(len(combos))
    drawn = False
    for combo, colour in zip(combos, colours, strict=True):
        curves = _curves(folder, combo, problems)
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
                label=_mpl(f"{combo.label} (n={curves.shape[0]})"),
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
    ax.set_title(_mpl(title), fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    _png(fig, path)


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
        ax.step(xs, ys, where="post", color=colour, label=_mpl(f"{combo.label} ({len(times)}/{n})"), linewidth=1.4)
    ax.set_xscale("log")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel("seconds of the run")
    ax.set_ylabel("share of runs solved")
    ax.set_title(_mpl(title), fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout()
    _png(fig, path)


def _mpl(text: str) -> str:
    """Text for matplotlib: ``$`` would start mathtext (and a malformed formula raises)."""
    return text.replace("$", r"\$")


def _have_matplotlib() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _colours(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


def _spec_info(folder: Path) -> tuple[str, str]:
    try:
        from treeik.sweep.spec import tomllib

        doc = tomllib.loads(read_input(folder / SPEC_COPY, MAX_SPEC_BYTES).decode("utf-8"))
    except (InputError, ValueError, RecursionError):  # no copy, or a damaged one: the folder's name
        return folder.name, ""
    name, description = doc.get("name", folder.name), doc.get("description", "")
    return (name if isinstance(name, str) else folder.name), (description if isinstance(description, str) else "")


def write_report(
    folder: str | os.PathLike[str],
    output: str | os.PathLike[str] | None = None,
    *,
    warn: Callable[[str], None] | None = None,
) -> Path:
    """Write the Markdown report of the results ``folder`` (default ``folder/report.md``) and its PNG plots
    beside it; returns the report's path.

    A row or history file that is damaged (a missing key, a value of the wrong type, not JSON, not text)
    is skipped and reported through ``warn`` as ``FILE:LINE: message``; the report says how many."""
    folder = Path(folder)
    if not (folder / RUNS).exists():
        raise StoreError(f"{folder}: no {RUNS} here; is this the --out folder of a sweep?")
    out = Path(output) if output is not None else folder / "report.md"
    _refuse_data_file(folder, out)  # before anything is read: the report never replaces the results
    rows, problems = load_rows(folder)
    if not rows:
        for p in problems:
            (warn or (lambda _: None))(p)
        why = f" ({len(problems)} damaged rows skipped)" if problems else ""
        raise StoreError(f"{folder / RUNS}: no finished runs yet{why}")
    check_output(out)  # a missing folder is refused, as by every other command
    bad_rows = len(problems)
    plots = _have_matplotlib()
    name, description = _spec_info(folder)
    varying, by_scenario = group_rows(rows)
    stops = {json.dumps(r["stop"], sort_keys=True) for r in rows}
    seeds = sorted({r["seed"] for r in rows})
    cpu = sum(float(r["seconds"]) for r in rows)

    lines = [f"# Sweep report: {md(name)}", ""]
    if description.strip():
        lines += [" ".join(md(ln) for ln in description.strip().splitlines()), ""]
    if bad_rows:
        lines += [f"{bad_rows} damaged rows of {RUNS} were skipped (`treeik report` lists them with their lines).", ""]
    if not plots:
        lines += ["The plots need matplotlib (`pip install matplotlib`); this report has the tables only.", ""]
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
    lines.append("| combination | " + " | ".join(md(sc) for sc in by_scenario) + " |")
    lines.append("|---|" + "---|" * len(by_scenario))
    for label in combo_labels:
        cells = []
        for combos in by_scenario.values():
            c = next((c for c in combos if c.label == label), None)
            cells.append("" if c is None else f"{sum(r['solved'] for r in c.rows)}/{len(c.rows)}")
        lines.append(f"| {md(label)} | " + " | ".join(cells) + " |")
    lines.append("")

    stem = out.stem
    for scenario, combos in by_scenario.items():
        lines += [f"## {md(scenario)}", ""]
        head = [
            *(md(cut(k.replace("_", " "), 60)) for k in varying),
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
                *(md(cut(v, 60)) for v in c.values.values()),
                str(n),
                f"{solved / n:.0%}",
                _cell([float(r["final"]["best_score"]) if r.get("final") else math.nan for r in c.rows]),
                _cell([_feasible_score(r) for r in c.rows]),
                _cell([float(r["seconds"]) for r in c.rows]),
                _cell([float(r["evaluations"]) for r in c.rows], whole=True),
                _cell([float(r["generations"]) for r in c.rows], whole=True),
            ]
            lines.append("| " + " | ".join(cells) + " |")
        if not plots:
            lines.append("")
            continue
        conv = out.parent / f"{stem}-{_slug(cut(scenario, 80))}-convergence.png"
        succ = out.parent / f"{stem}-{_slug(cut(scenario, 80))}-success.png"
        title = cut(scenario, 80)
        _plot_convergence(folder, combos, conv, f"{title}: best feasible score per generation", problems)
        _plot_success(combos, succ, f"{title}: share of runs solved against time")
        lines += [
            "",
            f"![convergence on {md(title)}]({conv.name})",
            "",
            f"![success on {md(title)}]({succ.name})",
            "",
        ]
    if len(problems) > bad_rows:
        lines += [f"{len(problems) - bad_rows} damaged history files were left out of the plots.", ""]
    write_atomic(out, "\n".join(lines).rstrip("\n") + "\n")
    for p in problems:
        (warn or (lambda _: None))(p)
    if problems:
        (warn or (lambda _: None))(
            f"{folder / RUNS}: skipped {bad_rows} of {bad_rows + len(rows)} rows"
            + (f" and {len(problems) - bad_rows} history files" if len(problems) > bad_rows else "")
        )
    return out


def _refuse_data_file(folder: Path, out: Path) -> None:
    """Refuse (StoreError) a report written over the results folder's own data: ``runs.jsonl``, the spec's
    copy, the log, or anything in ``histories/`` (the report's plots go beside it, so not there either)."""
    from treeik._files import for_terminal

    def real(p: Path) -> str:
        return os.path.realpath(p)

    target = real(out)
    data = {real(folder / name) for name in (RUNS, SPEC_COPY, LOG)}
    histories = real(folder / HISTORIES)
    inside = os.path.commonpath([histories, target]) == histories
    same = target in data or any(
        os.path.exists(p) and os.path.exists(target) and os.path.samefile(p, target) for p in data
    )
    if same or inside:
        raise StoreError(
            f"{for_terminal(str(out))}: is the results folder's own data ({'its histories' if inside else Path(target).name}); "
            "refusing to write the report over it (give -o REPORT.md elsewhere)"
        )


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
    from treeik._files import for_terminal

    path = write_report(args.dir, args.output, warn=lambda m: print(f"treeik: {for_terminal(m)}", file=sys.stderr))
    print(f"wrote {for_terminal(str(path))}", file=sys.stderr)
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

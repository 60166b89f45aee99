"""``treeik bench --scaling``: how time and memory grow with the tree, for ``fast`` and the report's preset.

Full trees of depth 2 to 15 (6 to 65,534 edges) and two chains, made by ``treeik generate`` (so every
one has an exact pose), each run in a fresh process so that its peak memory is its own. A run
records the engine's creation time, the time of every generation, the time to the exact pose
(every leaf within 1e-6 of its target, no violations; creation included) and the peak resident
memory of the process (the Python interpreter's own ~60 MB included). The results go into the
"Scaling" section of a Markdown file, with a log-log plot: into ``--out`` (a folder, or a ``.md``
file), else a new ``bench-scaling-DATE-TIME/`` folder; never into the checkout's docs/ unless named.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from treeik._files import for_terminal
from treeik.bench.report import command_block, duration, save_png

#: The heading of the section this module writes in docs/performance.md.
HEADING = "## Scaling"

#: Leaf distance under which a pose counts as exact.
TARGET_DISTANCE = 1e-6


@dataclass(frozen=True)
class Size:
    """One scenario shape of the benchmark: ``treeik generate --MODE SIZE --obstacles OBSTACLES``."""

    mode: str
    size: int
    obstacles: int
    fast_seeds: int
    report_seeds: int
    #: ``--unreachable`` factor: targets moved so that no exact pose exists (every generation is timed).
    unreachable: float | None = None

    @property
    def edges(self) -> int:
        return 2 ** (self.size + 1) - 2 if self.mode == "depth" else self.size

    @property
    def name(self) -> str:
        shape = f"{'full tree, depth' if self.mode == 'depth' else 'chain of'} {self.size}"
        return shape if self.unreachable is None else f"{shape}, no exact pose"


def sizes(max_edges: int | None = None, quick: bool = False) -> list[Size]:
    """The benchmark's shapes, smallest first: full trees among 10 obstacles per level, two chains,
    and some of them with targets moved out of reach (so every generation evolves and polishes)."""
    out = []
    for depth in range(2, 16):
        seeds = 10 if depth <= 8 else 3 if depth <= 12 else 1
        out.append(Size("depth", depth, 10 * depth, 1 if quick else seeds, 1))
        if depth in (4, 7, 10, 12, 15):
            out.append(Size("depth", depth, 10 * depth, 1, 1, unreachable=0.5))
    out.append(Size("chain", 30, 30, 1 if quick else 10, 1))
    out.append(Size("chain", 1000, 100, 1 if quick else 3, 1))
    out.append(Size("chain", 1000, 100, 1, 1, unreachable=0.5))
    out.sort(key=lambda s: (s.edges, s.mode != "depth", s.unreachable is not None))
    if quick:
        out = [s for s in out if s.edges <= 126]
    if max_edges is not None:
        out = [s for s in out if s.edges <= max_edges]
    return out


@dataclass
class Run:
    """One run of a preset on one generated scenario, as measured in its own process."""

    shape: str
    edges: int
    obstacles: int
    preset: str
    seed: int
    solved: bool
    generations: int
    evaluations: int
    creation: float
    generation_times: list[float]
    to_exact: float | None
    peak_bytes: int
    max_distance: float | None


def report_preset() -> str:
    """The name the core gives the report's preset: ``report``, or ``seed`` before it was renamed."""
    from treeik import _core

    presets = getattr(_core, "presets", None)
    if presets is not None and any(p["name"] == "report" for p in presets()):
        return "report"
    return "seed"


def measure(
    path: str, preset: str, seed: int, max_generations: int, min_generations: int, time_limit: float, later: int
) -> dict[str, Any]:
    """Run ``preset`` on the scenario in ``path`` (in this process): step until the pose is exact, or
    ``max_generations`` or (after ``min_generations``) ``time_limit`` engine seconds are reached, then
    ``later`` more generations (so later generations are timed too); returns the measurements as a dict."""
    from treeik import Engine, Scenario
    from treeik.bundled import DEFAULT_SCENARIO, load_scenario

    # Warm up first: the thread pool starts on its first use, once per process.
    Engine(load_scenario(DEFAULT_SCENARIO), preset=preset, seed=seed).step()
    sc = Scenario.load(path)
    t0 = time.perf_counter()
    engine = Engine(sc, preset=preset, seed=seed)
    creation = time.perf_counter() - t0
    times: list[float] = []
    to_exact = None
    extra = 0
    while len(times) < max_generations and (engine.seconds < time_limit or len(times) < min_generations):
        before = engine.seconds
        engine.step()
        times.append(engine.seconds - before)
        if to_exact is None and engine.solved(TARGET_DISTANCE):
            to_exact = creation + engine.seconds
        if to_exact is not None:
            if extra >= later:
                break
            extra += 1
    best = engine.best_feasible
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {
        "solved": to_exact is not None,
        "generations": len(times),
        "evaluations": engine.evaluations,
        "creation": creation,
        "generation_times": times,
        "to_exact": to_exact,
        # Linux reports kilobytes, macOS bytes.
        "peak_bytes": peak if sys.platform == "darwin" else peak * 1024,
        "max_distance": None if best is None else best.max_distance,
    }


def run_one(size: Size, path: str, preset: str, label: str, seed: int) -> Run:
    """Measure one run in a fresh process (its peak memory is then its own)."""
    fast = label == "fast"
    spec = {
        "path": path,
        "preset": preset,
        "seed": seed,
        # The report's preset never reaches the exact pose within its time, and neither preset does
        # without one: a few generations time them.
        "max_generations": 4 if size.unreachable is not None else 50 if fast else 20,
        "min_generations": 4,
        "time_limit": 60.0 if fast else 10.0,
        "later": 3,
    }
    out = subprocess.run(
        [sys.executable, "-m", "treeik.bench.scaling", json.dumps(spec)],
        capture_output=True,
        text=True,
        check=False,
    )
    if out.returncode != 0:
        from treeik.bench.common import BenchError

        raise BenchError(f"{size.name}, {label}, seed {seed}: the run failed: {out.stderr.strip()[-500:]}")
    m = json.loads(out.stdout)
    return Run(size.name, size.edges, size.obstacles, label, seed, **m)


def run_all(shapes: Sequence[Size], progress: Callable[[str], None] | None = None) -> list[Run]:
    """Every run of the benchmark: each shape's scenarios (generator seeds 1..), ``fast`` on each and
    the report's preset on the first ones."""
    from treeik.generate import generate

    report = report_preset()
    runs: list[Run] = []
    with tempfile.TemporaryDirectory(prefix="treeik-scaling-") as tmp:
        for size in shapes:
            for s in range(1, max(size.fast_seeds, size.report_seeds) + 1):
                text, _ = generate(size.mode, size.size, obstacles=size.obstacles, seed=s, unreachable=size.unreachable)
                path = os.path.join(tmp, f"{size.mode}{size.size}-{s}.txt")
                Path(path).write_text(text, encoding="utf-8")
                if s <= size.fast_seeds:
                    runs.append(run_one(size, path, "fast", "fast", s))
                if s <= size.report_seeds:
                    runs.append(run_one(size, path, report, "report", s))
                os.remove(path)
            if progress is not None:
                mine = [r for r in runs if r.shape == size.name]
                parts = [
                    f"{p} {sum(r.solved for r in mine if r.preset == p)}/{sum(r.preset == p for r in mine)} solved"
                    for p in ("fast", "report")
                ]
                progress(f"{size.name} ({size.edges} edges): " + ", ".join(parts))
    return runs


def _median(values: Sequence[float]) -> float | None:
    return statistics.median(values) if values else None


def summary(runs: Sequence[Run]) -> list[dict[str, Any]]:
    """One row per (shape, preset): medians over the runs (an unsolved run counts as infinitely long
    for the time to the exact pose), the largest peak memory."""
    rows = []
    keys = list(dict.fromkeys((r.shape, r.preset) for r in runs))
    for shape, preset in keys:
        mine = [r for r in runs if r.shape == shape and r.preset == preset]
        to_exact = [r.to_exact if r.to_exact is not None else math.inf for r in mine]
        med = statistics.median(to_exact)
        later = [t for r in mine for t in r.generation_times[1:]]
        rows.append(
            {
                "shape": shape,
                "edges": mine[0].edges,
                "obstacles": mine[0].obstacles,
                "preset": preset,
                "runs": len(mine),
                "solved": sum(r.solved for r in mine),
                "to_exact": med if math.isfinite(med) else None,
                "max_to_exact": max(to_exact) if all(r.solved for r in mine) else None,
                "creation": _median([r.creation for r in mine]),
                "first": _median([r.generation_times[0] for r in mine if r.generation_times]),
                "later": _median(later),
                "generations": max(r.generations for r in mine),
                "peak_mb": max(r.peak_bytes for r in mine) / 2**20,
            }
        )
    return rows


def markdown(runs: Sequence[Run], *, command: str, environment: str, wall_seconds: float, plot: str | None) -> str:
    """The "Scaling" section: what is measured, the command, the table and the plot."""
    rows = summary(runs)
    out = [
        HEADING,
        "",
        "How the time per generation, the time to the exact pose and the peak memory grow with the tree,",
        "for `fast` and for the report's preset (`report`), on full trees of depth 2 to 15 (6 to 65,534",
        "edges, 10 obstacles per level) and chains of 30 and 1,000 edges, all from `treeik generate` (so",
        "each has an exact pose; generator seeds 1, 2, ...; run seed = generator seed). Every run is a",
        "fresh process: **peak memory** is its maximum resident set size (the Python interpreter's own",
        "~60 MB included). **Time to exact**: engine creation plus the generations until every leaf is",
        "within 1e-6 of its target with no violations (median over the runs; — when fewer than half got",
        "there). **Generation 1** is `fast`'s construction (and the polish of what it built);",
        "**later generations** are timed on 3 more generations after the exact pose (or on every",
        "generation after the first if none), with the default number of threads. `fast` stops after",
        "50 generations or 60 s of engine time, the report's preset after 20 generations or 10 s (at",
        "least 4 generations each). Rows marked *no exact pose* use `--unreachable 0.5` (two sibling",
        "targets pulled apart and one pushed out of reach), so every generation breeds, selects and, for",
        "`fast`, polishes up to ten individuals with Levenberg-Marquardt: 4 generations are timed.",
        "",
        *command_block(command, wall_seconds),
        f"Machine: {environment}.",
        "",
        "| shape | edges | obstacles | preset | runs | exact | time to exact (median) | slowest exact run "
        "| engine creation | generation 1 | later generations (median) | peak memory |",
        "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        out.append(
            f"| {r['shape']} | {r['edges']:,} | {r['obstacles']} | {r['preset']} | {r['runs']} "
            f"| {r['solved']}/{r['runs']} | {duration(r['to_exact'])} | {duration(r['max_to_exact'])} "
            f"| {duration(r['creation'])} | {duration(r['first'])} | {duration(r['later'])} | {r['peak_mb']:,.0f} MB |"
        )
    if plot:
        out += ["", f"![Time and peak memory against the number of edges, log-log]({plot})"]
    return "\n".join(out) + "\n"


def plot(runs: Sequence[Run], path: str | Path) -> None:
    """A log-log PNG over the full trees: times against edges (left), peak memory against edges (right)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    rows = [r for r in summary(runs) if r["shape"].startswith("full tree") and "no exact" not in r["shape"]]
    lost = [r for r in summary(runs) if r["shape"].startswith("full tree") and "no exact" in r["shape"]]
    fig = Figure(figsize=(11, 4.4), dpi=110)
    ax_t, ax_m = fig.subplots(1, 2)
    series = [
        ("fast", "to_exact", "fast: time to exact", "o-"),
        ("fast", "first", "fast: generation 1", "s--"),
        ("fast", "later", "fast: later generation", "^:"),
        ("report", "later", "report: generation", "D-"),
    ]
    for preset, key, label, style in series:
        pts = [(r["edges"], r[key]) for r in rows if r["preset"] == preset and r[key]]
        if pts:
            ax_t.plot(*zip(*pts, strict=True), style, label=label, markersize=4)
    pts = [(r["edges"], r["later"]) for r in lost if r["preset"] == "fast" and r["later"]]
    if pts:
        ax_t.plot(*zip(*pts, strict=True), "v-.", label="fast: generation, no exact pose", markersize=4)
    for preset, style in (("fast", "o-"), ("report", "D-")):
        pts = [(r["edges"], r["peak_mb"]) for r in rows if r["preset"] == preset]
        if pts:
            ax_m.plot(*zip(*pts, strict=True), style, label=preset, markersize=4)
    for ax, ylabel in ((ax_t, "seconds"), (ax_m, "peak resident memory (MB)")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("edges (full trees, depth 2 to 15)")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="upper left", fontsize="small")
    fig.suptitle("treeik bench --scaling: time and memory against the size of the tree")
    fig.tight_layout()
    save_png(fig, path)


def command(args: argparse.Namespace) -> str:
    """The ``treeik bench --scaling`` command line that reproduces this run."""
    parts = ["treeik", "bench", "--scaling"]
    if args.quick:
        parts.append("--quick")
    if args.scaling_max_edges is not None:
        parts += ["--scaling-max-edges", str(args.scaling_max_edges)]
    parts += ["--out", str(args.out), "--scaling-plot", str(args.scaling_plot)]
    if args.raw:
        parts += ["--raw", str(args.raw)]
    return " ".join(shlex.quote(p) for p in parts)


def cmd_scaling(args: argparse.Namespace) -> int:
    """Run ``treeik bench --scaling``: every run, then the Markdown section, the plot and (optionally) raw JSON."""
    from treeik.bench import report
    from treeik.bench.common import BenchError, environment

    shapes = sizes(args.scaling_max_edges, args.quick)
    if not shapes:
        raise BenchError(f"--scaling-max-edges {args.scaling_max_edges} leaves no scenario (the smallest has 6 edges)")
    from treeik._files import check_outputs

    args.out, args.scaling_plot = outputs(args.out, args.scaling_plot)
    plot_path: str | None = args.scaling_plot
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        plot_path = None
    check_outputs([args.out, plot_path, args.raw])
    report.section_file_text(args.out)  # an existing --out it cannot update is refused before the runs
    t0 = time.perf_counter()
    runs = run_all(shapes, progress=lambda s: print(s, file=sys.stderr))
    wall = time.perf_counter() - t0
    if args.raw:
        from treeik._atomic import write_atomic

        write_atomic(args.raw, json.dumps([asdict(r) for r in runs], indent=1) + "\n")
        print(f"wrote {for_terminal(str(args.raw))}", file=sys.stderr)
    if plot_path is not None:
        plot(runs, plot_path)
        print(f"wrote {for_terminal(str(plot_path))}", file=sys.stderr)
    else:
        print("no plot: matplotlib is not installed (pip install 'treeik[bench]')", file=sys.stderr)
    rel = os.path.relpath(plot_path, Path(args.out).parent or ".") if plot_path else None
    section = markdown(runs, command=command(args), environment=environment(), wall_seconds=wall, plot=rel)
    report.write_section(args.out, section, heading=HEADING)
    print(f"wrote {for_terminal(str(args.out))} (section '{HEADING}') in {wall:.0f} s", file=sys.stderr)
    return 0


def outputs(out: str | None, plot: str | None) -> tuple[str, str]:
    """The Markdown file and the plot of a scaling run: ``performance.md`` in ``--out`` (a folder; a
    ``.md`` file is the older spelling) or in a new ``bench-scaling-DATE-TIME/``, the plot ``scaling.png``
    beside it unless ``--scaling-plot`` names one."""
    from treeik._files import markdown_output

    md = markdown_output(out, "bench-scaling")
    return str(md), plot if plot is not None else str(md.with_name("scaling.png"))


def add_arguments(b: argparse.ArgumentParser) -> None:
    """The ``--scaling`` options of ``treeik bench``."""
    b.add_argument(
        "--scaling",
        action="store_true",
        help="instead: time and peak memory against the tree's size, 6 to 65,534 edges, fast and report "
        "(writes the 'Scaling' section of performance.md in --out DIR, else in a new bench-scaling-DATE-TIME/; "
        "with --quick only up to 126 edges)",
    )
    b.add_argument("--scaling-max-edges", type=int, metavar="E", help="--scaling: only the scenarios with at most E edges")
    b.add_argument(
        "--scaling-plot",
        metavar="FILE.png",
        help="--scaling: the log-log plot (default: scaling.png beside the Markdown)",
    )


if __name__ == "__main__":
    spec = json.loads(sys.argv[1])
    print(json.dumps(measure(**spec)))

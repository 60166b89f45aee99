"""Tracking runs as every front end makes them: a ``Tracker`` from the tracking parameter table,
driven frame by frame through the one driver (``treeik.driver.run``: a frame is one step), with
observers that keep the frames and show progress, and the figures of a tracked run (docs/format.md,
"Frames JSONL"; docs/algorithm.md, "Tracking")."""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from treeik import driver, schema
from treeik._core import Motion, Scenario, Tracker, TrackFrame

#: A frame counts as exact when it is feasible and its tracking error is at most this.
EXACT = 1e-6
#: A frame "jumps" when some joint turns by more than this many degrees from the previous frame.
JUMP_DEGREES = 20.0


def make_tracker(
    scenario: Scenario,
    motion: Motion | None,
    params: Mapping[str, Any],
    *,
    seed: int | None = None,
    cancel: Any = None,
    initial_pose: Sequence[float] | None = None,
) -> Tracker:
    """A tracker with the tracking parameters ``params`` (names of ``schema.track_parameters()``;
    a None value keeps the default), started from ``initial_pose`` if given (the limb's known
    configuration). The core checks every value (ConfigError naming the field)."""
    given = {k: v for k, v in params.items() if v is not None}
    pose = None if initial_pose is None else [float(a) for a in initial_pose]
    return Tracker(scenario, motion, seed=seed, cancel=cancel, initial_pose=pose, **given)


def motion_frames(motion: Motion | None, fps: float, still_seconds: float = 5.0) -> int:
    """Frames that cover ``motion`` once at ``fps`` (a still scenario: ``still_seconds``)."""
    seconds = motion.duration if motion is not None else still_seconds
    return max(1, math.ceil(seconds * fps - 1e-9))


def written_for(motion: Motion, scenario_arg: str | Path) -> str | None:
    """The scenario ``motion`` was written for (its ``scenario`` line) when that is not
    ``scenario_arg`` (a bundled name or a file, compared by file stem); None when they agree or the
    motion names none."""
    named = motion.scenario
    if not named:
        return None
    given = Path(str(scenario_arg))
    if str(scenario_arg) == named or given.stem == Path(named).stem:
        return None
    return str(named)


def track(
    tracker: Tracker,
    frames: int,
    observers: Sequence[driver.Observer] = (),
    *,
    time_limit: float | None = None,
    cancel: Any = None,
) -> driver.Outcome:
    """Track ``frames`` more frames through the driver (also stopped by ``time_limit`` seconds or
    ``cancel``); observers get each ``TrackFrame`` in ``on_step``."""
    stop = driver.Stop(max_generations=tracker.generation + frames, time_limit=time_limit)
    return driver.run(tracker, stop, observers, cancel)


# ---------------------------------------------------------------- observers
class Frames(driver.Watcher):
    """Streams every frame's JSONL row as it comes, to ``stream`` (a text stream) and ``file`` (an
    ``treeik._atomic.AtomicStream``, put in place by the caller), and keeps only the running
    figures (``summary``, constant memory) and the count (``count``): no row is kept."""

    def __init__(self, stream: TextIO | None = None, file: Any = None) -> None:
        self.stream = stream
        self.file = file
        self.summary = Summary()
        self.count = 0

    def on_step(self, engine: Any, stats: Any) -> None:
        import json

        row = stats.to_dict()
        line = json.dumps(row) + "\n"
        if self.file is not None:
            self.file.write_line(line)
        if self.stream is not None:
            self.stream.write(line)
        self.count += 1
        self.summary.add(row)


class OnFrame(driver.Watcher):
    """Calls ``fn(tracker, frame)`` after every frame."""

    def __init__(self, fn: Callable[[Tracker, TrackFrame], None]) -> None:
        self.fn = fn

    def on_step(self, engine: Any, stats: Any) -> None:
        self.fn(engine, stats)


class Progress(driver.Watcher):
    """A one-line progress indicator on a terminal: frame N of M, the frame's error and the time per
    frame (nothing when the stream is not a terminal)."""

    def __init__(self, label: str, total: int, stream: TextIO | None = None) -> None:
        self.label = label
        self.total = total
        self.stream = stream or sys.stderr
        self.on = self.stream.isatty()
        self.first = 0

    def on_start(self, engine: Any) -> None:
        self.first = int(engine.generation)

    def on_step(self, engine: Any, stats: Any) -> None:
        if not self.on:
            return
        done = int(engine.generation) - self.first
        self.stream.write(
            f"\r{self.label}: frame {done}/{self.total}  error {stats.max_distance:.3g}  "
            f"{stats.milliseconds:.3f} ms  step {stats.step:.2f} deg   "
        )
        self.stream.flush()

    def on_end(self, engine: Any, outcome: driver.Outcome) -> None:
        if self.on:
            self.stream.write("\n")
            self.stream.flush()


# ---------------------------------------------------------------- figures
def joint_changes(scenario: Scenario, angles: Sequence[Sequence[float]]) -> np.ndarray:
    """The largest joint change (degrees, on the circle for free joints) from each frame to the next."""
    a = np.asarray(angles, dtype=float)
    if len(a) < 2:
        return np.zeros(0)
    d = np.abs(np.diff(a, axis=0))
    free = np.array([e.free for e in scenario.edges])
    d[:, free] = np.minimum(d[:, free] % 360.0, 360.0 - d[:, free] % 360.0)
    return np.asarray(d.max(axis=1))


class _Sample:
    """The values of one figure over the frames, in bounded memory: every value while there are at
    most ``capacity`` (percentiles then exact), beyond that a uniform sample of ``capacity`` of them
    (reservoir sampling from a fixed seed, so the same run always prints the same estimate)."""

    def __init__(self, capacity: int, seed: int) -> None:
        import random
        from array import array

        self.capacity = capacity
        self.values = array("d")
        self.seen = 0
        self._rng = random.Random(seed)

    def add(self, v: float) -> None:
        self.seen += 1
        if len(self.values) < self.capacity:
            self.values.append(v)
            return
        j = self._rng.randrange(self.seen)
        if j < self.capacity:
            self.values[j] = v

    @property
    def exact(self) -> bool:
        return self.seen <= self.capacity

    def array(self) -> np.ndarray:
        return np.frombuffer(self.values, dtype=float) if len(self.values) else np.zeros(0)


class Summary:
    """The figures of a tracked run, computed as the rows come (``add``), in constant memory: counts,
    sums and extremes for the means, shares and maxima; the percentiles and the median from a
    bounded sample (``_Sample``: exact up to ``SAMPLE`` frames, beyond that estimated from a uniform
    sample of ``SAMPLE`` frames drawn with a fixed seed). ``figures()`` as ``summarise`` describes."""

    #: Frames whose values are kept for the percentiles: exact up to this many (1.5 MB in all).
    SAMPLE = 65_536

    def __init__(self) -> None:
        self.frames = 0
        self.err_sum = 0.0
        self.err_max = -math.inf
        self.feasible = 0
        self.exact = 0
        self.steps = 0
        self.step_max = 0.0
        self.jumps = 0
        self.swept_crossings = 0
        self.transition_frames = 0
        self.evaluations = 0
        self.ms_sum = 0.0
        self.err = _Sample(self.SAMPLE, 1)
        self.step = _Sample(self.SAMPLE, 2)
        self.ms = _Sample(self.SAMPLE, 3)

    def add(self, row: Mapping[str, Any]) -> None:
        """Count one frame's row (frames-JSONL fields), in order."""
        err, ms = float(row["max_distance"]), float(row["milliseconds"])
        if self.frames > 0:  # the first frame's step is 0 by definition, not a move
            st = float(row["step"])
            self.steps += 1
            self.step_max = max(self.step_max, st)
            self.jumps += st > JUMP_DEGREES
            self.swept_crossings += not row["swept"]
            self.step.add(st)
        self.frames += 1
        self.err_sum += err
        self.err_max = max(self.err_max, err)
        self.feasible += bool(row["feasible"])
        self.exact += bool(row["feasible"] and err <= EXACT)
        self.transition_frames += bool(row.get("transition"))
        self.evaluations += int(row["evaluations"])
        self.ms_sum += ms
        self.err.add(err)
        self.ms.add(ms)

    @property
    def estimated(self) -> bool:
        """Whether the percentiles and the median are estimates (more frames than ``SAMPLE``)."""
        return not self.err.exact

    def figures(self) -> dict[str, float]:
        if not self.frames:
            raise ValueError("summarise: no frames")
        n = self.frames
        err, ms, steps = self.err.array(), self.ms.array(), self.step.array()
        return {
            "frames": float(n),
            # the mean of every value while all are kept (numpy's summation, as before), else the running sum's
            "offline_error": float(err.mean()) if self.err.exact else self.err_sum / n,
            "p95_error": float(np.percentile(err, 95)),
            "max_error": float(self.err_max),
            "feasible": self.feasible / n,
            "exact": self.exact / n,
            "largest_step": float(self.step_max) if self.steps else 0.0,
            "p95_step": float(np.percentile(steps, 95)) if self.steps else 0.0,
            "jumps": float(self.jumps),
            "swept_crossings": float(self.swept_crossings),
            "transition_frames": float(self.transition_frames),
            "evaluations": self.evaluations / n,
            "milliseconds": float(ms.mean()) if self.ms.exact else self.ms_sum / n,
            "median_ms": float(np.median(ms)),
        }


def summarise(scenario: Scenario, rows: Iterable[Mapping[str, Any]]) -> dict[str, float]:
    """The figures of a tracked run (``rows``: frames-JSONL rows, in order; any iterable, read once,
    in constant memory: see :class:`Summary`).

    - ``offline_error``: the mean over frames of the tracking error (the largest leaf distance),
      the dynamic-optimisation measure; ``p95_error`` and ``max_error`` beside it;
    - ``feasible`` and ``exact``: shares of frames;
    - ``largest_step``, ``p95_step``: the largest joint change between consecutive frames (the rows'
      own ``step`` field, degrees), worst and 95th percentile; ``jumps``: steps over 20 degrees;
    - ``swept_crossings``: moves from the previous frame that fail the swept test;
    - ``transition_frames``: frames on a planned transition;
    - ``evaluations``, ``milliseconds`` (mean) and ``median_ms`` per frame.

    The percentiles and the median are exact up to ``Summary.SAMPLE`` frames, estimated from a
    uniform sample of that many frames beyond.
    """
    s = Summary()
    for r in rows:
        s.add(r)
    return s.figures()


def summary_text(label: str, tracker: Tracker, rows: Summary | Iterable[Mapping[str, Any]]) -> str:
    """The summary ``treeik track`` prints: what ran, the error, the motion's continuity, the cost
    (``rows``: a :class:`Summary` of the frames, or their rows)."""
    if not isinstance(rows, Summary):
        acc = Summary()
        for r in rows:
            acc.add(r)
        rows = acc
    n = rows.frames
    what = f"{tracker.budget_evals} evaluations" if tracker.budget_ms is None else f"{tracker.budget_ms:g} ms"
    speed = f", joint speed <= {tracker.max_joint_speed:g} deg/s" if tracker.max_joint_speed is not None else ""
    head = (
        f"{label}: planner {tracker.planner}, seed {tracker.seed}, {n} frames at {tracker.fps:g} fps, "
        f"budget {what} per frame, step <= {tracker.max_step:g} degrees{speed}"
    )
    if not n:
        return head + "\nno frames tracked"
    s = rows.figures()
    about = f" (percentiles from a sample of {Summary.SAMPLE} frames)" if rows.estimated else ""
    return (
        f"{head}\n"
        f"tracking error (largest leaf distance): offline (mean over frames) {s['offline_error']:.3g}, "
        f"95th percentile {s['p95_error']:.3g}, max {s['max_error']:.3g}; frames feasible "
        f"{round(s['feasible'] * n)}/{n}, exact (<= {EXACT:g}) {round(s['exact'] * n)}/{n}\n"
        f"motion: largest step {s['largest_step']:.3g} degrees (95th percentile {s['p95_step']:.3g}), "
        f"{int(s['jumps'])} jumps over {JUMP_DEGREES:g}, {int(s['swept_crossings'])} swept crossings, "
        f"{tracker.transitions} forced transitions ({int(s['transition_frames'])} frames)\n"
        f"per frame: {s['evaluations']:.1f} evaluations, {s['milliseconds']:.3f} ms mean, {s['median_ms']:.3f} ms median{about}"
    )


def parameter_names() -> list[str]:
    """The tracking parameters' names, in the table's order."""
    return [p.name for p in schema.track_parameters()]

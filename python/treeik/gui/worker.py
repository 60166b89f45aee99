"""The workbench's engine work, done in worker threads: building a run's engine, and
advancing it through the one driver (``treeik.driver.run``) while an observer keeps a
snapshot of the drawn individuals of every generation for frames and replay; the bounded
record of statistics kept for export, and where a run first reached an exact pose."""

from __future__ import annotations

import json
import math
import threading
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

import treeik
from treeik import driver
from treeik._core import Scenario
from treeik.gui import pool


def finite(v: Any) -> Any:
    """``v``, or None when it is a non-finite float (JSON has no NaN or infinity)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def stats_dict(s: Any) -> dict[str, Any]:
    """A Statistics as a JSON-safe dict (non-finite numbers become null)."""
    return {k: finite(v) for k, v in s.to_dict().items()}


@dataclass
class Snapshot:
    """The drawn individuals of one generation, kept for replay."""

    generation: int
    evaluations: int
    segments: np.ndarray  # (k, E, 4) float32
    scores: np.ndarray  # (k,)
    violations: np.ndarray  # (k,)
    json_text: str | None = None  # the individuals as JSON, once encoded

    def encoded(self) -> str:
        """The ``individuals`` list as JSON text, made once (in a worker thread, not the event loop:
        at 65,534 edges it takes over 100 ms)."""
        if self.json_text is None:
            self.json_text = json.dumps(self.individuals(), allow_nan=False, separators=(",", ":"))
        return self.json_text

    def individuals(self) -> list[dict[str, Any]]:
        """The snapshot as the ``individuals`` list of a frame."""
        segs = np.round(self.segments.astype(np.float64), 4).tolist()
        return [
            {
                "rank": i,
                "score": finite(float(self.scores[i])),
                "violations": int(self.violations[i]),
                "feasible": bool(self.violations[i] == 0),
                "segments": segs[i],
            }
            for i in range(len(segs))
        ]


def snapshot(engine: Any, visible: int) -> Snapshot:
    """The ``visible`` best individuals of the engine's population, now."""
    pop = engine.top(visible)  # not the whole population: at 65,534 edges its angles are hundreds of MB
    k = min(visible, int(engine.config["population"]), len(pop))
    return Snapshot(
        int(engine.generation),
        int(engine.evaluations),
        np.asarray(engine.segments(k), dtype=np.float32),
        np.asarray(pop.scores[:k], dtype=np.float64).copy(),
        np.asarray(pop.violations[:k]).copy(),
    )


class Replay:
    """The snapshots kept for replay (a bounded window), shared by the event loop and the workers."""

    def __init__(self, keep: int = 1) -> None:
        self.lock = threading.Lock()
        self.snaps: deque[Snapshot] = deque(maxlen=keep)

    def add(self, snap: Snapshot) -> None:
        """Keep ``snap`` (the oldest goes when the window is full)."""
        with self.lock:
            self.snaps.append(snap)

    def find(self, generation: int) -> Snapshot | None:
        """The snapshot of ``generation``, if still kept."""
        with self.lock:
            return next((s for s in self.snaps if s.generation == generation), None)

    def last(self) -> Snapshot:
        """The newest snapshot."""
        with self.lock:
            return self.snaps[-1]

    def kept(self) -> list[int]:
        """First and last kept generation."""
        with self.lock:
            return [self.snaps[0].generation, self.snaps[-1].generation] if self.snaps else [0, 0]

    def clear(self) -> None:
        """Forget every snapshot."""
        with self.lock:
            self.snaps.clear()


class Frames(driver.Watcher):
    """Collects each generation's statistics and snapshot while the driver runs."""

    def __init__(self, visible: int, replay: Replay, closing: Any = None) -> None:
        self.visible = visible
        self.replay = replay
        self.closing = closing
        self.stats: list[Any] = []
        self.last: Snapshot | None = None

    def gone(self) -> bool:
        """Whether the tab went away (nothing will be drawn: no snapshot is worth making)."""
        return self.closing is not None and self.closing.cancelled

    def on_step(self, engine: Any, stats: Any) -> None:
        self.stats.append(stats)
        if self.gone():
            return
        self.last = snapshot(engine, self.visible)
        self.replay.add(self.last)


def build(scenario: Scenario, params: dict[str, Any], seed: int | None, cancel: Any = None) -> Any:
    """A new engine for a run (``params`` may name the preset), on threads of its own: engines
    sharing rayon's global pool would queue behind one tab's long generation. ``cancel`` (the
    tab's closing token) cuts the drawing of its initial population short when the tab goes away."""
    return treeik.Engine(scenario, seed=seed, threads=ENGINE_THREADS, cancel=cancel, **params)


#: Worker threads of each run's engine (its own pool); results do not depend on it.
ENGINE_THREADS = pool.cores()
#: Leaf distance under which a pose counts as exact (as ``Engine.solved`` and the Edit mode).
EXACT_DISTANCE = 1e-6


def advance(
    engine: Any,
    n: int,
    visible: int,
    replay: Replay,
    cancel: Any,
    until_exact: bool = False,
    closing: Any = None,
) -> tuple[list[Any], Snapshot, bool]:
    """Run ``n`` generations through the driver (fewer when ``cancel`` fires, or with ``until_exact``
    when the best feasible pose is exact); their statistics, the last snapshot, and whether the
    token cut the work short (inside a generation, or before it began). Once ``closing`` (the tab's
    closing token) has fired no snapshot is made (a huge tree's takes a while): the last one kept
    is returned, for nobody to draw."""
    frames = Frames(visible, replay, closing)
    stop = driver.Stop(max_generations=engine.generation + n, target_distance=EXACT_DISTANCE if until_exact else None)
    outcome = driver.run(engine, stop, [frames], cancel)
    if frames.gone():
        return frames.stats, frames.last or replay.last(), True
    snap = frames.last or snapshot(engine, visible)
    cancelled = outcome.reason == "cancelled"
    if not cancelled:  # here, in the worker thread (a stopped run's frame is encoded when it is sent, a closed tab's never)
        snap.encoded()
    return frames.stats, snap, cancelled


def is_exact(stats: Any) -> bool:
    """Whether a generation's best feasible pose has every leaf within ``EXACT_DISTANCE`` of its target."""
    return stats.best_feasible_score is not None and stats.best_max_distance <= EXACT_DISTANCE


def first_exact(history: list[Any]) -> dict[str, Any] | None:
    """``{"generation", "milliseconds"}`` of the first exact generation in ``history`` (the engine's
    stepping time up to it), or None."""
    for s in history:
        if is_exact(s):
            return {"generation": int(s.generation), "milliseconds": round(float(s.seconds) * 1000.0, 3)}
    return None


def exact_text(exact: dict[str, Any]) -> str:
    """The line the Run page shows: ``exact pose at generation G (T ms)``."""
    ms = exact["milliseconds"]
    shown = f"{ms:.3g}" if ms < 10 else f"{ms:,.0f}"
    return f"exact pose at generation {exact['generation']} ({shown} ms)"


class Record:
    """The statistics a run keeps for export: generation 0 and the latest generations, at most
    ``MAX_EXPORT_GENERATIONS`` rows in all (older ones are dropped and counted)."""

    def __init__(self, history: list[Any] | None = None, keep: int | None = None) -> None:
        from treeik.gui.protocol import MAX_EXPORT_GENERATIONS

        self.keep = keep or MAX_EXPORT_GENERATIONS
        self.first: Any = None
        self.rest: deque[Any] = deque(maxlen=self.keep - 1)
        self.dropped = 0
        self.extend(history or [])

    def extend(self, stats: list[Any]) -> None:
        """Add the statistics of newly stepped generations."""
        for s in stats:
            if self.first is None:
                self.first = s
                continue
            if len(self.rest) == self.rest.maxlen:
                self.dropped += 1
            self.rest.append(s)

    def rows(self) -> tuple[list[Any], int]:
        """(the kept rows in order, how many generations between them were dropped)."""
        head = [] if self.first is None else [self.first]
        return head + list(self.rest), self.dropped

"""The workbench's engine work, done in worker threads: building a run's engine, and
advancing it through the one driver (``treeik.driver.run``) while an observer keeps a
snapshot of the drawn individuals of every generation for frames and replay."""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

import treeik
from treeik import driver
from treeik._core import Scenario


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
    pop = engine.population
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

    def __init__(self, visible: int, replay: Replay) -> None:
        self.visible = visible
        self.replay = replay
        self.stats: list[Any] = []
        self.last: Snapshot | None = None

    def on_step(self, engine: Any, stats: Any) -> None:
        self.stats.append(stats)
        self.last = snapshot(engine, self.visible)
        self.replay.add(self.last)


def build(scenario: Scenario, params: dict[str, Any], seed: int | None) -> Any:
    """A new engine for a run (``params`` may name the preset)."""
    return treeik.Engine(scenario, seed=seed, **params)


def advance(engine: Any, n: int, visible: int, replay: Replay, cancel: Any) -> tuple[list[Any], Snapshot]:
    """Run ``n`` generations through the driver (fewer when ``cancel`` fires); their statistics and the last snapshot."""
    frames = Frames(visible, replay)
    driver.run(engine, driver.Stop(max_generations=engine.generation + n), [frames], cancel)
    return frames.stats, frames.last or snapshot(engine, visible)

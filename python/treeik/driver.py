"""The one loop that runs an engine: ``run(engine, stop, observers, cancel)`` steps it one
generation at a time until a stopping rule (or a cancel request) says so, and tells the
observers (progress bar, statistics file, checkpoints, the workbench's frames) what happened.

Every front end runs through it: ``treeik run`` and ``solve``, the benchmark, the sweep's
workers and the workbench. The engine steps, this loop decides when to stop (docs/algorithm.md).
"""

from __future__ import annotations

import contextlib
import math
import os
import select
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TextIO, runtime_checkable

from treeik._core import CancelToken, ConfigError

#: Why a run ended, in the order the rules are checked before each generation.
REASONS = ("cancelled", "target-distance", "max-generations", "max-evaluations", "time-limit")


@dataclass(frozen=True)
class Stop:
    """When a run ends: whichever limit is reached first, checked before every generation.

    ``target_distance``: every leaf of the best feasible pose within this distance of its
    target; ``time_limit``: seconds of wall time since the run started. A ``None`` limit is off.
    """

    max_generations: int | None = None
    max_evaluations: int | None = None
    time_limit: float | None = None
    target_distance: float | None = None

    def __post_init__(self) -> None:
        for name in ("max_generations", "max_evaluations"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
                raise ConfigError(f"{name}: must be a whole number >= 0, got {v!r}")
        for name in ("time_limit", "target_distance"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0):
                raise ConfigError(f"{name}: must be a finite number >= 0, got {v!r}")

    @property
    def bounded(self) -> bool:
        """Whether some limit ends the run even if it never reaches its target."""
        return any(v is not None for v in (self.max_generations, self.max_evaluations, self.time_limit))


@dataclass(frozen=True)
class Outcome:
    """How a run ended: the ``reason`` (one of ``REASONS``), where the engine stands and what this call did."""

    reason: str
    generation: int
    evaluations: int
    seconds: float  # wall time of this call (from ``started`` when given)
    steps: int  # generations stepped by this call
    solved: bool  # the target distance (when one was given) is met

    def to_dict(self) -> dict[str, Any]:
        """The outcome as a JSON-ready dict."""
        return {
            "reason": self.reason,
            "generation": self.generation,
            "evaluations": self.evaluations,
            "seconds": self.seconds,
            "steps": self.steps,
            "solved": self.solved,
        }


@runtime_checkable
class Steppable(Protocol):
    """What the driver runs: the core's ``treeik.Engine``, a Python strategy's
    ``treeik.strategy.PythonEngine`` and the tracker (``treeik.Tracker``, one frame a step) all are one.

    ``step(n)`` advances ``n`` steps and returns what each produced (statistics, frames);
    ``set_cancel(token)`` makes the steps look at ``token`` (a ``CancelToken``, or None for
    none) so that a long one stops within a slice, and ``interrupted`` says whether the last
    step was cut short that way; ``solved(distance)`` whether every leaf is within ``distance``."""

    @property
    def generation(self) -> int: ...
    @property
    def evaluations(self) -> int: ...
    @property
    def interrupted(self) -> bool: ...
    def step(self, n: int, /) -> Sequence[Any]: ...
    def solved(self, target_distance: float, /) -> bool: ...
    def set_cancel(self, cancel: CancelToken | None, /) -> None: ...


#: The members of :class:`Steppable`, which ``isinstance(engine, Steppable)`` looks for (asked directly:
#: a runtime protocol check costs about 50 microseconds a run, a fifth of a small solve).
_STEPPABLE = ("generation", "evaluations", "interrupted", "step", "solved", "set_cancel")


def _steppable(engine: Any) -> Steppable:
    missing = [m for m in _STEPPABLE if not hasattr(engine, m)]
    if missing:
        raise ConfigError(f"engine: {type(engine).__name__} cannot be driven: it has no {', '.join(missing)}")
    return engine  # type: ignore[no-any-return]


class Observer(Protocol):
    """What a run tells its watchers; subclass :class:`Watcher` to implement only some."""

    def on_start(self, engine: Any) -> None: ...
    def on_step(self, engine: Any, stats: Any) -> None: ...
    def on_end(self, engine: Any, outcome: Outcome) -> None: ...


class Watcher:
    """An observer that does nothing; override the methods you need."""

    def on_start(self, engine: Any) -> None:
        """Called once before the first generation."""

    def on_step(self, engine: Any, stats: Any) -> None:
        """Called after each generation with its statistics."""

    def on_end(self, engine: Any, outcome: Outcome) -> None:
        """Called once when the run ends (also when it is interrupted by Ctrl+C)."""


def _reason(engine: Steppable, stop: Stop, cancel: Any, t0: float) -> str | None:
    if cancel is not None and cancel.cancelled:
        return "cancelled"
    if stop.target_distance is not None and engine.solved(stop.target_distance):
        return "target-distance"
    if stop.max_generations is not None and engine.generation >= stop.max_generations:
        return "max-generations"
    if stop.max_evaluations is not None and engine.evaluations >= stop.max_evaluations:
        return "max-evaluations"
    if stop.time_limit is not None and time.perf_counter() - t0 >= stop.time_limit:
        return "time-limit"
    return None


def run(
    engine: Steppable,
    stop: Stop,
    observers: Sequence[Observer] = (),
    cancel: Any = None,
    *,
    started: float | None = None,
) -> Outcome:
    """Step ``engine`` one generation at a time until ``stop`` or ``cancel`` (a ``CancelToken``) says so.

    The rules are checked before every generation in the order of ``REASONS``, so a run
    that is already solved steps no generation. ``started`` (a ``time.perf_counter()``
    value) is when the time limit starts counting: by default, now. On Ctrl+C the
    observers still get ``on_end`` (reason ``cancelled``) before the interrupt goes on.
    """
    if not stop.bounded and cancel is None:
        raise ConfigError(
            "stop: give max_generations, max_evaluations or time_limit (or a cancel token), else the run may never end"
        )
    engine = _steppable(engine)
    t0 = time.perf_counter() if started is None else started
    watch = _Watchdog(cancel, None if stop.time_limit is None else t0 + stop.time_limit)
    # the engine then also stops inside a long step (at its next slice)
    engine.set_cancel(watch.token if watch.token is not None else cancel)
    limits = getattr(engine, "set_limits", None)  # a Python strategy's: enforced inside its own code too
    if limits is not None:
        limits(stop.max_evaluations, None if stop.time_limit is None else t0 + stop.time_limit)
    for o in observers:
        o.on_start(engine)
    steps = 0
    reason: str | None = None
    try:
        while reason is None:
            reason = _reason(engine, stop, cancel, t0)
            if reason is not None:
                break
            for stats in engine.step(1):
                for o in observers:
                    o.on_step(engine, stats)
            steps += 1
            if engine.interrupted:
                # a Python strategy says which limit stopped it inside its code
                reason = getattr(engine, "stop_reason", None) or ("time-limit" if watch.timed_out else "cancelled")
    except KeyboardInterrupt:
        _end(engine, observers, "cancelled", stop, t0, steps)
        raise
    finally:
        watch.close()
        if watch.token is not None:
            engine.set_cancel(cancel)  # later steps look at the caller's token again, not the spent watchdog's
        if limits is not None:
            limits(None, None)
    return _end(engine, observers, reason, stop, t0, steps)


class Interrupted(KeyboardInterrupt):
    """Ctrl+C while :func:`build` made an engine. ``engine`` is the engine as the interrupt left it
    (for the core's engine: the initial population drawn so far, best first, at least one individual;
    its next step draws the rest; None for ``Engine.load`` cut short, which keeps nothing), ``token``
    the cancel token that fired."""

    def __init__(self, engine: Any, token: Any) -> None:
        super().__init__()
        self.engine = engine
        self.token = token


def build(make: Callable[[Any], Any], *, time_limit: float | None = None, started: float | None = None) -> Any:
    """``make(token)``, the engine built while a watchdog fires ``token`` (a ``CancelToken``, or None
    when there is nothing to watch) on Ctrl+C and at ``time_limit`` seconds after ``started`` (a
    ``time.perf_counter()`` value; by default now), so that a long construction stops within a slice.

    Cut short by the time limit, the engine is returned as it is (a run driven with the same limit
    then ends at once, reason ``time-limit``); by Ctrl+C, :class:`Interrupted` is raised carrying it.
    Either way the engine keeps its best pose so far; ``make`` may also give None, as
    ``Engine.load(..., cancel=token)`` does when it is cut short (the checkpoint still holds the
    run). Afterwards the engine looks at no token (as after ``set_cancel(None)``); :func:`run` gives
    it its own."""
    t0 = time.perf_counter() if started is None else started
    watch = _Watchdog(None, None if time_limit is None else t0 + time_limit)
    hits: list[int] = []
    old: Any = None
    main = threading.current_thread() is threading.main_thread()
    if main and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        # Ctrl+C must not raise inside the construction's call (wherever it lands, the engine
        # would be lost): note it, the watchdog fires the token, and it is raised here after.
        old = signal.signal(signal.SIGINT, lambda signum, frame: hits.append(signum))
    try:
        engine = make(watch.token)
    finally:
        watch.close()
        if old is not None:
            signal.signal(signal.SIGINT, old)
    if engine is not None and watch.token is not None:
        _steppable(engine).set_cancel(None)
    if hits:
        raise Interrupted(engine, watch.token)
    return engine


@contextlib.contextmanager
def deferred_interrupt() -> Iterator[None]:
    """Ctrl+C inside the block is held back until its end (then ``KeyboardInterrupt`` is raised), so
    that writing a result is never cut in the middle (writing a 65,534-edge solution takes a second).
    Only in the main thread with Python's default handler; elsewhere the block runs as it is."""
    hits: list[int] = []
    old: Any = None
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        old = signal.signal(signal.SIGINT, lambda signum, frame: hits.append(signum))
    try:
        yield
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
    if hits:
        raise KeyboardInterrupt


class _Watchdog:
    """Fires a cancel token while the core is inside a long step: at the time limit, on Ctrl+C
    (SIGINT reaches Python only between steps, so its wake-up byte is read here), or when the
    caller's own token fires. ``token`` is None when there is nothing to watch."""

    _POLL = 0.01  # seconds between looks at the caller's token

    def __init__(self, cancel: Any, deadline: float | None) -> None:
        from treeik._core import CancelToken

        self.cancel = cancel
        self.deadline = deadline
        self.timed_out = False
        self.token: Any = None
        self._old_fd: int | None = None
        self._pair: tuple[socket.socket, socket.socket] | None = None
        self._thread: threading.Thread | None = None
        main = threading.current_thread() is threading.main_thread()
        if deadline is None and not main:
            return  # the caller's token is already the engine's, nothing more to watch
        self.token = CancelToken()
        r, w = socket.socketpair()
        r.setblocking(False)
        w.setblocking(False)
        self._pair = (r, w)
        if main:
            try:
                self._old_fd = signal.set_wakeup_fd(w.fileno(), warn_on_full_buffer=False)
            except ValueError:  # not settable here (e.g. an embedding interpreter)
                self._old_fd = None
        self._thread = threading.Thread(target=self._watch, name="treeik-watchdog", daemon=True)
        self._thread.start()

    def _watch(self) -> None:
        assert self._pair is not None
        r = self._pair[0]
        while True:
            timeout = None if self.cancel is None else self._POLL
            if self.deadline is not None:
                left = max(0.0, self.deadline - time.perf_counter())
                timeout = left if timeout is None else min(timeout, left)
            ready, _, _ = select.select([r], [], [], timeout)
            if ready:
                data = r.recv(512)
                if b"\xff" in data:  # close()
                    return
                if bytes([signal.SIGINT]) in data:
                    self.token.cancel()
            if self.cancel is not None and self.cancel.cancelled:
                self.token.cancel()
            if self.deadline is not None and time.perf_counter() >= self.deadline:
                self.deadline = None  # fires once
                if not self.token.cancelled:
                    self.timed_out = True
                    self.token.cancel()

    def close(self) -> None:
        if self._pair is None:
            return
        if self._old_fd is not None:
            signal.set_wakeup_fd(self._old_fd)
        r, w = self._pair
        try:
            w.send(b"\xff")
        except OSError:
            pass
        if self._thread is not None:
            self._thread.join()
        r.close()
        w.close()
        self._pair = None


def _end(engine: Steppable, observers: Sequence[Observer], reason: str, stop: Stop, t0: float, steps: int) -> Outcome:
    solved = stop.target_distance is not None and bool(engine.solved(stop.target_distance))
    outcome = Outcome(reason, int(engine.generation), int(engine.evaluations), time.perf_counter() - t0, steps, solved)
    for o in observers:
        o.on_end(engine, outcome)
    return outcome


# ---------------------------------------------------------------- observers the front ends share
class Progress(Watcher):
    """A one-line progress indicator on a terminal (nothing when the stream is not one)."""

    def __init__(self, label: str, total: int | None = None, stream: TextIO | None = None) -> None:
        self.label = label
        self.total = total
        self.stream = stream or sys.stderr
        self.on = self.stream.isatty()

    def on_step(self, engine: Any, stats: Any) -> None:
        if not self.on:
            return
        part = f"{stats.generation}/{self.total}" if self.total else f"{stats.generation}"
        best = stats.best_feasible_score
        shown = "-" if best is None else f"{best:.6g}"
        self.stream.write(f"\r{self.label}: generation {part}  best feasible {shown}   ")
        self.stream.flush()

    def on_end(self, engine: Any, outcome: Outcome) -> None:
        if self.on:
            self.stream.write("\n")
            self.stream.flush()


class StatisticsFile(Watcher):
    """Writes the engine's whole history to a CSV or JSONL file (``treeik.statsio``) at the end
    and, with ``every``, each time the generation is a multiple of it."""

    def __init__(self, path: str | os.PathLike[str], every: int | None = None, extra: dict[str, Any] | None = None) -> None:
        from treeik.statsio import stats_format

        stats_format(path)  # refuse a bad extension before the run starts
        self.path = path
        self.every = every
        self.extra = extra

    def write(self, engine: Any) -> None:
        """Write the file now."""
        from treeik.statsio import write_stats

        write_stats(self.path, engine.history, {"seed": engine.seed, **(self.extra or {})})

    def on_step(self, engine: Any, stats: Any) -> None:
        if self.every and engine.generation % self.every == 0:
            self.write(engine)

    def on_end(self, engine: Any, outcome: Outcome) -> None:
        self.write(engine)


class Checkpoints(Watcher):
    """Saves the engine (``engine.save``) at the end and, with ``every``, each multiple of it."""

    def __init__(self, path: str | os.PathLike[str], every: int | None = None) -> None:
        self.path = path
        self.every = every

    def on_step(self, engine: Any, stats: Any) -> None:
        if self.every and engine.generation % self.every == 0:
            engine.save(self.path)

    def on_end(self, engine: Any, outcome: Outcome) -> None:
        engine.save(self.path)


class OnStep(Watcher):
    """Calls ``fn(engine, stats)`` after every generation."""

    def __init__(self, fn: Callable[[Any, Any], None]) -> None:
        self.fn = fn

    def on_step(self, engine: Any, stats: Any) -> None:
        self.fn(engine, stats)

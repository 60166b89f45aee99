"""The workbench's Track mode, server side: its messages (pydantic models) and their handlers
(docs/gui.md, "Track mode").

A tab's tracker (``treeik.Tracker``) follows a bundled motion frame by frame, or the targets and
the start point the page drags on the board. Every frame is one ``Tracker.step()`` in a worker
thread (it releases the GIL), never on the event loop; one tracker call runs at a time. Dragging is
coalesced: a ``track_drag`` only records the newest position, and one task solves whatever position
is newest when the previous frame is done, so a fast mouse never queues work.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import time
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Field, PlainValidator

from treeik import render
from treeik._core import TRACK_STRATEGIES, Motion, Scenario, Tracker, TreeikError, forward_kinematics
from treeik.bundled import bundled_motion_path, bundled_motions, bundled_scenarios
from treeik.gui import exports
from treeik.gui import protocol as P
from treeik.gui.protocol import ProtocolError
from treeik.gui.worker import finite

if TYPE_CHECKING:
    from treeik.gui.session import Run

log = logging.getLogger("treeik.gui.track")

# ---------------------------------------------------------------- limits
#: Message types of Track mode a client may send.
TRACK_TYPES = ("track_motions", "track_load", "track_play", "track_pause", "track_drag", "track_release", "track_export")
#: Per-frame budget bounds: evaluations ...
MAX_BUDGET_EVALS = 100_000
#: ... or milliseconds.
MAX_BUDGET_MS = 1000.0
#: Default per-frame budget (evaluations; the same as ``treeik track``).
DEFAULT_BUDGET_EVALS = 100
#: Frames per second of a track run.
MIN_FPS, MAX_FPS = 1.0, 240.0
#: Population of the tracker's evolution stage.
MAX_TRACK_POPULATION = 1000
#: Frames one ``track_play`` may ask for.
MAX_PLAY_FRAMES = 100_000
#: Frames kept for the exports and the page's time slider: at most this many ...
MAX_KEPT_FRAMES = 10_000
#: ... and at most this many numbers (angles, targets, start) in all.
MAX_KEPT_NUMBERS = 2_000_000
#: The animation export draws at most the last this many frames (60 s at 30 fps).
MAX_ANIMATION_FRAMES = 1800
#: Largest board coordinate a message may carry (the board's own size is checked too).
MAX_COORD = 1e6
#: Track exports.
TRACK_EXPORTS = ("frames-jsonl", "animation-svg")
#: Worker threads of one tracker: one, so that two tabs tracking share the machine's 2 cores.
TRACK_THREADS = 1


def limits() -> dict[str, Any]:
    """Track mode's bounds, as the page and docs/gui.md show them."""
    return {
        "max_budget_evals": MAX_BUDGET_EVALS,
        "max_budget_ms": MAX_BUDGET_MS,
        "default_budget_evals": DEFAULT_BUDGET_EVALS,
        "min_fps": MIN_FPS,
        "max_fps": MAX_FPS,
        "max_population": MAX_TRACK_POPULATION,
        "max_play_frames": MAX_PLAY_FRAMES,
        "max_kept_frames": MAX_KEPT_FRAMES,
        "max_kept_numbers": MAX_KEPT_NUMBERS,
        "max_animation_frames": MAX_ANIMATION_FRAMES,
        "strategies": list(TRACK_STRATEGIES),
    }


# ---------------------------------------------------------------- message models
Coord = Annotated[float, Field(ge=-MAX_COORD, le=MAX_COORD, allow_inf_nan=False)]


def _target(v: Any) -> int | str:
    """A dragged point: ``"start"`` or a target's index (0 based, the scenario's target order)."""
    if v == "start" or (isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= P.MAX_EDGES):
        return v  # type: ignore[no-any-return]
    raise ValueError(f'must be "start" or a target index from 0 to {P.MAX_EDGES}, got {P._show(v)}')


class TrackMotions(P._Message):
    """``track_motions``: the bundled motions (and scenarios) the page may choose from."""

    type: Literal["track_motions"]


class TrackLoad(P._Message):
    """``track_load``: a new tracker on a bundled motion (and the scenario it goes with, unless
    ``scenario`` names another), or on a still scenario whose targets the page drags (``motion`` null)."""

    type: Literal["track_load"]
    motion: Annotated[str, Field(max_length=P.MAX_NAME_CHARS)] | None = None
    scenario: Annotated[P.Bundled | P.Cli | P.Upload, Field(discriminator="source")] | None = None
    strategy: Literal[tuple(TRACK_STRATEGIES)] = "predict"  # type: ignore[valid-type]
    budget_evals: Annotated[int, Field(strict=True, ge=1, le=MAX_BUDGET_EVALS)] | None = None
    budget_ms: Annotated[float, Field(gt=0, le=MAX_BUDGET_MS, allow_inf_nan=False)] | None = None
    seed: P.Seed = None
    fps: Annotated[float, Field(ge=MIN_FPS, le=MAX_FPS, allow_inf_nan=False)] = 30.0
    population: Annotated[int, Field(strict=True, ge=2, le=MAX_TRACK_POPULATION)] = 16


class TrackPlay(P._Message):
    """``track_play``: track this many frames (default: the motion's duration), paced at the fps."""

    type: Literal["track_play"]
    frames: Annotated[int, Field(strict=True, ge=1, le=MAX_PLAY_FRAMES)] | None = None


class TrackPause(P._Message):
    """``track_pause``: stop playing after the frame in progress."""

    type: Literal["track_pause"]


class TrackDrag(P._Message):
    """``track_drag``: move a target (by index) or the start point to (x, y); the limb follows."""

    type: Literal["track_drag"]
    target: Annotated[int | str, PlainValidator(_target)]
    x: Coord
    y: Coord


class TrackRelease(P._Message):
    """``track_release``: give the dragged targets and start point back to the motion (or the scenario)."""

    type: Literal["track_release"]


class TrackExport(P._Message):
    """``track_export``: the frames JSONL or the animation (animated SVG); answered by ``export``."""

    type: Literal["track_export"]
    what: Literal[TRACK_EXPORTS]  # type: ignore[valid-type]


MESSAGES: dict[str, type[P._Message]] = {
    "track_motions": TrackMotions,
    "track_load": TrackLoad,
    "track_play": TrackPlay,
    "track_pause": TrackPause,
    "track_drag": TrackDrag,
    "track_release": TrackRelease,
    "track_export": TrackExport,
}
assert tuple(MESSAGES) == TRACK_TYPES
P.register(MESSAGES)


# ---------------------------------------------------------------- motions
def motion_about(name: str) -> str:
    """The first comment line of a bundled motion file, without its ``treeik motion:`` prefix."""
    for line in bundled_motion_path(name).read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            text = line.lstrip("#").strip()
            return text.split(":", 1)[1].strip() if text.lower().startswith("treeik motion:") else text
    return ""


def load_motion(name: str) -> Motion:
    """A bundled motion by name, labelled by its name (its messages never show the server's paths)."""
    return Motion.parse(bundled_motion_path(name).read_bytes(), name=f"{name}.txt")


def motion_list() -> list[dict[str, Any]]:
    """The bundled motions: name, the scenario they go with, duration, looping, moving parts, one line about each."""
    out = []
    for name in bundled_motions():
        m = load_motion(name)
        out.append(
            {
                "name": name,
                "scenario": m.scenario,
                "duration": m.duration,
                "looping": m.looping,
                "parts": list(m.parts),
                "about": motion_about(name),
            }
        )
    return out


# ---------------------------------------------------------------- frames
@dataclass
class Built:
    """A new tracker and what the page needs about it."""

    tracker: Tracker
    scenario: Scenario
    ref: P.ScenarioRef
    motion: dict[str, Any] | None


def frame_payload(tracker: Tracker, lengths: np.ndarray, source: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """Step the tracker once: (the frames-JSONL row, the ``track_frame`` message with the limb's segments)."""
    frame = tracker.step()
    row = frame.to_dict()
    segments = forward_kinematics(tracker.scenario.paths, lengths, frame.angles, tuple(frame.start))
    msg = {k: finite(v) for k, v in row.items() if k != "angles"}
    msg.update(type="track_frame", source=source, segments=np.round(segments, 5).tolist(), interrupted=frame.interrupted)
    return row, msg


class TrackSession:
    """One tab's Track mode: its tracker, the frames kept, playing and dragging."""

    def __init__(self, run: Run) -> None:
        self.run = run
        self.lock = asyncio.Lock()  # one tracker call at a time
        self.built: Built | None = None
        self.lengths = np.zeros(0)
        self.rows: deque[dict[str, Any]] = deque(maxlen=1)
        self.state = "idle"  # idle | playing
        self.remaining = 0
        self.play_task: asyncio.Task[None] | None = None
        self.pending: tuple[int | str, float, float] | None = None  # the newest drag not yet solved
        self.drag_task: asyncio.Task[None] | None = None
        self.stop_reason: str | None = None  # why playing ends early (paused, drag, ...)
        self.epoch = 0  # bumped by each track_load: work for an older tracker is dropped
        self.drags = 0  # drag messages received for this tracker
        self.solved_drags = 0  # drag frames solved (fewer when positions were coalesced)

    def handlers(self) -> dict[str, Any]:
        """Track mode's message handlers, by type."""
        return {
            "track_motions": self.on_motions,
            "track_load": self.on_load,
            "track_play": self.on_play,
            "track_pause": self.on_pause,
            "track_drag": self.on_drag,
            "track_release": self.on_release,
            "track_export": self.on_export,
        }

    # ------------------------------------------------------------ helpers
    def _alive(self) -> bool:
        return self.run in self.run.bench.runs

    def _need(self) -> Built:
        if self.built is None:
            raise ProtocolError("load a motion or a scenario in Track mode first (track_load)")
        return self.built

    async def _in_worker(self, fn: Any, *args: Any) -> Any:
        async with self.lock:
            return await self.run.loop.run_in_executor(self.run.bench.executor, fn, *args)

    async def _step(self, epoch: int, source: str, override: tuple[int | str, float, float] | None = None) -> bool:
        """One frame in a worker thread (after ``override`` moves a target or the start); sends it. False when stale."""
        built = self.built
        if built is None or epoch != self.epoch:
            return False

        def work() -> tuple[dict[str, Any], dict[str, Any]]:
            if override is not None:
                what, x, y = override
                if what == "start":
                    built.tracker.set_start((x, y))
                else:
                    built.tracker.set_target(int(what), (x, y))
            return frame_payload(built.tracker, self.lengths, source)

        row, msg = await self._in_worker(work)
        if epoch != self.epoch:
            return False
        self.rows.append(row)
        msg["kept"] = len(self.rows)
        await self.run.send(msg)
        return True

    def _state_msg(self, reason: str | None = None) -> dict[str, Any]:
        msg: dict[str, Any] = {"type": "track_state", "state": self.state, "remaining": self.remaining}
        if self.built is not None:
            msg["frame"] = int(self.rows[-1]["frame"]) if self.rows else -1
        if reason is not None:
            msg["reason"] = reason
        return msg

    async def halt(self, reason: str = "paused") -> bool:
        """Stop playing (after the frame in progress); True when something was playing."""
        if self.state == "playing":
            self.stop_reason = reason
        self.remaining = 0
        task, self.play_task = self.play_task, None
        if task is None or task.done():
            return False
        try:
            await task
        except asyncio.CancelledError:
            pass
        return True

    # ------------------------------------------------------------ handlers
    async def on_motions(self, msg: TrackMotions) -> None:
        motions = await self.run.loop.run_in_executor(self.run.bench.executor, motion_list)
        await self.run.send({"type": "track_motions", "motions": motions, "scenarios": bundled_scenarios(), "limits": limits()})

    def _build(self, msg: TrackLoad) -> Built:
        motion: Motion | None = None
        info: dict[str, Any] | None = None
        if msg.motion is not None:
            if msg.motion not in bundled_motions():
                raise ProtocolError(
                    f"no bundled motion named {P._show(msg.motion)}; choose one of: {', '.join(bundled_motions())}", "motion"
                )
            motion = load_motion(msg.motion)
            info = {"name": msg.motion, "scenario": motion.scenario, "duration": motion.duration, "looping": motion.looping}
        if msg.scenario is not None:
            ref = P.scenario_ref(msg.scenario, self.run.bench.bundled(), self.run.bench.cli_name)
        elif motion is not None and motion.scenario in self.run.bench.bundled():
            ref = P.ScenarioRef("bundled", str(motion.scenario))
        else:
            raise ProtocolError("name a scenario: the motion does not name a bundled one", "scenario")
        sc = self.run.bench.load(ref)
        if sc.dof > P.MAX_EDGES:
            raise ProtocolError(f"the scenario has {sc.dof} edges; the workbench tracks at most {P.MAX_EDGES}", "scenario")
        if motion is not None:
            try:
                motion.check(sc)
            except TreeikError as e:
                raise ProtocolError(f"motion {msg.motion} does not fit scenario {ref.name}: {e}", "motion") from None
        if msg.budget_evals is not None and msg.budget_ms is not None:
            raise ProtocolError("give budget_evals or budget_ms, not both", "budget_ms")
        budget: dict[str, Any] = {"budget_ms": msg.budget_ms} if msg.budget_ms is not None else {}
        if not budget:
            budget["budget_evals"] = msg.budget_evals or DEFAULT_BUDGET_EVALS
        tracker = Tracker(
            sc,
            motion,
            strategy=msg.strategy,
            seed=msg.seed,
            fps=msg.fps,
            population=msg.population,
            threads=TRACK_THREADS,
            **budget,
        )
        return Built(tracker, sc, ref, info)

    async def on_load(self, msg: TrackLoad) -> None:
        await self.halt("replaced")
        self.pending = None
        built = await self.run.loop.run_in_executor(self.run.bench.executor, self._build, msg)
        async with self.lock:  # a drag frame of the old tracker may still be running
            self.epoch += 1
            self.built = built
        sc, tracker = built.scenario, built.tracker
        self.lengths = np.array([e.length for e in sc.edges], dtype=float)
        per_frame = sc.dof + 2 * len(sc.targets) + 2 + 8
        self.rows = deque(maxlen=max(1, min(MAX_KEPT_FRAMES, MAX_KEPT_NUMBERS // per_frame)))
        self.state, self.remaining, self.drags, self.solved_drags = "idle", 0, 0, 0
        motion = built.motion
        frames = max(1, math.ceil(motion["duration"] * tracker.fps - 1e-9)) if motion else None
        await self.run.send(
            {
                "type": "track_loaded",
                "scenario": _summary(sc, built.ref),
                "motion": motion,
                "strategy": tracker.strategy,
                "budget_evals": tracker.budget_evals,
                "budget_ms": tracker.budget_ms,
                "seed": str(tracker.seed),
                "fps": tracker.fps,
                "frames": frames,
                "kept_frames": self.rows.maxlen,
            }
        )
        await self._step(self.epoch, "load")

    async def on_play(self, msg: TrackPlay) -> None:
        built = self._need()
        if self.state == "playing":
            raise ProtocolError("Track mode is already playing; pause it first")
        if msg.frames is not None:
            n = msg.frames
        elif built.motion is not None:
            n = max(1, math.ceil(built.motion["duration"] * built.tracker.fps - 1e-9))
        else:
            n = max(1, math.ceil(5 * built.tracker.fps))  # a still scenario: five seconds
        self.state, self.remaining = "playing", n
        await self.run.send(self._state_msg())
        self.play_task = asyncio.create_task(self._play(self.epoch))

    async def _play(self, epoch: int) -> None:
        reason = "finished"
        try:
            interval = 1.0 / self._need().tracker.fps
            while self.remaining > 0 and self._alive():
                started = time.monotonic()
                if not await self._step(epoch, "play"):
                    reason = "replaced"
                    break
                self.remaining -= 1
                self.run.last_activity = time.monotonic()
                pause = interval - (time.monotonic() - started)
                if pause > 0 and self.remaining > 0:
                    await asyncio.sleep(pause)
            if self.stop_reason is not None:
                reason = self.stop_reason
        except asyncio.CancelledError:
            raise
        except Exception as e:  # a bug must not end the playback silently
            log.exception("treeik gui: tracking failed")
            reason = "failed"
            await self.run.error(f"tracking failed: {type(e).__name__}: {e}", "track_play")
        finally:
            self.state, self.remaining, self.stop_reason = "idle", 0, None
        if epoch == self.epoch:
            await self.run.send(self._state_msg(reason))

    async def on_pause(self, msg: TrackPause) -> None:
        self._need()
        if self.state == "playing":
            await self.halt("paused")  # the play loop ends after its frame and reports why
        else:
            await self.run.send(self._state_msg("not playing"))

    async def on_drag(self, msg: TrackDrag) -> None:
        built = self._need()
        sc = built.scenario
        if msg.target != "start" and not 0 <= msg.target < len(sc.targets):
            raise ProtocolError(f'target must be "start" or a target index from 0 to {len(sc.targets) - 1}', "target")
        if not 0 <= msg.x <= sc.width:
            raise ProtocolError(f"x must be on the board, between 0 and {sc.width:g}", "x")
        if not 0 <= msg.y <= sc.height:
            raise ProtocolError(f"y must be on the board, between 0 and {sc.height:g}", "y")
        if self.state == "playing":
            await self.halt("drag")
        self.drags += 1
        self.pending = (msg.target, float(msg.x), float(msg.y))  # a newer position replaces an unsolved one
        if self.drag_task is None or self.drag_task.done():
            self.drag_task = asyncio.create_task(self._drag(self.epoch))

    async def _drag(self, epoch: int) -> None:
        try:
            while self.pending is not None and epoch == self.epoch and self._alive():
                override, self.pending = self.pending, None
                if await self._step(epoch, "drag", override):
                    self.solved_drags += 1
                self.run.last_activity = time.monotonic()
        except asyncio.CancelledError:
            raise
        except Exception as e:
            log.exception("treeik gui: a drag frame failed")
            self.pending = None
            await self.run.error(f"tracking failed: {type(e).__name__}: {e}", "track_drag")

    async def on_release(self, msg: TrackRelease) -> None:
        built = self._need()
        if self.state == "playing":
            await self.halt("release")
        self.pending = None
        async with self.lock:
            built.tracker.clear_overrides()
        await self._step(self.epoch, "release")

    async def on_export(self, msg: TrackExport) -> None:
        built = self._need()
        rows = list(self.rows)
        name = exports.stem(built.ref.name) + (f"-{built.motion['name']}" if built.motion else "") + f"-{built.tracker.strategy}"
        if msg.what == "frames-jsonl":
            text = "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows)
            filename, mime = f"{name}-frames.jsonl", "application/x-ndjson"
        else:
            shown = rows[-MAX_ANIMATION_FRAMES:]
            title = f"{built.ref.name}" + (f" + {built.motion['name']}" if built.motion else "") + f", {built.tracker.strategy}"
            text = await self.run.loop.run_in_executor(
                self.run.bench.executor, lambda: render.animation(built.scenario, shown, title=title)
            )
            filename, mime = f"{name}-animation.svg", "image/svg+xml"
        await self.run.send({"type": "export", "what": msg.what, "filename": filename, "mime": mime, "text": text})


def _summary(sc: Scenario, ref: P.ScenarioRef) -> dict[str, Any]:
    from treeik.gui.session import scenario_summary

    return scenario_summary(sc, ref)


def attach(run: Run) -> TrackSession:
    """Give a run's socket Track mode's message handlers."""
    session = TrackSession(run)
    run.handlers.update(session.handlers())
    return session

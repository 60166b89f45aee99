"""The workbench's Track mode, server side: its messages (pydantic models built from the tracking
parameter table) and their handlers (docs/gui.md, "Track mode").

A tab's tracker (``treeik.Tracker``, made by ``tracking.make_tracker``) follows a bundled motion
frame by frame, or the targets and the start point the page drags on the board. Every frame goes
through the one driver (``tracking.track``: a frame is one step) with an observer that hands the
frame to the event loop, which keeps its row and sends it. A playback is one driver run in a thread
of its own, paced at the fps; *Pause* fires its cancel token. Dragging is coalesced: a
``track_drag`` only records the newest position, and one task solves whatever position is newest
when the previous frame is done, then goes on stepping (``settle`` frames) until the limb has
reached the dragged point or stops moving, so the limb moves there within its step limit, never
jumping.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import json
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from treeik import driver, render, tracking
from treeik._core import CancelToken, Motion, Scenario, Tracker, TrackFrame, TreeikError, forward_kinematics
from treeik.bundled import bundled_motion_path, bundled_motions, bundled_scenarios
from treeik.gui import exports
from treeik.gui import protocol as P
from treeik.gui.protocol import ProtocolError
from treeik.gui.track_protocol import CAPS as CAPS  # re-exported: the older module held them
from treeik.gui.track_protocol import (  # the messages and limits (also reachable from here)
    MAX_ANIMATION_FRAMES,
    MAX_DRAG_INTERVAL,
    MAX_KEPT_FRAMES,
    MAX_KEPT_NUMBERS,
    MAX_PATH_POINTS,
    SETTLE_SECONDS,
    SETTLE_STEP,
    STILL_SECONDS,
    TRACK_THREADS,
    TrackDrag,
    TrackExport,
    TrackMotions,
    TrackPause,
    TrackPlay,
    TrackRelease,
    limits,
    tracking_params,
)
from treeik.gui.track_protocol import MAX_PLAY_FRAMES as MAX_PLAY_FRAMES
from treeik.gui.track_protocol import MESSAGES as MESSAGES
from treeik.gui.track_protocol import TRACK_TYPES as TRACK_TYPES
from treeik.gui.track_protocol import parameters as parameters
from treeik.gui.worker import finite

if TYPE_CHECKING:
    from treeik.gui.tab import Tab as Run

log = logging.getLogger("treeik.gui.track")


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


def motion_path(motion: Motion | None, sc: Scenario, fps: float) -> dict[str, Any] | None:
    """Where the motion takes the targets and the start point over one loop, at the tracker's frame
    times (``Motion.scenario_at``; at most MAX_PATH_POINTS points, evenly spread, the last at the
    loop's end): ``{"targets": [points, or null for a target that stays], "start": points or null}``.
    None without a motion."""
    if motion is None:
        return None
    frames = tracking.motion_frames(motion, fps)
    ks = np.unique(np.round(np.linspace(0, frames, min(frames + 1, MAX_PATH_POINTS))).astype(int))
    at = [motion.scenario_at(sc, min(int(k) / fps, motion.duration)) for k in ks]
    targets = np.array([[list(t) for t in s.targets] for s in at], dtype=float)  # time x target x 2
    starts = np.array([list(s.start) for s in at], dtype=float)

    def moving(points: np.ndarray) -> list[list[float]] | None:
        return np.round(points, 5).tolist() if np.ptp(points, axis=0).max() > 1e-12 else None

    return {"targets": [moving(targets[:, i]) for i in range(targets.shape[1])], "start": moving(starts)}


# ---------------------------------------------------------------- frames
@dataclass
class Built:
    """A new tracker and what the page needs about it."""

    tracker: Tracker
    scenario: Scenario
    ref: P.ScenarioRef
    motion: dict[str, Any] | None
    params: dict[str, Any]
    path: dict[str, Any] | None


def frame_message(
    tracker: Tracker, frame: TrackFrame, lengths: np.ndarray, source: str, pinned: list[int | str]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(the frames-JSONL row, the ``track_frame`` message: the row without ``angles``, with the
    limb's segments, why the frame was made, and the points the page has pinned by dragging)."""
    row = frame.to_dict()
    segments = forward_kinematics(tracker.scenario.paths, lengths, frame.angles, tuple(frame.start))
    msg = {k: finite(v) for k, v in row.items() if k != "angles"}
    msg.update(
        type="track_frame",
        source=source,
        segments=np.round(segments, 5).tolist(),
        interrupted=frame.interrupted,
        pinned=list(pinned),
    )
    return row, msg


class Deliver(driver.Watcher):
    """The driver's observer of a tab's frames (in the worker thread): makes each frame's message,
    with ``pace`` holds it back until 1/fps after the previous one (a pause wakes it), and hands it
    to the event loop, waiting until it is kept and sent (so a slow socket slows the tracker, never
    piles frames up)."""

    def __init__(self, session: TrackSession, epoch: int, source: str, pace: bool = False) -> None:
        self.session = session
        self.epoch = epoch
        self.source = source
        self.pace = pace

    def on_step(self, engine: Any, stats: Any) -> None:
        s = self.session
        row, msg = frame_message(engine, stats, s.lengths, self.source, s.pinned())
        if self.pace:
            due = s.last_at + 1.0 / engine.fps
            while not s.token.cancelled and time.monotonic() < due and not s.gone():
                s.wake.wait(min(0.1, max(0.0, due - time.monotonic())))
        fut = asyncio.run_coroutine_threadsafe(s.deliver(self.epoch, self.source, row, msg), s.run.loop)
        while True:
            try:
                fut.result(timeout=0.1)
                return
            except concurrent.futures.TimeoutError:
                if s.gone():
                    s.token.cancel()  # the tab went away: the driver ends after this frame
                    return


def _in_thread(loop: asyncio.AbstractEventLoop, fn: Callable[[], Any], name: str) -> asyncio.Future[Any]:
    """``fn()`` in a daemon thread of its own; its result as an asyncio future of ``loop``."""
    fut: asyncio.Future[Any] = loop.create_future()

    def settle(ok: bool, value: Any) -> None:
        if not fut.done():
            (fut.set_result if ok else fut.set_exception)(value)

    def body() -> None:
        try:
            result = fn()
        except BaseException as e:  # handed to the awaiting coroutine, never lost in the thread
            outcome: tuple[bool, Any] = (False, e)
        else:
            outcome = (True, result)
        try:
            loop.call_soon_threadsafe(settle, *outcome)
        except RuntimeError:  # the loop is closed: nobody waits any more
            pass

    threading.Thread(target=body, name=name, daemon=True).start()
    return fut


class TrackSession:
    """One tab's Track mode: its tracker, the frames kept, playing and dragging."""

    def __init__(self, run: Run) -> None:
        self.run = run
        self.lock = asyncio.Lock()  # one tracker call at a time
        self.built: Built | None = None
        self.lengths = np.zeros(0)
        self.rows: deque[dict[str, Any]] = deque(maxlen=1)
        self.last: dict[str, Any] | None = None  # the newest frame's row
        self.last_at = 0.0  # time.monotonic() when the newest frame was sent
        self.state = "idle"  # idle | playing
        self.remaining = 0
        self.play_task: asyncio.Task[None] | None = None
        self.token = CancelToken()  # fired by a pause (and a new load, a drag, a release) to end a playback
        self.wake = threading.Event()  # set with the token: a playback waiting for its next frame's time wakes
        self.pending: tuple[int | str, float, float] | None = None  # the newest drag not yet solved
        self.pins: dict[int | str, tuple[float, float]] = {}  # points moved by dragging, until released
        self.drag_task: asyncio.Task[None] | None = None
        self.stop_reason: str | None = None  # why playing ends early (paused, drag, ...)
        self.epoch = 0  # bumped by each track_load: work for an older tracker is dropped
        self.drags = 0  # drag messages received for this tracker
        self.solved_drags = 0  # drag frames solved (fewer when positions were coalesced)
        self.settle_frames = 0  # frames stepped after drags, for the limb to reach the dragged point
        self.still = 0  # frames in a row in which the limb did not move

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

    def gone(self) -> bool:
        """Whether the tab went away (or the server is stopping); safe from any thread."""
        closing = getattr(self.run, "closing", None)
        return not self._alive() or (closing is not None and closing.cancelled)

    def pinned(self) -> list[int | str]:
        """The dragged points, targets by index first, then ``"start"``."""
        return sorted((k for k in self.pins if k != "start"), key=int) + (["start"] if "start" in self.pins else [])

    def _need(self) -> Built:
        if self.built is None:
            raise ProtocolError("load a motion or a scenario in Track mode first (track_load)")
        return self.built

    async def _in_worker(self, fn: Any, *args: Any) -> Any:
        async with self.lock:
            return await self.run.loop.run_in_executor(self.run.bench.executor, fn, *args)

    async def deliver(self, epoch: int, source: str, row: dict[str, Any], msg: dict[str, Any]) -> None:
        """Keep a frame's row and send its message (on the event loop; from ``Deliver``)."""
        if epoch != self.epoch:
            return
        self.rows.append(row)
        self.last, self.last_at = row, time.monotonic()
        if source == "play":
            self.remaining = max(0, self.remaining - 1)
        self.run.last_activity = time.monotonic()
        msg["kept"] = len(self.rows)
        await self.run.send(msg)

    async def _frame(self, epoch: int, source: str, before: Callable[[Tracker], None] | None = None) -> bool:
        """One frame through the driver in a worker thread (after ``before(tracker)``), delivered. False when stale."""
        built = self.built
        if built is None or epoch != self.epoch:
            return False

        def work() -> None:
            if before is not None:
                before(built.tracker)
            # the tab's closing token: a closed tab (or the server stopping) ends the frame at its next slice
            tracking.track(built.tracker, 1, [Deliver(self, epoch, source)], cancel=getattr(self.run, "closing", None))

        await self._in_worker(work)
        return epoch == self.epoch

    def _state_msg(self, reason: str | None = None) -> dict[str, Any]:
        msg: dict[str, Any] = {"type": "track_state", "state": self.state, "remaining": self.remaining}
        if self.built is not None:
            msg["frame"] = int(self.rows[-1]["frame"]) if self.rows else -1
        if reason is not None:
            msg["reason"] = reason
        return msg

    async def halt(self, reason: str = "paused") -> bool:
        """Stop playing: fire the playback's token (the frame under way ends at its next slice) and
        wait for the playback to end; True when something was playing."""
        if self.state == "playing":
            self.stop_reason = reason
        self.token.cancel()
        self.wake.set()
        task, self.play_task = self.play_task, None
        if task is None or task.done():
            return False
        try:
            await task
        except asyncio.CancelledError:
            pass
        return True

    def close(self) -> None:
        """The tab went away (or the server stops): the frame under way ends at its next slice, a
        playback with it; safe from any thread."""
        self.token.cancel()
        self.wake.set()

    # ------------------------------------------------------------ handlers
    async def on_motions(self, msg: TrackMotions) -> None:
        motions = await self.run.loop.run_in_executor(self.run.bench.executor, motion_list)
        await self.run.send({"type": "track_motions", "motions": motions, "scenarios": bundled_scenarios(), "limits": limits()})

    def _build(self, msg: Any, params: dict[str, Any]) -> Built:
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
        if params["population"] * sc.dof > P.MAX_ANGLES:
            raise ProtocolError(
                f"population x edges must be at most {P.MAX_ANGLES} in the workbench "
                f"({params['population']} x {sc.dof} edges); at most {P.MAX_ANGLES // sc.dof} here",
                "population",
            )
        if motion is not None:
            try:
                motion.check(sc)
            except TreeikError as e:
                raise ProtocolError(f"motion {msg.motion} does not fit scenario {ref.name}: {e}", "motion") from None
        tracker = tracking.make_tracker(sc, motion, {**params, "threads": TRACK_THREADS}, seed=msg.seed)
        return Built(tracker, sc, ref, info, params, motion_path(motion, sc, tracker.fps))

    async def on_load(self, msg: Any) -> None:
        params = tracking_params(msg)
        await self.halt("replaced")
        self.pending = None
        built = await self.run.loop.run_in_executor(self.run.bench.executor, self._build, msg, params)
        async with self.lock:  # a drag frame of the old tracker may still be running
            self.epoch += 1
            self.built = built
        sc, tracker = built.scenario, built.tracker
        self.lengths = np.array([e.length for e in sc.edges], dtype=float)
        per_frame = sc.dof + 2 * len(sc.targets) + 2 + 10
        self.rows = deque(maxlen=max(1, min(MAX_KEPT_FRAMES, MAX_KEPT_NUMBERS // per_frame)))
        self.last, self.pins = None, {}
        self.state, self.remaining, self.drags, self.solved_drags, self.settle_frames = "idle", 0, 0, 0, 0
        motion = built.motion
        await self.run.send(
            {
                "type": "track_loaded",
                "scenario": _summary(sc, built.ref),
                "motion": motion,
                "path": built.path,
                "planner": tracker.planner,
                "params": built.params,
                "budget_evals": tracker.budget_evals,
                "budget_ms": tracker.budget_ms,
                "max_joint_speed": tracker.max_joint_speed,
                "max_step": tracker.max_step,
                "seed": str(tracker.seed),
                "fps": tracker.fps,
                "frames": tracking.motion_frames(built.tracker.motion, tracker.fps) if motion else None,
                "kept_frames": self.rows.maxlen,
            }
        )
        await self._frame(self.epoch, "load")

    async def on_play(self, msg: TrackPlay) -> None:
        built = self._need()
        if self.state == "playing":
            raise ProtocolError("Track mode is already playing; pause it first")
        n = msg.frames if msg.frames is not None else tracking.motion_frames(built.tracker.motion, built.tracker.fps)
        self.pending = None
        self.state, self.remaining, self.stop_reason = "playing", n, None
        self.token.reset()
        self.wake.clear()
        await self.run.send(self._state_msg())
        self.play_task = asyncio.create_task(self._play(self.epoch, n))

    async def _play(self, epoch: int, n: int) -> None:
        reason = "finished"
        built = self._need()
        try:
            async with self.lock:
                if self.drag_task is not None and not self.drag_task.done():
                    self.drag_task.cancel()  # the playback moves the limb now
                outcome = await _in_thread(
                    self.run.loop,
                    lambda: tracking.track(built.tracker, n, [Deliver(self, epoch, "play", pace=True)], cancel=self.token),
                    "treeik-track-play",
                )
            if outcome.reason == "cancelled":
                reason = self.stop_reason or "paused"
        except asyncio.CancelledError:
            raise
        except Exception as e:  # a bug must not end the playback silently
            log.exception("treeik gui: tracking failed")
            reason = "failed"
            await self.run.error(f"tracking failed: {type(e).__name__}: {e}", "track_play")
        finally:
            self.state, self.remaining, self.stop_reason = "idle", 0, None
        if epoch == self.epoch and not self.gone():
            await self.run.send(self._state_msg(reason))

    async def on_pause(self, msg: TrackPause) -> None:
        self._need()
        if self.state == "playing":
            await self.halt("paused")  # the playback ends at its token and reports why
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

    def _settling(self, done: int) -> bool:
        """Whether the limb should step once more towards the dragged points (``done`` frames after the last drag)."""
        built, f = self.built, self.last
        if built is None or f is None or done >= math.ceil(SETTLE_SECONDS * built.tracker.fps):
            return False
        reached = f["feasible"] and f["max_distance"] <= tracking.EXACT
        self.still = self.still + 1 if f["step"] <= SETTLE_STEP else 0
        return not reached and self.still < math.ceil(STILL_SECONDS * built.tracker.fps)

    async def _drag(self, epoch: int) -> None:
        """Solve the newest dragged position, then settle, one frame at a time at the fps."""
        built = self._need()
        interval = min(1.0 / built.tracker.fps, MAX_DRAG_INTERVAL)
        after = 0  # frames since the last drag position
        stepped = False
        try:
            while epoch == self.epoch and not self.gone():
                if self.pending is not None:
                    (what, x, y), self.pending = self.pending, None
                    self.pins[what] = (x, y)
                    source, after, self.still = "drag", 0, 0

                    def before(tracker: Tracker, what: int | str = what, x: float = x, y: float = y) -> None:
                        if what == "start":
                            tracker.set_start((x, y))
                        else:
                            tracker.set_target(int(what), (x, y))

                    step: Callable[[Tracker], None] | None = before
                elif stepped and self._settling(after):
                    source, step, after = "settle", None, after + 1
                else:
                    break
                wait = self.last_at + interval - time.monotonic()
                if wait > 0:
                    await asyncio.sleep(wait)
                if not await self._frame(epoch, source, step):
                    return
                stepped = True
                if source == "drag":
                    self.solved_drags += 1
                else:
                    self.settle_frames += 1
        except asyncio.CancelledError:
            return  # a playback took over
        except Exception as e:
            log.exception("treeik gui: a drag frame failed")
            self.pending = None
            await self.run.error(f"tracking failed: {type(e).__name__}: {e}", "track_drag")
            return
        if stepped and epoch == self.epoch and not self.gone():
            await self.run.send({**self._state_msg("settled"), "drags": self.drags})

    async def on_release(self, msg: TrackRelease) -> None:
        self._need()
        if self.state == "playing":
            await self.halt("release")
        self.pending = None
        self.pins = {}
        await self._frame(self.epoch, "release", lambda tracker: tracker.clear_overrides())

    async def on_export(self, msg: TrackExport) -> None:
        built = self._need()
        rows = list(self.rows)
        planner = built.tracker.planner
        name = exports.stem(built.ref.name) + (f"-{built.motion['name']}" if built.motion else "") + f"-{planner}"
        if msg.what == "frames-jsonl":
            text = "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows)
            filename, mime = f"{name}-frames.jsonl", "application/x-ndjson"
        else:
            shown = rows[-MAX_ANIMATION_FRAMES:]
            title = f"{built.ref.name}" + (f" + {built.motion['name']}" if built.motion else "") + f", {planner}"
            text = await self.run.loop.run_in_executor(
                self.run.bench.executor, lambda: render.animation(built.scenario, shown, title=title)
            )
            filename, mime = f"{name}-animation.svg", "image/svg+xml"
        await self.run.send_file(msg.what, filename, mime, text)  # in parts of at most P.MAX_EXPORT_CHARS


def _summary(sc: Scenario, ref: P.ScenarioRef) -> dict[str, Any]:
    from treeik.gui.protocol import scenario_summary

    return scenario_summary(sc, ref)


def attach(run: Run) -> TrackSession:
    """Give a run's socket Track mode's message handlers."""
    session = TrackSession(run)
    run.handlers.update(session.handlers())
    return session

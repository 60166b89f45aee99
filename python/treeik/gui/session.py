"""One browser tab's run: the state machine behind the run view (idle, running, paused), the
handlers of its messages and the frames it streams. The connection is ``treeik.gui.tab.Tab``'s;
engine work goes to the worker threads (``treeik.gui.worker``) and always through the one
driver; exports are ``treeik.gui.exports``'. A cancel token stops a run's work when the tab asks
to stop or goes away."""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from starlette.websockets import WebSocket, WebSocketDisconnect

from treeik import schema
from treeik._core import Scenario, TreeikError
from treeik.gui import editor, exports, track, worker
from treeik.gui import protocol as P
from treeik.gui.protocol import ProtocolError, scenario_summary
from treeik.gui.tab import Tab, limits, log, settle

if TYPE_CHECKING:
    from treeik.gui.workbench import Workbench

__all__ = ["Run", "engine_config", "limits", "scenario_summary"]  # limits and scenario_summary: their older home
#: Shortest time between two frames of a streaming run (at most ~30 frames a second).
FRAME_INTERVAL = 1.0 / 30.0


def engine_config(engine: Any) -> dict[str, Any]:
    """The engine's parameters that the protocol's ``params`` accepts (the preset included)."""
    names = {p["name"] for p in P.form()}
    return {k: v for k, v in engine.config.items() if k in names}


class Run(Tab):
    """One browser tab's run: its scenario, engine, replay memory and streaming state."""

    def __init__(self, ws: WebSocket, bench: Workbench) -> None:
        super().__init__(ws, bench)
        self.engine_lock = asyncio.Lock()  # one engine call at a time
        # fired only when the tab goes away (or the server stops): cuts an engine's construction short
        self.closing = schema.core().CancelToken()
        self.scenario: Scenario | None = None
        self.ref: P.ScenarioRef | None = None
        self.engine: Any = None
        self.params: dict[str, Any] = {}
        self.visible: int = P.VIEW_DEFAULTS["visible"]
        self.generations_per_frame: int = P.VIEW_DEFAULTS["generations_per_frame"]
        self.replay = worker.Replay()
        self.state = "idle"  # idle | running | paused
        self.remaining = 0
        self.task: asyncio.Task[None] | None = None
        # the engine's fixed and latest figures, read under the engine lock and cached here, so that
        # no message handler touches the engine while a worker thread steps it
        self.config: dict[str, Any] = {}
        self.seed = 0
        self.generation = 0
        self.end_reason: str | None = None
        self.resume_event = asyncio.Event()
        # stops received and handled: the token is reset only once every stop received is handled
        self.stops_requested = 0
        self.stops_handled = 0
        self.interrupted = False  # the last generation was cut short by a stop
        self.exact: dict[str, Any] | None = None  # where the run first reached an exact pose
        self.record = worker.Record()  # the statistics kept for export (bounded)
        self.continue_after_exact = False
        self.handlers.update(
            {
                "load": self.on_load,
                "configure": self.on_configure,
                "evolve": self.on_evolve,
                "step": self.on_step,
                "pause": self.on_pause,
                "resume": self.on_resume,
                "stop": self.on_stop,
                "speed": self.on_speed,
                "replay": self.on_replay,
                "export": self.on_export,
                "ping": self.on_ping,
            }
        )
        editor.attach(self)  # the scenario editor's messages (gui/editor.py)
        self.track = track.attach(self)  # Track mode's messages (gui/track.py)

    def busy(self) -> bool:
        """Whether the run is handling a message or evolving."""
        return super().busy() or (self.task is not None and not self.task.done())

    def abort(self) -> None:
        """The server stops: no more generations, and an engine's construction is cut short too."""
        self.remaining = 0
        super().abort()
        self.closing.cancel()
        self.track.close()

    def stop_received(self) -> None:
        """A stop also ends the streaming and is counted (the token is reset once every stop is handled)."""
        self.stops_requested += 1
        self.remaining = 0
        super().stop_received()

    async def close(self) -> None:
        """Free the run: stop its work (at the next generation, or the next slice inside one) and drop the engine."""
        self.remaining = 0
        self.cancel.cancel()
        self.closing.cancel()
        self.track.close()  # Track mode's playback too (its own token)
        self.resume_event.set()
        if self.task is not None:
            self.task.cancel()
            await settle(self.task, "a closed tab's evolution")
        self.engine = None
        self.replay.clear()

    # ------------------------------------------------------------ engine work (worker thread)
    async def in_worker(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Run ``fn`` in the pool while holding the engine lock."""
        async with self.engine_lock:
            return await self.loop.run_in_executor(self.bench.executor, fn, *args)

    async def advance(self, engine: Any, n: int, until_exact: bool = False) -> tuple[list[Any], worker.Snapshot]:
        """``n`` generations through the driver (fewer when the cancel token fires or, with
        ``until_exact``, at an exact pose), in the pool of generations (``bench.steps``: at most one
        job per core for the whole server; the engine lock keeps one per tab)."""
        if self.generation + n > P.MAX_RUN_GENERATIONS:
            n = P.MAX_RUN_GENERATIONS - self.generation
            if n <= 0:
                raise ProtocolError(
                    f"this run has evolved {self.generation} generations, the most one run may; "
                    "load the scenario again for a new run"
                )
        async with self.engine_lock:
            stats, snap, interrupted = await self.loop.run_in_executor(
                self.bench.steps,
                worker.advance,
                engine,
                n,
                self.visible,
                self.replay,
                self.cancel,
                until_exact,
                self.closing,
            )
        self.interrupted = interrupted
        self.record.extend(stats)
        if self.exact is None:
            self.exact = worker.first_exact(stats)
        return stats, snap

    # ------------------------------------------------------------ messages out
    def state_msg(self, reason: str | None = None) -> dict[str, Any]:
        """The run's streaming state."""
        msg: dict[str, Any] = {
            "type": "state",
            "state": self.state,
            "remaining": self.remaining,
            "generations_per_frame": self.generations_per_frame,
        }
        if self.engine is not None:
            msg["generation"] = self.generation
        if reason is not None:
            msg["reason"] = reason
        return msg

    async def send_frame(self, stats: list[Any], snap: worker.Snapshot) -> None:
        """Stream the statistics since the last frame and the top individuals."""
        self.generation = snap.generation
        head = {
            "type": "frame",
            "generation": snap.generation,
            "evaluations": snap.evaluations,
            "stats": [worker.stats_dict(s) for s in stats],
            "kept": self.replay.kept(),
            "state": self.state,
            "remaining": self.remaining,
            "interrupted": self.interrupted,
            "exact": self.exact,
        }
        if snap.json_text is None:  # encoded off the event loop where it can be (worker.advance)
            await self.loop.run_in_executor(self.bench.executor, snap.encoded)
        text = json.dumps(head, allow_nan=False, separators=(",", ":"))
        await self.send_text(text[:-1] + ',"individuals":' + snap.encoded() + "}")

    # ------------------------------------------------------------ handlers
    def _check_sizes(self, sc: Scenario, params: dict[str, Any], visible: int) -> None:
        if sc.dof > P.MAX_EDGES:
            raise ProtocolError(f"the scenario has {sc.dof} edges; the workbench runs at most {P.MAX_EDGES}", "scenario")
        preset = params.get("preset") or schema.DEFAULT_PRESET
        population = int(params.get("population") or schema.parameter("population").default(preset))
        if population * sc.dof > P.MAX_ANGLES:
            raise ProtocolError(
                f"population {population} x {sc.dof} edges is over the {P.MAX_ANGLES} angle limit; choose a smaller population",
                "params.population",
            )
        if visible * sc.dof > P.MAX_FRAME_SEGMENTS:
            raise ProtocolError(
                f"visible individuals {visible} x {sc.dof} edges is over the "
                f"{P.MAX_FRAME_SEGMENTS} segment limit; show fewer individuals",
                "visible",
            )

    def _read_config(self, msg: P.Load | P.Configure) -> tuple[dict[str, Any], int | None, int]:
        params = msg.params if "params" in msg.model_fields_set else dict(self.params)
        visible = msg.visible if msg.visible is not None else self.visible
        return params, msg.seed, visible

    async def _start(
        self, scenario: Scenario, ref: P.ScenarioRef, params: dict[str, Any], seed: int | None, visible: int
    ) -> None:
        self._check_sizes(scenario, params, visible)
        await self.halt()
        engine = await self.in_worker(worker.build, scenario, params, seed, self.closing)
        per_gen = max(1, min(visible, int(engine.config["population"])) * scenario.dof * 4)
        keep = max(1, min(P.MAX_REPLAY_GENERATIONS, P.MAX_REPLAY_FLOATS // per_gen))
        self.scenario, self.ref, self.engine, self.params, self.visible = scenario, ref, engine, params, visible
        self.replay = worker.Replay(keep)
        snap = await self.in_worker(worker.snapshot, engine, visible)
        self.replay.add(snap)
        history = await self.in_worker(lambda: list(engine.history))
        self.config, self.seed = engine_config(engine), int(engine.seed)  # fixed for the run: read once
        self.state, self.remaining = "idle", 0
        self.record = worker.Record(history)
        self.exact, self.interrupted = worker.first_exact(history), False
        await self.send(
            {
                "type": "loaded",
                "scenario": scenario_summary(scenario, ref),
                "config": self.config,
                "seed": str(self.seed),
                "visible": visible,
                "replay_generations": keep,
            }
        )
        await self.send_frame(history, snap)

    async def on_load(self, msg: P.Load) -> None:
        ref = P.scenario_ref(msg.scenario, self.bench.bundled(), self.bench.cli_name)
        params, seed, visible = self._read_config(msg)
        scenario = await self.loop.run_in_executor(self.bench.executor, self.bench.load, ref)
        await self._start(scenario, ref, params, seed, visible)

    async def on_configure(self, msg: P.Configure) -> None:
        if self.scenario is None or self.ref is None:
            raise ProtocolError("load a scenario first")
        params, seed, visible = self._read_config(msg)
        await self._start(self.scenario, self.ref, params, seed, visible)

    def _need_engine(self) -> Any:
        if self.engine is None:
            raise ProtocolError("load a scenario first")
        return self.engine

    async def on_evolve(self, msg: P.Evolve) -> None:
        self._need_engine()
        if self.state != "idle":
            raise ProtocolError(f"the run is already evolving ({self.remaining} generations left); stop it first")
        self.state, self.remaining = "running", msg.generations
        self.continue_after_exact = msg.continue_after_exact
        self.resume_event.set()
        await self.send(self.state_msg())
        self.task = asyncio.create_task(self._evolve())

    async def _evolve(self) -> None:
        engine = self.engine
        try:
            while self.remaining > 0:
                if self.state == "paused":
                    await self.resume_event.wait()
                    continue
                started = time.monotonic()
                n = min(self.generations_per_frame, self.remaining)
                until_exact = not self.continue_after_exact
                if until_exact and self.exact is not None:
                    self.end_reason = "exact"  # already exact: nothing to evolve unless told to continue
                    break
                stats, snap = await self.advance(engine, n, until_exact)
                self.remaining = max(0, self.remaining - len(stats)) if self.remaining else 0
                self.last_activity = time.monotonic()
                if stats or self.cancel.cancelled:
                    await self.send_frame(stats, snap)
                if self.cancel.cancelled:
                    self.end_reason = "stopped"  # a stop (or a closed tab) fired the token
                    break
                if until_exact and self.exact is not None:
                    self.end_reason = "exact"
                    break
                pause = FRAME_INTERVAL - (time.monotonic() - started)
                if pause > 0 and self.remaining > 0:
                    await asyncio.sleep(pause)
            self.state, self.remaining = "idle", 0
            reason = self.end_reason or "finished"
            self.end_reason = None
            msg = self.state_msg(reason)
            if reason == "exact" and self.exact is not None:
                msg["message"] = worker.exact_text(self.exact)
            await self.send(msg)
        except TreeikError as e:
            self.state, self.remaining = "idle", 0
            await self.error(str(e), "evolve")
            await self.send(self.state_msg("failed"))
        except WebSocketDisconnect:
            self.state, self.remaining = "idle", 0
        except Exception as e:  # a bug must not end the run silently
            log.exception("treeik gui: evolution failed")
            self.state, self.remaining = "idle", 0
            await self.error(f"internal error while evolving: {type(e).__name__}: {e}", "evolve")
            await self.send(self.state_msg("failed"))

    async def halt(self) -> bool:
        """Stop a streaming evolution (the driver ends at the next generation); True when one was stopped."""
        if self.task is None or self.task.done():
            self.task = None
            return False
        self.remaining = 0
        self.end_reason = "stopped"
        self.cancel.cancel()
        self.resume_event.set()
        await self.task
        self.task = None
        self.end_reason = None
        self.state = "idle"
        self._reset_cancel()
        return True

    def _reset_cancel(self) -> None:
        """Ready the token for the next work, unless a stop received is still waiting to be handled."""
        if self.stops_handled >= self.stops_requested:
            self.cancel.reset()

    async def on_step(self, msg: P.Step) -> None:
        engine = self._need_engine()
        if self.state == "running":
            raise ProtocolError("the run is evolving; pause it to step one generation")
        # A stop received after this step fires the token now (``serve``): the step ends at its next slice.
        stats, snap = await self.advance(engine, 1)
        await self.send_frame(stats, snap)

    async def on_pause(self, msg: P.Pause) -> None:
        self._need_engine()
        if self.state == "running":
            self.state = "paused"
            self.resume_event.clear()
        await self.send(self.state_msg("paused" if self.state == "paused" else "not evolving"))

    async def on_resume(self, msg: P.Resume) -> None:
        self._need_engine()
        if self.state == "paused":
            self.state = "running"
            self.resume_event.set()
        await self.send(self.state_msg("resumed" if self.state == "running" else "not paused"))

    async def on_stop(self, msg: P.Stop) -> None:
        self.stops_handled += 1
        try:
            self._need_engine()
            if not await self.halt():  # a stopped evolution reports its own end ("stopped")
                await self.send(self.state_msg("not evolving"))
        finally:
            self._reset_cancel()

    async def on_speed(self, msg: P.Speed) -> None:
        self.generations_per_frame = msg.generations_per_frame
        await self.send(self.state_msg("speed"))

    async def on_replay(self, msg: P.Replay) -> None:
        self._need_engine()
        g = P.int_in(msg.generation, "generation", 0, self.generation)
        snap = self._find(g)
        await self.send({"type": "replay", "generation": g, "individuals": snap.individuals(), "kept": self.replay.kept()})

    def _find(self, g: int) -> worker.Snapshot:
        snap = self.replay.find(g)
        if snap is None:
            first, last = self.replay.kept()
            raise ProtocolError(f"generation {g} is no longer kept for replay; kept: {first} to {last}", "generation")
        return snap

    async def on_export(self, msg: P.Export) -> None:
        engine = self._need_engine()
        assert self.ref is not None and self.scenario is not None
        what = msg.what
        if what == "statistics-csv":  # the kept statistics (the latest P.MAX_EXPORT_GENERATIONS), written off the loop
            rows, dropped = self.record.rows()
            filename, mime, text = await self.loop.run_in_executor(self.bench.executor, exports.statistics_csv, self.ref, rows)
        elif what == "statistics-json":
            rows, dropped = self.record.rows()
            filename, mime, text = await self.loop.run_in_executor(
                self.bench.executor, exports.statistics_json, self.ref, self.config, rows, dropped
            )
        elif what == "board-svg":
            if msg.generation is not None:
                snap = self._find(P.int_in(msg.generation, "generation", 0, self.generation))
            else:
                snap = self.replay.last()
            filename, mime, text = exports.board_svg(self.ref, self.scenario, snap, bool(self.config.get("walls", True)))
        elif what == "solution":
            doc = await self.in_worker(engine.solution, self.ref.name)
            filename, mime, text = exports.solution(self.ref, doc)
        else:
            filename, mime, text = exports.config(self.ref, self.config_document())
        await self.send_file(what, filename, mime, text)

    def config_document(self) -> dict[str, Any]:
        """The run's whole configuration, loadable again by the page (docs/gui.md)."""
        assert self.ref is not None
        return exports.config_document(self.ref, self.config, self.seed, self.visible, self.generations_per_frame)

    async def on_ping(self, msg: P.Ping) -> None:
        await self.send({"type": "pong", "id": msg.id})

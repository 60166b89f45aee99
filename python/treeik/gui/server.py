"""The workbench server: a FastAPI app serving the page, a small HTTP API and one
WebSocket per run, the engine stepping in worker threads (docs/gui.md).

Every browser tab opens its own ``/ws`` socket and so owns an independent run;
the run is freed when the socket closes or after an idle timeout. The Host
header and the WebSocket Origin are checked against the server's own address,
so a foreign web page cannot drive the engine (cross-site WebSocket hijacking,
DNS rebinding), and no path from the browser ever reaches the filesystem.
"""

from __future__ import annotations

import asyncio
import csv
import io
import json
import logging
import math
import os
import re
import socket
import sys
import threading
import time
from collections import deque
from collections.abc import Awaitable, Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
from fastapi import FastAPI, Request, WebSocket
from fastapi.responses import FileResponse, JSONResponse, PlainTextResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from starlette.websockets import WebSocketDisconnect, WebSocketState

import treeik
from treeik import render
from treeik._core import Scenario, ScenarioError, TreeikError
from treeik.bundled import DEFAULT_SCENARIO, bundled_path, bundled_scenarios
from treeik.gui import editor
from treeik.gui import protocol as P
from treeik.gui.protocol import ProtocolError

log = logging.getLogger("treeik.gui")
STATIC = Path(__file__).with_name("static")
#: Shortest time between two frames of a streaming run (at most ~30 frames a second).
FRAME_INTERVAL = 1.0 / 30.0
#: Default cap on simultaneous runs (open sockets).
DEFAULT_MAX_RUNS = 16
#: Default idle timeout in seconds: a run with no message and no evolution for this long is freed.
DEFAULT_IDLE_TIMEOUT = 1800.0
# plotly.min.js (the full bundle inside the plotly wheel) builds some functions from strings,
# so scripts may 'unsafe-eval'; they still come only from this server ('self').
_SECURITY_HEADERS = [
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (
        b"content-security-policy",
        b"default-src 'self'; script-src 'self' 'unsafe-eval'; style-src 'self' 'unsafe-inline'; "
        b"img-src 'self' data: blob:; connect-src 'self'; "
        b"frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
    ),
]


def plotly_js() -> Path:
    """The plotly.js bundle shipped inside the ``plotly`` Python package."""
    import plotly

    return Path(plotly.__file__).with_name("package_data") / "plotly.min.js"


# ---------------------------------------------------------------- Host and Origin checks
def allowed_hosts(host: str, port: int) -> set[str] | None:
    """The Host header values the server answers to; ``None`` for a wildcard bind (any host,
    but then the Origin must equal the Host)."""
    if host in ("0.0.0.0", "::", ""):
        return None
    names = {"localhost", "127.0.0.1", "[::1]", host.lower() if ":" not in host else f"[{host.lower()}]"}
    forms = {f"{n}:{port}" for n in names}
    if port == 80:
        forms |= names
    return forms


def origin_allowed(origin: str, host_header: str, allowed: set[str] | None) -> bool:
    """True when a browser's Origin is the server itself (one of its own host:port forms)."""
    try:
        parts = urlsplit(origin)
    except ValueError:
        return False
    if parts.scheme not in ("http", "https") or not parts.netloc:
        return False
    netloc = parts.netloc.lower()
    if allowed is None:
        return netloc == host_header
    return netloc in allowed


class GuardMiddleware:
    """Refuse requests whose Host (or, for WebSockets and writes, Origin) is not the server's own,
    and add security headers to HTTP responses."""

    def __init__(self, app: ASGIApp, allowed: set[str] | None) -> None:
        self.app = app
        self.allowed = allowed

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        host = headers.get("host", "").lower()
        origin = headers.get("origin")
        reason = None
        if self.allowed is not None and host not in self.allowed:
            reason = f"Host {host!r} is not this server; open it as http://{sorted(self.allowed)[0]}/"
        elif origin is not None and (scope["type"] == "websocket" or scope.get("method") not in ("GET", "HEAD")):
            if not origin_allowed(origin, host, self.allowed):
                reason = f"Origin {origin!r} may not use this server"
        if reason is not None:
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008, "reason": reason[:120]})
            else:
                await PlainTextResponse(reason, status_code=403 if origin else 400)(scope, receive, send)
            return
        if scope["type"] == "websocket":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message.setdefault("headers", [])
                message["headers"] = list(message["headers"]) + _SECURITY_HEADERS
            await send(message)

        await self.app(scope, receive, send_with_headers)


# ---------------------------------------------------------------- helpers
def _finite(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def stats_dict(s: Any) -> dict[str, Any]:
    """A Statistics as a JSON-safe dict (non-finite numbers become null)."""
    return {k: _finite(v) for k, v in s.to_dict().items()}


def scenario_summary(sc: Scenario, ref: P.ScenarioRef) -> dict[str, Any]:
    """What the page needs to draw a scenario."""
    return {
        "label": ref.name,
        "source": ref.source,
        "width": sc.width,
        "height": sc.height,
        "start": list(sc.start),
        "targets": [list(t) for t in sc.targets],
        "obstacles": [list(o) for o in sc.obstacles],
        "paths": list(sc.paths),
        "leaves": list(sc.leaves),
        "dof": sc.dof,
        "depth": sc.depth,
    }


def _stem(label: str) -> str:
    stem = label[:-4] if label.lower().endswith(".txt") else label
    return re.sub(r"[^A-Za-z0-9._-]+", "_", stem).strip("._") or "treeik"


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
                "score": _finite(float(self.scores[i])),
                "violations": int(self.violations[i]),
                "feasible": bool(self.violations[i] == 0),
                "segments": segs[i],
            }
            for i in range(len(segs))
        ]


class Workbench:
    """Server-wide state: the command-line scenario, the run registry, the thread pool."""

    def __init__(self, cli_file: str | None, max_runs: int, idle_timeout: float) -> None:
        self.cli_name: str | None = None
        self.cli_text: str | None = None
        if cli_file is not None:
            path = Path(cli_file)
            sc = Scenario.load(path)  # refuses a bad file now, with its line
            self.cli_text = sc.to_text()
            self.cli_name = path.name
        self.max_runs = max_runs
        self.idle_timeout = idle_timeout
        self.runs: set[Run] = set()
        self.executor = ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2), thread_name_prefix="treeik-run")
        self._presets: dict[str, Any] | None = None

    def bundled(self) -> list[str]:
        """Names of the bundled scenarios."""
        return bundled_scenarios()

    def preset_configs(self) -> dict[str, Any]:
        """Each preset's parameter values (read from an engine built with it), cached."""
        if self._presets is None:
            sc = Scenario.load(bundled_path(DEFAULT_SCENARIO))
            names = {p.name for p in P.params()}
            out = {}
            for preset in treeik.PRESETS:
                cfg = treeik.Engine(sc, preset=preset, seed=0).config
                out[preset] = {k: v for k, v in cfg.items() if k in names}
            self._presets = out
        return self._presets

    def load(self, ref: P.ScenarioRef) -> Scenario:
        """The scenario a reference names; never opens a path coming from the browser."""
        if ref.source == "bundled":
            return Scenario.load(bundled_path(ref.name))
        if ref.source == "cli":
            assert self.cli_text is not None
            return Scenario.parse(self.cli_text, name=ref.name)
        return Scenario.parse(ref.text or "", name=ref.name)


class Run:
    """One browser tab's run: its scenario, engine, replay memory and streaming state."""

    def __init__(self, ws: WebSocket, bench: Workbench) -> None:
        self.ws = ws
        self.bench = bench
        self.loop = asyncio.get_running_loop()
        self.engine_lock = asyncio.Lock()  # one engine call at a time
        self.send_lock = asyncio.Lock()
        self.replay_lock = threading.Lock()
        self.scenario: Scenario | None = None
        self.ref: P.ScenarioRef | None = None
        self.engine: Any = None
        self.params: dict[str, Any] = {}
        self.visible: int = P.VIEW_DEFAULTS["visible"]
        self.generations_per_frame: int = P.VIEW_DEFAULTS["generations_per_frame"]
        self.replay: deque[Snapshot] = deque(maxlen=1)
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
        self.last_activity = time.monotonic()
        self.handlers: dict[str, Callable[[dict[str, Any]], Awaitable[None]]] = {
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
        editor.attach(self)  # the scenario editor's messages (gui/editor.py)

    # ------------------------------------------------------------ transport
    async def send(self, msg: dict[str, Any]) -> None:
        """Send one JSON message (never NaN: ``allow_nan=False``)."""
        text = json.dumps(msg, allow_nan=False, separators=(",", ":"))
        async with self.send_lock:
            if self.ws.client_state == WebSocketState.CONNECTED:
                await self.ws.send_text(text)

    async def error(self, message: str, request: str | None = None, field: str | None = None, **extra: Any) -> None:
        """Answer a bad message; the socket stays open."""
        msg: dict[str, Any] = {"type": "error", "message": message}
        if request is not None:
            msg["request"] = request
        if field is not None:
            msg["field"] = field
        msg.update(extra)
        await self.send(msg)

    async def serve(self) -> None:
        """Receive and answer messages until the socket closes or the run is idle too long."""
        await self.send({"type": "hello", "version": treeik.__version__, "limits": limits()})
        while True:
            timeout = self.bench.idle_timeout - (time.monotonic() - self.last_activity)
            try:
                message = await asyncio.wait_for(self.ws.receive(), timeout=max(timeout, 0.01))
            except asyncio.TimeoutError:
                if time.monotonic() - self.last_activity >= self.bench.idle_timeout:
                    await self.send({"type": "closed", "reason": "idle"})
                    await self.ws.close(code=1001, reason="idle timeout")
                    return
                continue
            if message["type"] == "websocket.disconnect":
                return
            self.last_activity = time.monotonic()
            text = message.get("text")
            if text is None:
                await self.error("messages must be JSON text, not binary")
                continue
            await self.handle(text)

    async def handle(self, text: str) -> None:
        """Decode, validate and dispatch one message; every failure becomes an error answer."""
        kind: str | None = None
        try:
            msg = P.decode(text)
            kind = msg["type"]
            await self.handlers[kind](msg)
        except ProtocolError as e:
            await self.error(str(e), kind, e.field)
        except ScenarioError as e:
            await self.error(str(e), kind, "scenario", line=e.line)
        except TreeikError as e:
            await self.error(str(e), kind, getattr(e, "field", None))
        except (WebSocketDisconnect, asyncio.CancelledError):
            raise
        except Exception as e:  # a bug must not kill the socket: report it and carry on
            log.exception("treeik gui: %s message failed", kind)
            await self.error(f"internal error while handling {kind}: {type(e).__name__}: {e}", kind)

    async def close(self) -> None:
        """Free the run: stop evolving (the current chunk finishes in its thread) and drop the engine."""
        self.remaining = 0
        self.resume_event.set()
        if self.task is not None:
            self.task.cancel()
            try:
                await self.task
            except (asyncio.CancelledError, Exception):
                pass
        self.engine = None
        with self.replay_lock:
            self.replay.clear()

    # ------------------------------------------------------------ engine work (worker thread)
    async def in_worker(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Run ``fn`` in the pool while holding the engine lock."""
        async with self.engine_lock:
            return await self.loop.run_in_executor(self.bench.executor, fn, *args)

    def _snapshot(self, engine: Any) -> Snapshot:
        k = min(self.visible, int(engine.config["population"]))
        segs = np.asarray(engine.segments(k), dtype=np.float32)
        pop = engine.population
        snap = Snapshot(
            int(engine.generation),
            int(engine.evaluations),
            segs,
            np.asarray(pop.scores[:k], dtype=np.float64).copy(),
            np.asarray(pop.violations[:k]).copy(),
        )
        with self.replay_lock:
            if engine is self.engine:
                self.replay.append(snap)
        return snap

    def _advance(self, engine: Any, n: int) -> tuple[list[Any], Snapshot]:
        stats: list[Any] = []
        snap = None
        for _ in range(n):
            stats.extend(engine.step(1))
            snap = self._snapshot(engine)
        assert snap is not None
        return stats, snap

    def _build(self, scenario: Scenario, params: dict[str, Any], seed: int | None) -> Any:
        return treeik.Engine(scenario, seed=seed, **params)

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

    def _kept(self) -> list[int]:
        with self.replay_lock:
            if not self.replay:
                return [0, 0]
            return [self.replay[0].generation, self.replay[-1].generation]

    async def send_frame(self, stats: list[Any], snap: Snapshot) -> None:
        """Stream the statistics since the last frame and the top individuals."""
        self.generation = snap.generation
        await self.send(
            {
                "type": "frame",
                "generation": snap.generation,
                "evaluations": snap.evaluations,
                "stats": [stats_dict(s) for s in stats],
                "individuals": snap.individuals(),
                "kept": self._kept(),
                "state": self.state,
                "remaining": self.remaining,
            }
        )

    # ------------------------------------------------------------ handlers
    def _check_sizes(self, sc: Scenario, params: dict[str, Any], visible: int) -> None:
        if sc.dof > P.MAX_EDGES:
            raise ProtocolError(f"the scenario has {sc.dof} edges; the workbench runs at most {P.MAX_EDGES}", "scenario")
        population = int(params.get("population", 500))
        if population * sc.dof > P.MAX_GENES:
            raise ProtocolError(
                f"population {population} x {sc.dof} edges is over the {P.MAX_GENES} gene limit; choose a smaller population",
                "params.population",
            )
        if visible * sc.dof > P.MAX_FRAME_SEGMENTS:
            raise ProtocolError(
                f"visible individuals {visible} x {sc.dof} edges is over the "
                f"{P.MAX_FRAME_SEGMENTS} segment limit; show fewer individuals",
                "visible",
            )

    def _read_config(self, msg: dict[str, Any]) -> tuple[dict[str, Any], int | None, int]:
        params = P.check_params(msg["params"]) if "params" in msg else dict(self.params)
        seed = P.check_seed(msg.get("seed"))
        visible = P.int_in(msg["visible"], "visible", 1, P.MAX_VISIBLE) if "visible" in msg else self.visible
        return params, seed, visible

    async def _start(
        self, scenario: Scenario, ref: P.ScenarioRef, params: dict[str, Any], seed: int | None, visible: int
    ) -> None:
        self._check_sizes(scenario, params, visible)
        await self.halt()
        engine = await self.in_worker(self._build, scenario, params, seed)
        per_gen = max(1, min(visible, int(engine.config["population"])) * scenario.dof * 4)
        keep = max(1, min(P.MAX_REPLAY_GENERATIONS, P.MAX_REPLAY_FLOATS // per_gen))
        self.scenario, self.ref, self.engine, self.params, self.visible = (
            scenario,
            ref,
            engine,
            params,
            visible,
        )
        with self.replay_lock:
            self.replay = deque(maxlen=keep)
        snap = await self.in_worker(self._snapshot, engine)
        history = await self.in_worker(lambda: list(engine.history))
        self.config, self.seed = engine_config(engine), int(engine.seed)  # fixed for the run: read once
        self.state, self.remaining = "idle", 0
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

    async def on_load(self, msg: dict[str, Any]) -> None:
        ref = P.check_scenario_ref(P.require(msg, "scenario"), self.bench.bundled(), self.bench.cli_name)
        params, seed, visible = self._read_config(msg)
        scenario = await self.loop.run_in_executor(self.bench.executor, self.bench.load, ref)
        await self._start(scenario, ref, params, seed, visible)

    async def on_configure(self, msg: dict[str, Any]) -> None:
        if self.scenario is None or self.ref is None:
            raise ProtocolError("load a scenario first")
        params, seed, visible = self._read_config(msg)
        await self._start(self.scenario, self.ref, params, seed, visible)

    def _need_engine(self) -> Any:
        if self.engine is None:
            raise ProtocolError("load a scenario first")
        return self.engine

    async def on_evolve(self, msg: dict[str, Any]) -> None:
        self._need_engine()
        n = P.int_in(P.require(msg, "generations"), "generations", 1, P.MAX_GENERATIONS)
        if self.state != "idle":
            raise ProtocolError(f"the run is already evolving ({self.remaining} generations left); stop it first")
        self.state, self.remaining = "running", n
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
                stats, snap = await self.in_worker(self._advance, engine, n)
                self.remaining = max(0, self.remaining - n)
                self.last_activity = time.monotonic()
                await self.send_frame(stats, snap)
                pause = FRAME_INTERVAL - (time.monotonic() - started)
                if pause > 0 and self.remaining > 0:
                    await asyncio.sleep(pause)
            self.state = "idle"
            await self.send(self.state_msg(self.end_reason or "finished"))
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
        """Stop a streaming evolution (after its current chunk); True when one was stopped."""
        if self.task is None or self.task.done():
            self.task = None
            return False
        self.remaining = 0
        self.end_reason = "stopped"
        self.resume_event.set()
        await self.task
        self.task = None
        self.end_reason = None
        self.state = "idle"
        return True

    async def on_step(self, msg: dict[str, Any]) -> None:
        engine = self._need_engine()
        if self.state == "running":
            raise ProtocolError("the run is evolving; pause it to step one generation")
        stats, snap = await self.in_worker(self._advance, engine, 1)
        await self.send_frame(stats, snap)

    async def on_pause(self, msg: dict[str, Any]) -> None:
        self._need_engine()
        if self.state == "running":
            self.state = "paused"
            self.resume_event.clear()
        await self.send(self.state_msg("paused" if self.state == "paused" else "not evolving"))

    async def on_resume(self, msg: dict[str, Any]) -> None:
        self._need_engine()
        if self.state == "paused":
            self.state = "running"
            self.resume_event.set()
        await self.send(self.state_msg("resumed" if self.state == "running" else "not paused"))

    async def on_stop(self, msg: dict[str, Any]) -> None:
        self._need_engine()
        if not await self.halt():  # a stopped evolution reports its own end ("stopped")
            await self.send(self.state_msg("not evolving"))

    async def on_speed(self, msg: dict[str, Any]) -> None:
        self.generations_per_frame = P.int_in(
            P.require(msg, "generations_per_frame"), "generations_per_frame", 1, P.MAX_GENERATIONS_PER_FRAME
        )
        await self.send(self.state_msg("speed"))

    async def on_replay(self, msg: dict[str, Any]) -> None:
        self._need_engine()
        g = P.int_in(P.require(msg, "generation"), "generation", 0, self.generation)
        snap = self._find(g)
        await self.send({"type": "replay", "generation": g, "individuals": snap.individuals(), "kept": self._kept()})

    def _find(self, g: int) -> Snapshot:
        with self.replay_lock:
            for snap in self.replay:
                if snap.generation == g:
                    return snap
            first, last = (self.replay[0].generation, self.replay[-1].generation) if self.replay else (0, 0)
        raise ProtocolError(f"generation {g} is no longer kept for replay; kept: {first} to {last}", "generation")

    async def on_export(self, msg: dict[str, Any]) -> None:
        engine = self._need_engine()
        what = P.require(msg, "what")
        if what not in P.EXPORTS:
            raise ProtocolError(f"what must be one of {', '.join(P.EXPORTS)}, got {what!r}"[:200], "what")
        assert self.ref is not None and self.scenario is not None
        stem = _stem(self.ref.name)
        if what == "statistics-csv":
            rows = await self.in_worker(lambda: [stats_dict(s) for s in engine.history])
            buf = io.StringIO()
            keys = list(rows[0]) if rows else []
            w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
            w.writeheader()
            w.writerows(rows)
            filename, mime, text = f"{stem}-statistics.csv", "text/csv", buf.getvalue()
        elif what == "statistics-json":
            rows = await self.in_worker(lambda: [stats_dict(s) for s in engine.history])
            doc = {"scenario": self.ref.name, "config": self.config, "statistics": rows}
            filename, mime, text = (
                f"{stem}-statistics.json",
                "application/json",
                json.dumps(doc, indent=1) + "\n",
            )
        elif what == "board-svg":
            if "generation" in msg:
                snap = self._find(P.int_in(msg["generation"], "generation", 0, self.generation))
            else:
                with self.replay_lock:
                    snap = self.replay[-1]
            limbs = [(snap.segments[i].tolist(), bool(snap.violations[i] == 0)) for i in range(len(snap.segments))]
            text = render.svg(
                self.scenario,
                limbs,
                title=f"{self.ref.name}, generation {snap.generation}",
                walls=bool(self.config.get("walls", True)),
            )
            filename, mime = f"{stem}-generation-{snap.generation}.svg", "image/svg+xml"
        elif what == "solution":
            doc = await self.in_worker(engine.solution, self.ref.name)
            filename, mime, text = (
                f"{stem}.solution.json",
                "application/json",
                json.dumps(doc, indent=1) + "\n",
            )
        else:
            doc = self.config_document()
            filename, mime, text = f"{stem}-config.json", "application/json", json.dumps(doc, indent=1) + "\n"
        await self.send({"type": "export", "what": what, "filename": filename, "mime": mime, "text": text})

    def config_document(self) -> dict[str, Any]:
        """The run's whole configuration, loadable again by the page (docs/gui.md)."""
        assert self.ref is not None
        scenario: dict[str, Any] = {"source": self.ref.source, "name": self.ref.name}
        if self.ref.source == "upload":
            scenario["text"] = self.ref.text
        return {
            "treeik": "gui-config",
            "version": 1,
            "scenario": scenario,
            "params": dict(self.config),
            "seed": str(self.seed),
            "visible": self.visible,
            "generations_per_frame": self.generations_per_frame,
        }

    async def on_ping(self, msg: dict[str, Any]) -> None:
        ident = msg.get("id")
        if not (ident is None or isinstance(ident, (int, str)) and len(str(ident)) <= 64):
            raise ProtocolError("id must be a short string or integer", "id")
        await self.send({"type": "pong", "id": ident})


def engine_config(engine: Any) -> dict[str, Any]:
    """The engine's parameters that the protocol's ``params`` accepts."""
    names = {p.name for p in P.params()}
    return {k: v for k, v in engine.config.items() if k in names}


def limits() -> dict[str, Any]:
    """The protocol's bounds, as the page and docs/gui.md show them."""
    return {
        "max_message_chars": P.MAX_MESSAGE_CHARS,
        "max_upload_bytes": P.MAX_UPLOAD_BYTES,
        "max_population": P.MAX_POPULATION,
        "max_genes": P.MAX_GENES,
        "max_edges": P.MAX_EDGES,
        "max_visible": P.MAX_VISIBLE,
        "max_frame_segments": P.MAX_FRAME_SEGMENTS,
        "max_generations": P.MAX_GENERATIONS,
        "max_generations_per_frame": P.MAX_GENERATIONS_PER_FRAME,
        "max_replay_generations": P.MAX_REPLAY_GENERATIONS,
        "max_replay_floats": P.MAX_REPLAY_FLOATS,
    }


# ---------------------------------------------------------------- the app
def create_app(
    cli_file: str | None = None,
    *,
    host: str = "127.0.0.1",
    port: int = 8000,
    max_runs: int = DEFAULT_MAX_RUNS,
    idle_timeout: float = DEFAULT_IDLE_TIMEOUT,
) -> FastAPI:
    """The workbench app for a server listening on ``host:port`` (used for the Host/Origin checks).

    ``cli_file`` is read and checked now (``ScenarioError`` when it is malformed).
    """
    bench = Workbench(cli_file, max_runs, idle_timeout)
    app = FastAPI(title="treeik workbench", version=treeik.__version__, docs_url=None, redoc_url=None)
    app.state.bench = bench

    @app.get("/", include_in_schema=False)
    async def index() -> FileResponse:
        return FileResponse(STATIC / "index.html", media_type="text/html")

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    async def plotly_bundle() -> FileResponse:
        return FileResponse(plotly_js(), media_type="text/javascript")

    @app.get("/api/scenarios")
    async def scenarios() -> dict[str, Any]:
        """The scenarios the page may load: bundled names and the command line's file."""
        items = [{"source": "bundled", "name": n} for n in bench.bundled()]
        if bench.cli_name is not None:
            items.insert(0, {"source": "cli", "name": bench.cli_name})
        default = items[0] if bench.cli_name is not None else {"source": "bundled", "name": DEFAULT_SCENARIO}
        return {"scenarios": items, "default": default}

    @app.get("/api/defaults")
    async def defaults() -> dict[str, Any]:
        """The parameters (original defaults, bounds, choices), the name lists and each preset's values."""
        presets = await asyncio.get_running_loop().run_in_executor(bench.executor, bench.preset_configs)
        return {
            "params": [p.to_dict() for p in P.params()],
            "view": dict(P.VIEW_DEFAULTS),
            "presets": presets,
            "names": {
                "presets": list(treeik.PRESETS),
                "crossovers": list(treeik.CROSSOVERS),
                "mutations": list(treeik.MUTATIONS),
                "selections": list(treeik.SELECTIONS),
                "objectives": list(treeik.OBJECTIVES),
            },
            "limits": limits(),
        }

    @app.post(
        "/api/scenarios/parse",
        openapi_extra={
            "requestBody": {
                "required": True,
                "content": {"text/plain": {"schema": {"type": "string", "maxLength": P.MAX_UPLOAD_BYTES}}},
            }
        },
    )
    async def parse(request: Request, name: str = "upload.txt") -> Response:
        """Check an uploaded scenario by content; 422 with the message and line when it is malformed."""
        label = P.upload_label(name)
        declared = request.headers.get("content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > P.MAX_UPLOAD_BYTES):
            return _too_large()
        body = bytearray()
        async for chunk in request.stream():
            body += chunk
            if len(body) > P.MAX_UPLOAD_BYTES:
                return _too_large()
        try:
            sc = Scenario.parse(bytes(body), name=label)
        except ScenarioError as e:
            return JSONResponse({"ok": False, "error": {"message": str(e), "line": e.line}}, status_code=422)
        ref = P.ScenarioRef("upload", label)
        return JSONResponse({"ok": True, "scenario": scenario_summary(sc, ref)})

    @app.websocket("/ws")
    async def ws_run(ws: WebSocket) -> None:
        await ws.accept()
        if len(bench.runs) >= bench.max_runs:
            await ws.send_text(
                json.dumps(
                    {
                        "type": "error",
                        "message": f"too many runs open (at most {bench.max_runs}); close another tab and reload",
                    }
                )
            )
            await ws.close(code=1013, reason="too many runs")
            return
        run = Run(ws, bench)
        bench.runs.add(run)
        try:
            await run.serve()
        except WebSocketDisconnect:
            pass
        finally:
            bench.runs.discard(run)
            await run.close()

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.add_middleware(GuardMiddleware, allowed=allowed_hosts(host, port))
    return app


def _too_large() -> JSONResponse:
    return JSONResponse(
        {
            "ok": False,
            "error": {"message": f"the file is over the {P.MAX_UPLOAD_BYTES} byte limit", "line": None},
        },
        status_code=413,
    )


def serve(
    cli_file: str | None = None,
    *,
    host: str = "127.0.0.1",
    port: int = 8000,
    open_browser: bool = True,
    max_runs: int = DEFAULT_MAX_RUNS,
    idle_timeout: float = DEFAULT_IDLE_TIMEOUT,
) -> None:
    """Listen on ``host:port`` (port 0: any free port), print the address and serve until interrupted."""
    import uvicorn

    if cli_file is not None:
        Scenario.load(cli_file)  # a malformed file is refused (with its line) before anything listens
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
        sock.listen(128)
    except OSError:
        sock.close()
        raise
    port = sock.getsockname()[1]
    app = create_app(cli_file, host=host, port=port, max_runs=max_runs, idle_timeout=idle_timeout)
    shown = "127.0.0.1" if host in ("0.0.0.0", "::", "") else (f"[{host}]" if ":" in host else host)
    url = f"http://{shown}:{port}/"
    config = uvicorn.Config(
        app,
        log_level="warning",
        lifespan="off",
        ws="websockets-sansio",
        ws_max_size=P.MAX_MESSAGE_CHARS * 4 + 1024,
    )
    server = uvicorn.Server(config)
    print(f"treeik gui: serving on {url}  (Ctrl+C stops)", file=sys.stderr, flush=True)
    if open_browser:
        import webbrowser

        threading.Timer(0.6, webbrowser.open, [url]).start()
    server.run(sockets=[sock])

"""The workbench's app: the server-wide state (the command-line scenario, the open runs,
the worker pools, who may connect) and the routes: the page, a small HTTP API and one
WebSocket per browser tab (docs/gui.md). No path from the browser ever reaches the filesystem."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request, WebSocket
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.websockets import WebSocketDisconnect

import treeik
from treeik import schema
from treeik._core import Scenario, ScenarioError
from treeik.bundled import DEFAULT_SCENARIO, bundled_path, bundled_scenarios, load_scenario
from treeik.gui import protocol as P
from treeik.gui.guards import Access, GuardMiddleware
from treeik.gui.pool import Pool, cores
from treeik.gui.session import Run, limits, scenario_summary

STATIC = Path(__file__).with_name("static")
#: Default cap on simultaneous runs (open sockets).
DEFAULT_MAX_RUNS = 16
#: Default idle timeout in seconds: a run with no message and no evolution for this long is freed.
DEFAULT_IDLE_TIMEOUT = 1800.0


def plotly_js() -> Path:
    """The plotly.js bundle shipped inside the ``plotly`` Python package."""
    import plotly

    return Path(plotly.__file__).with_name("package_data") / "plotly.min.js"


class Workbench:
    """Server-wide state: the command-line scenario, the run registry, the worker pools.

    ``steps`` computes generations (one thread per core: the cap on generations computed at
    once for the whole server; each tab has at most one under way); ``executor`` does the short
    work the routes and handlers need (parsing, building an engine, snapshots, exports), so a
    long generation never holds up another tab's ``load``."""

    def __init__(self, cli_file: str | None, max_runs: int, idle_timeout: float) -> None:
        self.cli_name: str | None = None
        self.cli_text: str | None = None
        self.default = DEFAULT_SCENARIO  # the bundled scenario the page opens on without a file
        if cli_file is not None and not Path(cli_file).exists() and cli_file in bundled_scenarios():
            self.default = cli_file  # a bundled name, as every command takes one
        elif cli_file is not None:
            path = Path(cli_file)
            sc = load_scenario(path)  # refuses a bad file now, with its line (an unknown name: the names)
            self.cli_text = sc.to_text()
            self.cli_name = path.name
        self.max_runs = max_runs
        self.idle_timeout = idle_timeout
        self.runs: set[Run] = set()
        self.steps = Pool(cores(), "treeik-step")
        self.executor = Pool(max(2, cores()), "treeik-work")

    def shutdown(self) -> None:
        """Fire every run's cancel token and stop the pools without waiting for a generation under way."""
        for run in list(self.runs):
            run.remaining = 0
            run.cancel.cancel()
            run.closing.cancel()
        self.steps.shutdown(wait=False)
        self.executor.shutdown(wait=False)

    def bundled(self) -> list[str]:
        """Names of the bundled scenarios."""
        return bundled_scenarios()

    def load(self, ref: P.ScenarioRef) -> Scenario:
        """The scenario a reference names; never opens a path coming from the browser."""
        if ref.source == "bundled":
            return Scenario.load(bundled_path(ref.name))
        if ref.source == "cli":
            assert self.cli_text is not None
            return Scenario.parse(self.cli_text, name=ref.name)
        return Scenario.parse(ref.text or "", name=ref.name)


def create_app(
    cli_file: str | None = None,
    *,
    host: str = "127.0.0.1",
    port: int = 8000,
    max_runs: int = DEFAULT_MAX_RUNS,
    idle_timeout: float = DEFAULT_IDLE_TIMEOUT,
    allow_hosts: Iterable[str] = (),
    token: str | None = None,
) -> FastAPI:
    """The workbench app for a server listening on ``host:port`` (used for the Host/Origin checks;
    ``allow_hosts``: more names it answers to). With ``token``, every request must carry it (in
    the URL once, then a cookie; see ``guards.Access``).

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
        default = items[0] if bench.cli_name is not None else {"source": "bundled", "name": bench.default}
        return {"scenarios": items, "default": default}

    @app.get("/api/defaults")
    async def defaults() -> dict[str, Any]:
        """The form (the core's parameter table: types, bounds, choices, a default per preset, help),
        each preset's values, the name lists and the limits."""
        return {
            "params": P.form(),
            "default_preset": schema.DEFAULT_PRESET,
            "view": dict(P.VIEW_DEFAULTS),
            "presets": P.preset_values(),
            "names": {
                "presets": [p["name"] for p in schema.presets()],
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
            sc = await run_in_threadpool_of(bench, Scenario.parse, bytes(body), label)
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
    app.state.access = Access(host, port, allow_hosts, token)
    app.add_middleware(GuardMiddleware, access=app.state.access)
    return app


async def run_in_threadpool_of(bench: Workbench, fn: Any, *args: Any) -> Any:
    """``fn(*args)`` in the workbench's short-work pool (off the event loop)."""
    return await asyncio.get_running_loop().run_in_executor(bench.executor, fn, *args)


def _too_large() -> JSONResponse:
    return JSONResponse(
        {
            "ok": False,
            "error": {"message": f"the file is over the {P.MAX_UPLOAD_BYTES} byte limit", "line": None},
        },
        status_code=413,
    )

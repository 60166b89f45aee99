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
from treeik.gui import protocol as P
from treeik.gui.guards import Access, GuardMiddleware
from treeik.gui.protocol import scenario_summary
from treeik.gui.session import Run
from treeik.gui.tab import limits
from treeik.gui.workbench import Workbench

STATIC = Path(__file__).with_name("static")
#: Default cap on simultaneous runs (open sockets).
DEFAULT_MAX_RUNS = 16
#: Default idle timeout in seconds: a run with no message and no evolution for this long is freed.
DEFAULT_IDLE_TIMEOUT = 1800.0


def plotly_js() -> Path:
    """The plotly.js bundle shipped inside the ``plotly`` Python package."""
    import plotly

    return Path(plotly.__file__).with_name("package_data") / "plotly.min.js"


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

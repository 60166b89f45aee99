"""The workbench shared by several tabs (issue 12, docs/reliability.md): one tab's long generation
never starves the others and stops when its tab closes or asks to stop; SIGINT/SIGTERM stop the
server while a generation is under way; exports and run histories stay bounded; a server listening
beyond loopback checks the Host and wants its launch token; refused handshakes answer as
docs/gui.md says; an evolution stops at the exact pose unless told to continue."""

from __future__ import annotations

import asyncio
import csv
import io
import json
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from http.cookiejar import CookieJar
from pathlib import Path
from typing import Any

import pytest
import uvicorn
import websockets
from fastapi.testclient import TestClient
from starlette.testclient import WebSocketDenialResponse
from treeik import driver
from treeik.generate import breadth_first_tree as tree
from treeik.gui import protocol as P
from treeik.gui.server import create_app

pytestmark = pytest.mark.timeout(240)

ROOT = Path(__file__).resolve().parents[1]
BASE = "http://127.0.0.1:8000"
WS = "ws://127.0.0.1:8000/ws"
ORIGIN = {"origin": BASE}
EXACT_LINE = re.compile(r"exact pose at generation (\d+) \(([0-9.,]+) ms\)")


BIG = tree(4094)  # the tree: inside the workbench's limits (4096 edges)


# ---------------------------------------------------------------- helpers
class Server:
    """The workbench on a free loopback port, served by uvicorn in a thread."""

    def __init__(self, **kwargs: Any) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(256)
        self.port = self.sock.getsockname()[1]
        self.app = create_app(host="127.0.0.1", port=self.port, **kwargs)
        config = uvicorn.Config(
            self.app, log_level="warning", lifespan="off", ws="websockets-sansio", timeout_graceful_shutdown=0.5
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True)

    @property
    def bench(self) -> Any:
        return self.app.state.bench

    @property
    def ws(self) -> str:
        return f"ws://127.0.0.1:{self.port}/ws"

    @property
    def origin(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def __enter__(self) -> Server:
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            assert time.monotonic() < deadline, "server did not start"
            time.sleep(0.02)
        return self

    def __exit__(self, *exc: object) -> None:
        self.bench.shutdown()
        self.server.should_exit = True
        self.thread.join(timeout=30)
        self.sock.close()


async def until(ws: Any, kind: str, **match: Any) -> dict[str, Any]:
    """The next message of ``kind`` (with these field values); an unexpected error fails."""
    while True:
        msg = json.loads(await ws.recv())
        assert msg["type"] != "error" or kind == "error", msg
        if msg["type"] == kind and all(msg.get(k) == v for k, v in match.items()):
            return msg


async def light_load(server: Server) -> dict[str, Any]:
    """A second client: open a tab, load the report example, get its generation 0."""
    async with websockets.connect(server.ws, origin=server.origin) as ws:
        await until(ws, "hello")
        await ws.send(json.dumps({"type": "load", "scenario": {"source": "bundled", "name": "report-example"}}))
        await until(ws, "loaded")
        return await until(ws, "frame")


def slow_driver(started: threading.Event) -> Any:
    """A stand-in for ``treeik.driver.run`` whose generation lasts until the run's cancel token fires
    (as a long generation of the core does, which looks at the token between its slices)."""
    real = driver.run

    def run(engine: Any, stop: Any, observers: Any = (), cancel: Any = None, **kw: Any) -> Any:
        started.set()
        deadline = time.monotonic() + 120
        while not (cancel is not None and cancel.cancelled) and time.monotonic() < deadline:
            time.sleep(0.005)
        return real(engine, stop, observers, cancel, **kw)  # the token has fired: ends at once, "cancelled"

    return run


# ---------------------------------------------------------------- 1. one heavy tab among others
def test_a_long_generation_starves_no_other_client_and_stops_when_its_tab_closes(monkeypatch: pytest.MonkeyPatch) -> None:
    started = threading.Event()
    monkeypatch.setattr(driver, "run", slow_driver(started))

    async def scenario(server: Server) -> None:
        heavy = await websockets.connect(server.ws, origin=server.origin, max_size=2**26)
        await until(heavy, "hello")
        await heavy.send(
            json.dumps(
                {
                    "type": "load",
                    "scenario": {"source": "upload", "name": "big.txt", "text": BIG},
                    "params": {"preset": "report", "population": 60},
                    "visible": 1,
                }
            )
        )
        await until(heavy, "frame")
        await heavy.send(json.dumps({"type": "step"}))
        assert await asyncio.to_thread(started.wait, 30)
        run = next(iter(server.bench.runs))
        # while the heavy tab's generation runs, another tab loads and the HTTP API answers
        frame = await asyncio.wait_for(light_load(server), timeout=60)
        assert frame["generation"] == 0
        with await asyncio.to_thread(urllib.request.urlopen, f"{server.origin}/api/defaults", None, 60) as r:
            assert r.status == 200 and json.loads(r.read())["default_preset"] == "fast"
        assert not run.cancel.cancelled
        await heavy.close()  # the tab goes away in the middle of its generation
        deadline = time.monotonic() + 60
        while (server.bench.runs or server.bench.steps.running) and time.monotonic() < deadline:
            await asyncio.sleep(0.02)
        assert run.cancel.cancelled, "a closed tab must fire its run's cancel token"
        assert not server.bench.runs and server.bench.steps.running == 0, "the generation must end when its tab closes"

    with Server() as server:
        asyncio.run(scenario(server))


def test_stop_ends_a_step_under_way_at_its_next_slice(monkeypatch: pytest.MonkeyPatch) -> None:
    started = threading.Event()
    monkeypatch.setattr(driver, "run", slow_driver(started))
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            assert ws.receive_json()["type"] == "hello"
            ws.send_json({"type": "load", "scenario": {"source": "bundled", "name": "report-example"}})
            while ws.receive_json()["type"] != "frame":
                pass
            ws.send_json({"type": "step"})
            assert started.wait(30)
            ws.send_json({"type": "stop"})  # read while the step runs: the token fires at once
            frame = ws.receive_json()
            assert frame["type"] == "frame" and frame["interrupted"] is True
            assert ws.receive_json()["reason"] == "not evolving"  # then the stop itself is answered
            monkeypatch.undo()
            ws.send_json({"type": "step"})  # the token is ready again: the next step is whole
            after = ws.receive_json()
            assert after["generation"] == frame["generation"] + 1 and after["interrupted"] is False


def test_stop_cuts_a_real_long_generation_short() -> None:
    # The report's algorithm on the 4094-edge tree with a large population: the core looks at the
    # token between the slices of one generation.
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            assert ws.receive_json()["type"] == "hello"
            ws.send_text(
                json.dumps(
                    {
                        "type": "load",
                        "scenario": {"source": "upload", "name": "big.txt", "text": BIG},
                        "params": {"preset": "report", "population": 900},
                        "visible": 1,
                        "seed": 1,
                    }
                )
            )
            while ws.receive_json()["type"] != "frame":
                pass
            ws.send_json({"type": "step"})
            ws.send_json({"type": "stop"})
            frame = ws.receive_json()
            assert frame["type"] == "frame" and frame["interrupted"] is True


def test_one_tab_computes_one_generation_at_a_time_and_its_queue_is_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    started = threading.Event()
    monkeypatch.setattr(driver, "run", slow_driver(started))
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        bench = c.app.state.bench  # type: ignore[attr-defined]
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            assert ws.receive_json()["type"] == "hello"
            ws.send_json({"type": "load", "scenario": {"source": "bundled", "name": "report-example"}})
            while ws.receive_json()["type"] != "frame":
                pass
            for _ in range(P.MAX_WAITING + 5):
                ws.send_json({"type": "step"})
            assert started.wait(30)
            assert bench.steps.running == 1  # the queued steps wait their turn
            ws.send_json({"type": "stop"})  # gets through the full queue
            refused = 0
            while (m := ws.receive_json())["type"] == "error":
                assert "too many messages waiting" in m["message"] and m["request"] == "step"
                refused += 1
            assert refused >= 4 and m["type"] == "frame" and m["interrupted"] is True
    deadline = time.monotonic() + 60
    while bench.steps.running and time.monotonic() < deadline:  # the closed socket dropped the queued steps
        time.sleep(0.02)
    assert bench.steps.running == 0


def _serve(*args: str) -> tuple[subprocess.Popen[str], str]:
    p = subprocess.Popen(
        [sys.executable, "-c", "import sys; from treeik.cli import main; sys.exit(main())", "gui", "--no-browser", *args],
        stderr=subprocess.PIPE,
        text=True,
    )
    assert p.stderr is not None
    return p, p.stderr.readline()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_the_server_while_a_tab_computes_a_long_generation(sig: signal.Signals) -> None:
    # The reproduction: the fast preset's first generation on the 4094-edge tree takes minutes.
    p, banner = _serve("--port", "0")
    try:
        port = int(re.search(r"127\.0\.0\.1:(\d+)/", banner).group(1))  # type: ignore[union-attr]

        async def heavy() -> None:
            async with websockets.connect(f"ws://127.0.0.1:{port}/ws", origin=f"http://127.0.0.1:{port}", max_size=2**26) as ws:
                await until(ws, "hello")
                await ws.send(
                    json.dumps({"type": "load", "scenario": {"source": "upload", "name": "b.txt", "text": BIG}, "visible": 1})
                )
                await until(ws, "frame")
                await ws.send(json.dumps({"type": "step"}))
                await asyncio.sleep(1.0)  # the generation is under way
                p.send_signal(sig)
                await asyncio.sleep(0.2)

        asyncio.run(heavy())
        t0 = time.monotonic()
        try:
            code = p.wait(timeout=60)
        except subprocess.TimeoutExpired:
            pytest.fail(f"treeik gui did not stop on {sig.name} while a generation was under way")
        print(f"\n{sig.name}: the server stopped {time.monotonic() - t0 + 0.2:.2f} s after the signal")
        assert code in (0, 130, -sig)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        assert p.stderr is not None
        p.stderr.close()


# ---------------------------------------------------------------- 2. bounded exports and histories
def test_exports_of_long_runs_are_bounded_and_sent_in_parts(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(P, "MAX_EXPORT_GENERATIONS", 10)
    monkeypatch.setattr(P, "MAX_EXPORT_CHARS", 500)
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            assert ws.receive_json()["type"] == "hello"
            ws.send_json({"type": "load", "scenario": {"source": "bundled", "name": "report-example"}, "seed": 3})
            while ws.receive_json()["type"] != "frame":
                pass
            ws.send_json({"type": "speed", "generations_per_frame": 10})
            ws.send_json({"type": "evolve", "generations": 30, "continue_after_exact": True})
            while not ((m := ws.receive_json())["type"] == "state" and m.get("reason") == "finished"):
                pass
            for what in ("statistics-csv", "statistics-json"):
                ws.send_json({"type": "export", "what": what})
                parts = []
                while True:
                    m = ws.receive_json()
                    if m["type"] != "export":
                        continue
                    assert len(m["text"]) <= 500 and m["part"] == len(parts) and m["parts"] > 1
                    parts.append(m["text"])
                    if m["part"] == m["parts"] - 1:
                        break
                text = "".join(parts)
                if what == "statistics-csv":
                    gens = [int(r["generation"]) for r in csv.DictReader(io.StringIO(text))]
                else:
                    doc = json.loads(text)
                    gens = [r["generation"] for r in doc["statistics"]]
                    assert doc["dropped_generations"] == 21
                assert gens == [0, *range(22, 31)]  # generation 0 and the latest ones, 10 rows in all


def test_a_run_evolves_a_bounded_number_of_generations(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(P, "MAX_RUN_GENERATIONS", 12)
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            assert ws.receive_json()["type"] == "hello"
            ws.send_json({"type": "load", "scenario": {"source": "bundled", "name": "report-example"}})
            while ws.receive_json()["type"] != "frame":
                pass
            ws.send_json({"type": "evolve", "generations": 100, "continue_after_exact": True})
            while not ((m := ws.receive_json())["type"] == "state" and m["state"] == "idle"):
                pass
            assert m["generation"] == 12
            ws.send_json({"type": "step"})
            err = ws.receive_json()
            assert err["type"] == "error" and "the most one run may" in err["message"]


# ---------------------------------------------------------------- 3. beyond loopback: Host names and the token
def test_beyond_loopback_every_request_needs_the_launch_token() -> None:
    app = create_app(host="0.0.0.0", port=8000, token="s3cret-token")
    with TestClient(app, base_url=BASE) as c:
        assert c.get("/api/defaults").status_code == 403
        assert c.get("/?token=wrong").status_code == 403
        with pytest.raises(WebSocketDenialResponse) as denied:
            with c.websocket_connect(WS, headers=ORIGIN):
                pass
        assert denied.value.status_code == 403 and "token" in denied.value.text
        # the address printed: the token in the URL once, then a cookie
        first = c.get("/?token=s3cret-token", follow_redirects=False)
        assert first.status_code == 303 and first.headers["location"] == "/"
        cookie = first.headers["set-cookie"]
        assert "treeik-token-8000=s3cret-token" in cookie and "HttpOnly" in cookie and "SameSite=Strict" in cookie
        assert c.get("/").status_code == 200 and c.get("/api/defaults").status_code == 200
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            assert ws.receive_json()["type"] == "hello"
    with TestClient(app, base_url=BASE) as fresh:  # no cookie: the token in the URL or a header works too
        with fresh.websocket_connect(WS + "?token=s3cret-token", headers=ORIGIN) as ws:
            assert ws.receive_json()["type"] == "hello"
        assert fresh.get("/api/scenarios", headers={"authorization": "token s3cret-token"}).status_code == 200


def test_loopback_needs_no_token() -> None:
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        assert c.get("/api/defaults").status_code == 200


def test_allow_host_adds_a_name_and_foreign_names_stay_refused() -> None:
    with TestClient(create_app(host="0.0.0.0", port=8000, allow_hosts=["proxy.example"]), base_url=BASE) as c:
        assert c.get("/api/defaults", headers={"host": "proxy.example:8000"}).status_code == 200
        assert c.get("/api/defaults", headers={"host": "evil.example:8000"}).status_code == 400
        assert c.get("/api/defaults", headers={"host": "proxy.example:8001"}).status_code == 400
        with c.websocket_connect("ws://proxy.example:8000/ws", headers={"origin": "http://proxy.example:8000"}) as ws:
            assert ws.receive_json()["type"] == "hello"


def test_a_wildcard_bind_prints_the_address_with_its_token_and_warns() -> None:
    p, banner = _serve("--host", "0.0.0.0", "--port", "0")
    try:
        assert p.stderr is not None
        warning = p.stderr.readline()
        m = re.search(r"serving on (http://([^/]+):(\d+)/\?token=([A-Za-z0-9_-]{20,}))", banner)
        assert m, banner
        url, shown, port = m.group(1), m.group(2), int(m.group(3))
        assert "WARNING" in warning and "reachable from the network" in warning
        assert shown != "0.0.0.0"
        base = f"http://127.0.0.1:{port}"
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(f"{base}/api/defaults", timeout=30)
        assert refused.value.code == 403
        refused.value.close()
        jar = CookieJar()
        opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor(jar))
        with opener.open(url, timeout=30) as page:  # the printed address opens the page
            assert page.status == 200
        # then the cookie carries the token
        with opener.open(f"http://{shown}:{port}/api/defaults", timeout=30) as api:
            assert api.status == 200

        async def rebinding() -> None:
            # DNS rebinding: a page of evil.example resolved to this machine
            with pytest.raises(websockets.InvalidStatus) as info:
                await websockets.connect(
                    f"ws://127.0.0.1:{port}/ws",
                    origin=f"http://evil.example:{port}",
                    additional_headers={"host": f"evil.example:{port}"},
                )
            assert info.value.response.status_code == 400

        asyncio.run(rebinding())
    finally:
        p.terminate()
        p.wait(timeout=30)
        assert p.stderr is not None
        p.stderr.close()


# ---------------------------------------------------------------- 4. refused handshakes, as documented
def test_refused_websocket_handshakes_answer_as_documented() -> None:
    doc = (ROOT / "docs" / "gui.md").read_text()
    assert "HTTP 403" in doc and "1006" in doc  # docs/gui.md: refused before the handshake completes

    async def refused(server: Server) -> None:
        with pytest.raises(websockets.InvalidStatus) as info:
            await websockets.connect(server.ws, origin="http://evil.example")
        assert info.value.response.status_code == 403
        assert b"may not use this server" in info.value.response.body
        async with websockets.connect(server.ws, origin=server.origin) as ws:  # its own origin still works
            assert json.loads(await ws.recv())["type"] == "hello"

    with Server() as server:
        asyncio.run(refused(server))


# ---------------------------------------------------------------- 5. the exact pose
@pytest.fixture
def sock() -> Iterator[Any]:
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url=BASE) as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            assert ws.receive_json()["type"] == "hello"
            yield ws


def _idle(ws: Any) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    frames = []
    while True:
        m = ws.receive_json()
        assert m["type"] != "error", m
        if m["type"] == "frame":
            frames.append(m)
        if m["type"] == "state" and m["state"] == "idle":
            return m, frames


def test_evolution_stops_at_the_exact_pose_and_says_where(sock: Any) -> None:
    sock.send_json({"type": "load", "scenario": {"source": "bundled", "name": "report-example"}, "seed": 7})
    while sock.receive_json()["type"] != "frame":
        pass
    sock.send_json({"type": "evolve", "generations": 100})
    end, frames = _idle(sock)
    assert end["reason"] == "exact"
    m = EXACT_LINE.fullmatch(end["message"])
    assert m, end
    g = int(m.group(1))
    assert end["generation"] == g == frames[-1]["generation"] < 100  # the fast preset: at generation 1
    assert frames[-1]["exact"]["generation"] == g
    # evolving again stops at once: nothing left to find
    sock.send_json({"type": "evolve", "generations": 100})
    again, frames = _idle(sock)
    assert again["reason"] == "exact" and again["generation"] == g and frames == []
    # unless the user chooses to go on
    sock.send_json({"type": "evolve", "generations": 5, "continue_after_exact": True})
    on, _ = _idle(sock)
    assert on["reason"] == "finished" and on["generation"] == g + 5


def test_an_inexact_run_evolves_all_its_generations(sock: Any) -> None:
    sock.send_json({"type": "load", "scenario": {"source": "bundled", "name": "unreachable"}, "seed": 7})
    while sock.receive_json()["type"] != "frame":
        pass
    sock.send_json({"type": "evolve", "generations": 6})
    end, frames = _idle(sock)
    assert end["reason"] == "finished" and end["generation"] == 6 and frames[-1]["exact"] is None


def test_continue_after_exact_must_be_a_boolean(sock: Any) -> None:
    sock.send_json({"type": "evolve", "generations": 5, "continue_after_exact": "yes"})
    err = sock.receive_json()
    assert err["type"] == "error" and err["field"] == "continue_after_exact"

"""A bounded load test over loopback: 50 simultaneous WebSocket runs on a real
uvicorn server, each loading a scenario and stepping, all answered; the run
cap holds; every run is freed afterwards and memory stays bounded. Then one
heavy tab evolving a 4094-edge tree while a second client loads and asks for
the defaults, and the heavy tab's stop. Latencies are printed
(``pytest -s tests/test_load.py``) for docs/reliability.md, never asserted."""

from __future__ import annotations

import asyncio
import json
import statistics
import time
import urllib.request
from collections.abc import Iterator
from typing import Any

import pytest
import websockets
from test_gui_hardening import Server
from treeik.generate import breadth_first_tree as tree

pytestmark = pytest.mark.timeout(240)

RUNS = 50
STEPS = 10


def _rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


@pytest.fixture
def server() -> Iterator[Server]:
    with Server(max_runs=RUNS) as s:
        yield s


async def _until(ws: Any, kind: str) -> dict[str, Any]:
    while True:
        msg = json.loads(await ws.recv())
        assert msg["type"] != "error" or kind == "error", msg
        if msg["type"] == kind:
            return msg


async def _client(url: str, origin: str, opened: asyncio.Barrier, release: asyncio.Event) -> list[float]:
    """One tab: load, then STEPS steps, timing each from send to its frame."""
    async with websockets.connect(url, origin=origin, max_size=2**24) as ws:
        assert json.loads(await ws.recv())["type"] == "hello"
        await ws.send(
            json.dumps(
                {
                    "type": "load",
                    "scenario": {"source": "bundled", "name": "report-example"},
                    "params": {"population": 60, "tournament": 4},
                    "seed": "1",
                    "visible": 10,
                }
            )
        )
        await _until(ws, "loaded")
        await _until(ws, "frame")
        await opened.wait()  # every run is open at once before anyone steps
        times = []
        for g in range(1, STEPS + 1):
            t0 = time.perf_counter()
            await ws.send(json.dumps({"type": "step"}))
            frame = await _until(ws, "frame")
            times.append(time.perf_counter() - t0)
            assert frame["generation"] == g
        await release.wait()  # hold the socket until the cap has been checked
        return times


async def _load(port: int, server: Server) -> tuple[list[list[float]], int]:
    url, origin = f"ws://127.0.0.1:{port}/ws", f"http://127.0.0.1:{port}"
    opened = asyncio.Barrier(RUNS + 1)
    release = asyncio.Event()
    tasks = [asyncio.create_task(_client(url, origin, opened, release)) for _ in range(RUNS)]
    await asyncio.wait_for(opened.wait(), timeout=120)
    assert len(server.bench.runs) == RUNS
    # One more tab while all 50 are open: refused with an error and close code 1013.
    async with websockets.connect(url, origin=origin) as extra:
        msg = json.loads(await extra.recv())
        assert msg["type"] == "error" and "too many runs" in msg["message"]
        with pytest.raises(websockets.ConnectionClosed) as info:
            await extra.recv()
        refused = info.value.rcvd.code if info.value.rcvd else -1
    release.set()
    results = await asyncio.wait_for(asyncio.gather(*tasks), timeout=180)
    return results, refused


def test_fifty_concurrent_runs(server: Server) -> None:
    rss0 = _rss_mib()
    results, refused = asyncio.run(_load(server.port, server))
    assert refused == 1013
    assert len(results) == RUNS and all(len(r) == STEPS for r in results)
    deadline = time.monotonic() + 30
    while server.bench.runs and time.monotonic() < deadline:  # closing sockets free their runs
        time.sleep(0.05)
    assert not server.bench.runs
    rss1 = _rss_mib()
    latencies = sorted(t for r in results for t in r)
    p50 = statistics.median(latencies)
    p99 = latencies[int(0.99 * (len(latencies) - 1))]
    print(
        f"\nload: {RUNS} runs x {STEPS} steps: step latency p50 {p50 * 1000:.1f} ms, "
        f"p99 {p99 * 1000:.1f} ms, max {latencies[-1] * 1000:.1f} ms; RSS {rss0:.0f} -> {rss1:.0f} MiB"
    )
    # 50 runs of 60 individuals hold a few MiB each; far more growth would mean runs are not freed.
    assert rss1 - rss0 < 400

    # The server is still responsive for a new tab.
    async def again() -> None:
        async with websockets.connect(f"ws://127.0.0.1:{server.port}/ws", origin=f"http://127.0.0.1:{server.port}") as ws:
            assert json.loads(await ws.recv())["type"] == "hello"

    asyncio.run(again())


# ---------------------------------------------------------------- one heavy tab among light ones
LIGHT = 10


def _get(url: str) -> bytes:
    with urllib.request.urlopen(url, timeout=60) as r:
        return r.read()


async def _heavy_and_light(port: int) -> dict[str, Any]:
    url, origin = f"ws://127.0.0.1:{port}/ws", f"http://127.0.0.1:{port}"
    out: dict[str, Any] = {"load": [], "defaults": []}
    async with websockets.connect(url, origin=origin, max_size=2**26) as heavy:
        await _until(heavy, "hello")
        # 4094 edges, the report's algorithm at population 900 (3.7 million joint angles, inside the limits):
        # every generation takes about a second of both cores
        await heavy.send(
            json.dumps(
                {
                    "type": "load",
                    "scenario": {"source": "upload", "name": "big.txt", "text": tree(4094)},
                    "params": {"preset": "report", "population": 900},
                    "visible": 1,
                    "seed": "1",
                }
            )
        )
        await _until(heavy, "frame")
        await heavy.send(json.dumps({"type": "evolve", "generations": 1000}))
        await _until(heavy, "frame")  # evolving
        out["rss_heavy"] = _rss_mib()
        for _ in range(LIGHT):
            t0 = time.perf_counter()
            async with websockets.connect(url, origin=origin) as ws:
                await _until(ws, "hello")
                await ws.send(json.dumps({"type": "load", "scenario": {"source": "bundled", "name": "report-example"}}))
                await _until(ws, "frame")
            out["load"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            body = await asyncio.to_thread(_get, f"{origin}/api/defaults")
            out["defaults"].append(time.perf_counter() - t0)
            assert json.loads(body)["default_preset"] == "fast"
        t0 = time.perf_counter()
        await heavy.send(json.dumps({"type": "stop"}))
        stopped = await _until(heavy, "state")
        while stopped.get("reason") != "stopped":
            stopped = await _until(heavy, "state")
        out["stop"] = time.perf_counter() - t0
        out["generation"] = stopped["generation"]
    return out


def test_a_heavy_tab_leaves_other_clients_responsive(server: Server) -> None:
    rss0 = _rss_mib()
    out = asyncio.run(asyncio.wait_for(_heavy_and_light(server.port), timeout=200))
    assert len(out["load"]) == LIGHT and len(out["defaults"]) == LIGHT
    assert out["generation"] < 1000  # the stop ended the evolution
    deadline = time.monotonic() + 30
    while server.bench.runs and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not server.bench.runs
    load, defaults = sorted(out["load"]), sorted(out["defaults"])
    print(
        f"\nheavy tab (4094 edges, population 900): a second client's load p50 {statistics.median(load) * 1000:.0f} ms, "
        f"max {load[-1] * 1000:.0f} ms; GET /api/defaults p50 {statistics.median(defaults) * 1000:.0f} ms, "
        f"max {defaults[-1] * 1000:.0f} ms; stop to idle {out['stop'] * 1000:.0f} ms at generation {out['generation']}; "
        f"RSS {rss0:.0f} -> {out['rss_heavy']:.0f} (heavy tab open) -> {_rss_mib():.0f} MiB"
    )

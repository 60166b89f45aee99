"""One heavy tab among others on a real ``treeik gui`` server (docs/reliability.md, "Figures"):
issue 12's reproduction. A tab uploads a full-binary 4,094-edge tree, sends one ``step`` on the fast
preset and closes; while that generation runs, a second client opens a tab and loads the report
example, and asks ``GET /api/defaults``, ten times each. Then the server gets SIGTERM (and, on a new
server, SIGINT) and the time to its exit is taken. The server's memory (RSS) is read from /proc.

    pip install -e .
    python benchmarks/gui_shared_bench.py

Every time here depends on the machine and on what else runs on it.
"""

from __future__ import annotations

import asyncio
import json
import re
import signal
import statistics
import subprocess
import sys
import time
import urllib.request

import websockets
from treeik.generate import breadth_first_tree

EDGES = 4094
ROUNDS = 10


def rss_mib(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


def start() -> tuple[subprocess.Popen[str], int]:
    entry = "import sys; from treeik.cli import main; sys.exit(main())"
    cmd = [sys.executable, "-c", entry, "gui", "--no-browser", "--port", "0"]
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    assert p.stderr is not None
    m = re.search(r":(\d+)/", p.stderr.readline())
    assert m, "no address printed"
    return p, int(m.group(1))


async def heavy(port: int) -> None:
    origin = f"http://127.0.0.1:{port}"
    async with websockets.connect(f"ws://127.0.0.1:{port}/ws", origin=origin, max_size=2**26) as ws:
        await ws.recv()
        scenario = {"source": "upload", "name": "big.txt", "text": breadth_first_tree(EDGES)}
        await ws.send(json.dumps({"type": "load", "scenario": scenario, "params": {"preset": "fast"}, "visible": 1}))
        while json.loads(await ws.recv())["type"] != "frame":
            pass
        await ws.send(json.dumps({"type": "step"}))
        await asyncio.sleep(0.5)  # the generation is under way; then the tab closes


async def light(port: int) -> float:
    t0 = time.perf_counter()
    async with websockets.connect(f"ws://127.0.0.1:{port}/ws", origin=f"http://127.0.0.1:{port}") as ws:
        await ws.recv()
        await ws.send(json.dumps({"type": "load", "scenario": {"source": "bundled", "name": "report-example"}}))
        while json.loads(await ws.recv())["type"] != "frame":
            pass
    return time.perf_counter() - t0


def defaults(port: int) -> float:
    t0 = time.perf_counter()
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/defaults", timeout=60) as r:
        r.read()
    return time.perf_counter() - t0


async def clients(port: int) -> tuple[list[float], list[float]]:
    await heavy(port)
    await asyncio.sleep(1.0)
    loads, defs = [], []
    for _ in range(ROUNDS):
        loads.append(await asyncio.wait_for(light(port), timeout=60))
        defs.append(await asyncio.to_thread(defaults, port))
    return loads, defs


def main() -> None:
    for sig in (signal.SIGTERM, signal.SIGINT):
        p, port = start()
        rss0 = rss_mib(p.pid)
        loads, defs = asyncio.run(clients(port))
        rss1 = rss_mib(p.pid)
        t0 = time.perf_counter()
        p.send_signal(sig)
        try:
            p.wait(timeout=30)
            stopped = f"{time.perf_counter() - t0:.2f} s"
        except subprocess.TimeoutExpired:
            stopped = "no exit within 30 s"
            p.kill()
            p.wait()
        assert p.stderr is not None
        p.stderr.close()
        print(
            f"{sig.name}: second client's load p50 {statistics.median(loads) * 1000:.0f} ms, max {max(loads) * 1000:.0f} ms; "
            f"/api/defaults p50 {statistics.median(defs) * 1000:.1f} ms, max {max(defs) * 1000:.1f} ms; "
            f"server RSS {rss0:.0f} -> {rss1:.0f} MiB; exit after {sig.name}: {stopped}",
            flush=True,
        )


if __name__ == "__main__":
    main()

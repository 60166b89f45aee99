"""Updates per second of the workbench's direct manipulation (docs/performance.md, "Dragging in the
workbench"): a WebSocket client drives a real ``treeik gui`` server as the page does.

    pip install -e .
    python benchmarks/gui_drag_bench.py                  # report-example, chain-and-unbalanced, deep-tree (depth 5)
    python benchmarks/gui_drag_bench.py --updates 600 --scenarios deep-tree --budgets 30,100

For each scenario, strategy and per-frame budget (evaluations), the client loads a still scenario in
Track mode and drags target 0 round a small circle about its place (a full turn over the run):

- "paced" is the page's own rhythm: one ``track_drag`` in flight, the next sent when its
  ``track_frame`` arrives, so the figure is the most updates per second the server gives one tab
  (each update: the message, one ``Tracker.step`` in a worker thread, the pose back);
- "flood" sends positions at 240 a second regardless (a mouse faster than any screen), for the same
  number of updates; the server coalesces them (only the newest pending position is solved), so it
  answers at its own rate and the last frame is at the last position sent.

Every time here depends on the machine and on what else runs on it.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import re
import subprocess
import sys
import time
from typing import Any

from websockets.asyncio.client import ClientConnection, connect

STRATEGIES = ("restart", "warm", "predict")


async def until(ws: ClientConnection, kind: str, **match: Any) -> dict[str, Any]:
    while True:
        msg = json.loads(await ws.recv())
        if msg["type"] == "error":
            raise RuntimeError(msg)
        if msg["type"] == kind and all(msg.get(k) == v for k, v in match.items()):
            return msg


def path(loaded: dict[str, Any], n: int) -> list[tuple[float, float]]:
    sc = loaded["scenario"]
    x0, y0 = sc["targets"][0]
    r = 0.03 * max(sc["width"], sc["height"])
    clamp = lambda v, hi: min(hi, max(0.0, v))  # noqa: E731
    return [
        (
            clamp(x0 + r * math.cos(2 * math.pi * k / n) - r, sc["width"]),
            clamp(y0 + r * math.sin(2 * math.pi * k / n), sc["height"]),
        )
        for k in range(1, n + 1)
    ]


async def paced(ws: ClientConnection, points: list[tuple[float, float]]) -> dict[str, float]:
    frames = []
    t0 = time.perf_counter()
    for x, y in points:
        await ws.send(json.dumps({"type": "track_drag", "target": 0, "x": x, "y": y}))
        frames.append(await until(ws, "track_frame", source="drag"))
    dt = time.perf_counter() - t0
    return {
        "rate": len(points) / dt,
        "ms": 1000 * dt / len(points),
        "step_ms": sum(f["milliseconds"] for f in frames) / len(frames),
        "error": sum(f["max_distance"] for f in frames) / len(frames),
        "feasible": sum(f["feasible"] for f in frames) / len(frames),
    }


async def flood(ws: ClientConnection, points: list[tuple[float, float]], hz: float = 240.0) -> dict[str, float]:
    answered: list[dict[str, Any]] = []
    done = asyncio.Event()

    async def receive() -> None:
        while True:
            msg = json.loads(await ws.recv())
            if msg["type"] == "track_frame" and msg["source"] == "drag":
                answered.append(msg)
                if done.is_set() and msg["targets"][0] == list(points[-1]):
                    return

    rx = asyncio.create_task(receive())
    t0 = time.perf_counter()
    for k, (x, y) in enumerate(points):
        await ws.send(json.dumps({"type": "track_drag", "target": 0, "x": x, "y": y}))
        await asyncio.sleep(max(0.0, t0 + (k + 1) / hz - time.perf_counter()))
    sent = time.perf_counter() - t0
    done.set()
    if not (answered and answered[-1]["targets"][0] == list(points[-1])):
        await asyncio.wait_for(rx, timeout=60)
    rx.cancel()
    try:
        await rx
    except asyncio.CancelledError:
        pass
    dt = time.perf_counter() - t0
    return {"sent": len(points) / sent, "rate": len(answered) / dt, "answered": len(answered), "lag_ms": 1000 * (dt - sent)}


async def bench(url: str, scenarios: list[str], budgets: list[int], updates: int) -> None:
    host = url.rstrip("/").split("//", 1)[1]
    async with connect(f"ws://{host}/ws", origin=url.rstrip("/"), max_size=None) as ws:  # type: ignore[arg-type]
        await until(ws, "hello")
        print(
            "| Scenario (edges, depth) | Strategy | Budget (evaluations) | Paced updates / s | ms / update "
            "| Tracker ms / frame | Mean error | Feasible | Flood: sent / s | answered / s "
            "| last answer after the last send (ms) |"
        )
        print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for name in scenarios:
            for strategy in STRATEGIES:
                for budget in budgets:
                    load = {"type": "track_load", "motion": None, "scenario": {"source": "bundled", "name": name}}
                    await ws.send(json.dumps({**load, "planner": strategy, "budget_evals": budget, "seed": 1}))
                    loaded = await until(ws, "track_loaded")
                    await until(ws, "track_frame", source="load")
                    pts = path(loaded, updates)
                    p = await paced(ws, pts)
                    await ws.send(json.dumps({**load, "planner": strategy, "budget_evals": budget, "seed": 1}))
                    await until(ws, "track_frame", source="load")
                    f = await flood(ws, pts)
                    sc = loaded["scenario"]
                    print(
                        f"| {name} ({sc['dof']}, {sc['depth']}) | {strategy} | {budget} | {p['rate']:.0f} | {p['ms']:.1f} "
                        f"| {p['step_ms']:.2f} | {p['error']:.2g} | {100 * p['feasible']:.0f}% | {f['sent']:.0f} "
                        f"| {f['rate']:.0f} | {f['lag_ms']:.0f} |",
                        flush=True,
                    )


def browser(url: str, scenarios: list[str], seconds: float = 3.0) -> None:
    """Drag target 0 in Chromium for a few seconds with pointer events dispatched in the page; the drag
    frames the page received per second of dragging (it keeps one message in flight, as always)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path="/usr/bin/chromium", args=["--headless", "--no-sandbox", "--disable-gpu"])
        page = b.new_page(viewport={"width": 1440, "height": 1000})
        page.goto(url)
        page.wait_for_selector("#conn-state[data-state=open]")
        page.click("#mode-track")
        page.wait_for_function("() => window.treeikTrack.st.loaded !== null")
        print("\n| Scenario (edges, depth) | Strategy | Budget | Pointer moves / s | Drag frames drawn / s |")
        print("|---|---|---:|---:|---:|")
        for name in scenarios:
            page.select_option("#track-motion", "")
            page.select_option("#track-scenario", name)
            page.click("#track-load")
            page.wait_for_function(
                "(n) => { const l = window.treeikTrack.st.loaded; return l && !l.motion && l.scenario.label === n; }", arg=name
            )
            x0, y0, s = page.evaluate(
                """() => { const b = window.treeikTrack.board, v = b.view, r = b.canvas.getBoundingClientRect();
                    const t = b.scenario.targets[0]; return [r.left + v.x(t[0]), r.top + v.y(t[1]), v.s]; }"""
            )
            radius = (
                0.03
                * s
                * max(
                    page.evaluate(
                        "() => [window.treeikTrack.st.loaded.scenario.width, window.treeikTrack.st.loaded.scenario.height]"
                    )
                )
            )
            # pointer events dispatched in the page every 4 ms (250 a second, faster than any mouse) for a few
            # seconds: the page sends one track_drag at a time and counts the drag frames that come back
            moves, rate = page.evaluate(
                """([x0, y0, radius, ms]) => new Promise((done) => {
                    const c = document.getElementById("track-board"), t0 = performance.now();
                    const ev = (type, x, y) => c.dispatchEvent(new PointerEvent(type,
                        {clientX: x, clientY: y, pointerId: 1, bubbles: true, buttons: type === "pointerup" ? 0 : 1}));
                    ev("pointerdown", x0, y0);
                    let n = 0;
                    const id = setInterval(() => {
                        const el = performance.now() - t0, a = 2 * Math.PI * el / ms;
                        const x = x0 + radius * (Math.cos(a) - 1), y = y0 + radius * Math.sin(a);
                        if (el >= ms) {
                            clearInterval(id);
                            const frames = window.treeikTrack.st.rate.n;
                            ev("pointerup", x, y);
                            done([n * 1000 / el, frames * 1000 / el]);
                            return;
                        }
                        ev("pointermove", x, y);
                        n++;
                    }, 4);
                })""",
                [x0, y0, radius, seconds * 1000],
            )
            loaded = page.evaluate("() => window.treeikTrack.st.loaded")
            sc = loaded["scenario"]
            print(
                f"| {name} ({sc['dof']}, {sc['depth']}) | {loaded['planner']} | {loaded['budget_evals']} | "
                f"{moves:.0f} | {rate:.0f} |",
                flush=True,
            )
        b.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default="report-example,chain-and-unbalanced,deep-tree")
    ap.add_argument("--budgets", default="30,100", help="evaluations per frame, comma-separated")
    ap.add_argument("--updates", type=int, default=300, help="drag positions per measurement")
    ap.add_argument("--browser", action="store_true", help="also drag in Chromium (Playwright) with the page's defaults")
    args = ap.parse_args()
    proc = subprocess.Popen(
        [sys.executable, "-m", "treeik.cli", "gui", "--no-browser", "--port", "0"], stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stderr is not None
        m = re.search(r"http://127\.0\.0\.1:\d+/", proc.stderr.readline())
        assert m, "the server did not start"
        asyncio.run(bench(m.group(0), args.scenarios.split(","), [int(b) for b in args.budgets.split(",")], args.updates))
        if args.browser:
            browser(m.group(0), args.scenarios.split(","))
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""How fast a run stops when asked (docs/performance.md, "Interrupting"; issue 11's goal: within 100 ms
at any size, the best pose so far kept and written).

    python benchmarks/interrupt_bench.py            # the full 65,534-edge tree (exact and --unreachable) and a 1,000-edge chain
    python benchmarks/interrupt_bench.py --quick    # a depth-10 tree and a 200-edge chain, seconds
    python benchmarks/interrupt_bench.py --gui-only # only the workbench's Stop and closed tab

For every scenario and preset (population default) it measures
  (a) what ``treeik solve FILE --time-limit 1`` runs (``driver.build`` and ``driver.run``, the limit
      counted from before the engine's construction), in this process: the time from the limit to the
      run's end ("solved": the run met its target distance before);
  (b) SIGINT sent 1.5 s after ``treeik solve FILE --max-generations 1000000 [-o out.json]`` started
      (on the 65,534-edge tree, while the report preset draws its initial population): the time from
      the signal to the exit, with -o (the solution is written: 20 MB at 65,534 edges) and without,
      the exit status and whether out.json was written;
  (c) in Python, ``Engine.step(1000000)`` in a thread and ``CancelToken.cancel()`` from the main
      thread at 0.3, 1 and 2 s: the longest time from cancel() to step() returning;
  (d) ``Engine(..., cancel=token)`` in a thread and ``token.cancel()`` 0.3 s later: the time to the
      engine's return ("built before" when the construction took less);
  (e) on the full trees, the checkpoint of one generation (population default: 608 MB for the report
      preset, 76 MB for fast): how long ``Engine.load`` takes, then SIGINT 1 s and 1 s + half that time
      after ``treeik run --resume CHECKPOINT`` started (Python's start-up included): the time to the
      exit, the exit status and whether the checkpoint was left as it was (not when the load was over
      before the signal: the run then writes its checkpoint, as any interrupted run does);
  (f) in this process, the solution of the best pose as ``solve -o`` makes it (``Solution.text``) and
      as it was made before (the document's dicts, then ``solution_text``), with the write.
Then the workbench (an in-process server; the client runs in this process too): a tab loads a full tree,
evolves, and after 1 s sends ``stop`` (time until no generation runs, and time until the interrupted
frame has arrived: it carries the best pose's segments, 2 MB at 65,534 edges) or closes (time until no
generation runs); and a tab closed 0.3 s into its load (time until the construction's thread is free).
The workbench takes trees of at most 4,096 edges; the 65,534-edge rows lift its size limits in this
process (``protocol.MAX_*``) and load the file as the command line's scenario.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

CLI = [sys.executable, "-m", "treeik.cli"]


def _treeik(*args: str) -> None:
    subprocess.run([*CLI, *args], check=True, stdout=subprocess.DEVNULL)


def time_limit_overshoot(path: str, preset: str) -> float | None:
    """What ``treeik solve FILE --time-limit 1`` does, in this process: the engine built under the
    driver's watchdog and run, the limit counted from before the construction; the time from the
    limit to the run's end (None: solved before the limit)."""
    from treeik import Engine, Scenario, driver

    sc = Scenario.load(path)
    t0 = time.perf_counter()
    engine = driver.build(lambda cancel: Engine(sc, preset=preset, seed=1, cancel=cancel), time_limit=1.0, started=t0)
    outcome = driver.run(engine, driver.Stop(time_limit=1.0, target_distance=1e-6), started=t0)
    took = time.perf_counter() - t0
    return None if outcome.reason == "target-distance" else took - 1.0


def sigint(path: str, preset: str, tmp: str, write: bool, after: float = 1.5) -> tuple[float, int, bool]:
    """As :func:`_sigint`, again 1 s later (up to twice) when the signal came while Python was still
    starting (exit status -2: before treeik ran at all; a busy machine can take that long)."""
    for _ in range(3):
        took, rc, written = _sigint(path, preset, tmp, write, after)
        if rc != -signal.SIGINT:
            break
        after += 1.0
    return took, rc, written


def _sigint(path: str, preset: str, tmp: str, write: bool, after: float) -> tuple[float, int, bool]:
    out = os.path.join(tmp, "out.json")
    if os.path.exists(out):
        os.remove(out)
    p = subprocess.Popen(
        [*CLI, "solve", path, "--preset", preset, "--max-generations", "1000000", *(["-o", out] if write else [])],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # a background job may inherit SIG_IGN
    )
    time.sleep(after)
    t = time.perf_counter()
    p.send_signal(signal.SIGINT)
    rc = p.wait()  # 0: the run had already ended (solved) before the signal
    return time.perf_counter() - t, rc, os.path.exists(out)


def resume_sigint(path: str, preset: str, tmp: str) -> tuple[list[tuple[float, float, int, bool]], float]:
    """(e): ``[(s after the start, ms from SIGINT to exit, exit status, checkpoint unchanged)]`` for SIGINT 1 s
    and 1 s + half the load's time into ``run --resume``, and the seconds a load takes uninterrupted
    (``Engine.load``, in this process, measured first)."""
    import hashlib

    from treeik import Engine

    ck = os.path.join(tmp, "resume.json")
    _treeik("run", path, "--preset", preset, "--seed", "1", "--generations", "1", "--checkpoint", ck)
    with open(ck, "rb") as fh:
        digest = hashlib.sha256(fh.read()).hexdigest()
    t = time.perf_counter()
    Engine.load(ck)
    load = time.perf_counter() - t
    out = []
    for after in (1.0, 1.0 + load / 2):
        p = subprocess.Popen(
            [*CLI, "run", "--resume", ck, "--generations", "1000000"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )
        time.sleep(after)
        t = time.perf_counter()
        p.send_signal(signal.SIGINT)
        rc = p.wait()
        took = time.perf_counter() - t
        with open(ck, "rb") as fh:
            out.append((after, took, rc, hashlib.sha256(fh.read()).hexdigest() == digest))
    os.remove(ck)
    return out, load


def solution_write(path: str, tmp: str) -> tuple[float, float, bool]:
    """(f): seconds to make and write the solution's text now and the way it was made before, and
    whether the two texts are the same bytes (the fast preset's initial best pose)."""
    from treeik import Engine, Scenario
    from treeik._atomic import write_atomic
    from treeik.engine import solution_parts
    from treeik.solution import solution_text

    e = Engine(Scenario.load(path), preset="fast", seed=1)
    out = os.path.join(tmp, "solution.json")
    t = time.perf_counter()
    new = solution_parts(e).text()
    write_atomic(out, new)
    t1 = time.perf_counter()
    old = solution_text(e.solution())
    write_atomic(out, old)
    t2 = time.perf_counter()
    return t1 - t, t2 - t1, new == old


def cancel_latency(path: str, preset: str, at: tuple[float, ...] = (0.3, 1.0, 2.0)) -> float:
    from treeik import Engine, Scenario
    from treeik._core import CancelToken

    engine = Engine(Scenario.load(path), preset=preset, seed=1)
    worst = 0.0
    for delay in at:
        token = CancelToken()
        engine.set_cancel(token)
        th = threading.Thread(target=engine.step, args=(1_000_000,))
        th.start()
        time.sleep(delay)
        t = time.perf_counter()
        token.cancel()
        th.join()
        worst = max(worst, time.perf_counter() - t)
    return worst


def construction_latency(path: str, preset: str, after: float = 0.3) -> float | None:
    from treeik import Engine, Scenario
    from treeik._core import CancelToken

    sc = Scenario.load(path)
    token = CancelToken()
    done: list[float] = []
    th = threading.Thread(target=lambda: (Engine(sc, preset=preset, seed=1, cancel=token), done.append(time.perf_counter())))
    th.start()
    time.sleep(after)
    if done:
        th.join()
        return None
    t = time.perf_counter()
    token.cancel()
    th.join()
    return done[0] - t


# ---------------------------------------------------------------- the workbench
class _Server:
    """The workbench on a free loopback port, served by uvicorn in a thread of this process."""

    def __init__(self, cli_file: str | None) -> None:
        import uvicorn
        from treeik.gui.server import create_app

        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.port = self.sock.getsockname()[1]
        self.app = create_app(cli_file, host="127.0.0.1", port=self.port)
        config = uvicorn.Config(self.app, log_level="warning", lifespan="off", ws="websockets-sansio")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True)

    def __enter__(self) -> _Server:
        self.thread.start()
        while not self.server.started:
            time.sleep(0.02)
        return self

    def __exit__(self, *exc: object) -> None:
        self.app.state.bench.shutdown()
        self.server.should_exit = True
        self.thread.join(timeout=60)
        self.sock.close()


async def _until(ws: Any, test: Any) -> dict[str, Any]:
    while True:
        msg = json.loads(await ws.recv())
        if msg["type"] == "error":
            raise RuntimeError(msg["message"])
        if test(msg):
            return msg


async def _tab(srv: _Server, scenario: dict[str, Any], params: dict[str, Any], what: str) -> float:
    import websockets

    bench = srv.app.state.bench
    origin = f"http://127.0.0.1:{srv.port}"
    ws = await websockets.connect(f"ws://127.0.0.1:{srv.port}/ws", origin=origin, max_size=2**28)
    await _until(ws, lambda m: m["type"] == "hello")
    load = {"type": "load", "scenario": scenario, "params": params, "visible": 1, "seed": 1}
    await ws.send(json.dumps(load))
    if what == "close-load":
        await asyncio.sleep(0.3)
        t = time.perf_counter()
        closing = asyncio.create_task(ws.close())  # the close frame goes out at once; the handshake may wait
        while bench.executor.running:
            await asyncio.sleep(0.002)
        took = time.perf_counter() - t
        await closing
        return took
    await _until(ws, lambda m: m["type"] == "frame")
    await ws.send(json.dumps({"type": "evolve", "generations": 1000, "continue_after_exact": True}))
    await asyncio.sleep(1.0)
    t = time.perf_counter()
    if what in ("stop", "stop-work"):
        await ws.send(json.dumps({"type": "stop"}))
        if what == "stop-work":  # until the generation (and its snapshot) is over
            while bench.steps.running:
                await asyncio.sleep(0.002)
        else:  # until the interrupted frame has arrived here
            await _until(ws, lambda m: m["type"] == "frame" and m["interrupted"] or m["type"] == "state" and m.get("reason"))
        took = time.perf_counter() - t
        await ws.close()
    else:
        closing = asyncio.create_task(ws.close())
        while bench.steps.running:
            await asyncio.sleep(0.002)
        took = time.perf_counter() - t
        await closing
    while bench.runs or bench.steps.running or bench.executor.running:
        await asyncio.sleep(0.02)
    return took


def workbench(path: str, edges: int, preset: str) -> tuple[float, float, float, float]:
    from treeik.gui import protocol as P

    if edges > P.MAX_EDGES:  # beyond the workbench's limits: lifted in this process only
        P.MAX_EDGES, P.MAX_ANGLES, P.MAX_FRAME_SEGMENTS = edges, 10**9, 10**9
    params: dict[str, Any] = {"preset": preset}
    if preset == "report" and edges <= 4096:
        params["population"] = 900  # issue 12's heavy tab (3.7 million genes, inside the limits)
    with _Server(path) as srv:
        sc = {"source": "cli"}
        return (
            asyncio.run(_tab(srv, sc, params, "stop-work")),
            asyncio.run(_tab(srv, sc, params, "stop")),
            asyncio.run(_tab(srv, sc, params, "close")),
            asyncio.run(_tab(srv, sc, params, "close-load")),
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small scenarios only")
    ap.add_argument("--gui-only", action="store_true", help="only the workbench's Stop and closed tab")
    ap.add_argument("--presets", default="fast,report", help="comma-separated presets (default fast,report)")
    args = ap.parse_args(argv)
    presets = args.presets.split(",")
    ms = lambda v: f"{v * 1e3:.0f}"  # noqa: E731
    with tempfile.TemporaryDirectory() as tmp:
        depth, chain = (10, 200) if args.quick else (15, 1000)
        files = {
            f"depth {depth}": ["--depth", str(depth)],
            f"depth {depth} unreachable": ["--depth", str(depth), "--unreachable", "0.2"],
            f"chain {chain}": ["--chain", str(chain)],
        }
        paths = {}
        for name, shape in files.items():
            paths[name] = os.path.join(tmp, name.replace(" ", "_") + ".txt")
            _treeik("generate", *shape, "--seed", "1", "-o", paths[name])
        if not args.gui_only:
            head = ("(a) limit", "(b) -o", "rc", "written", "(b) no -o", "(c) cancel", "(d) build")
            print(f"{'scenario':<22} {'preset':<7} " + " ".join(f"{h:>11}" for h in head))
            for name, path in paths.items():
                for preset in presets:
                    a = time_limit_overshoot(path, preset)
                    b, rc, written = sigint(path, preset, tmp, write=True)
                    b2, _, _ = sigint(path, preset, tmp, write=False)
                    c = cancel_latency(path, preset)
                    d = construction_latency(path, preset)
                    row = [
                        "solved" if a is None else ms(a),  # solved before the limit: nothing to stop
                        ms(b),
                        str(rc),
                        "yes" if written else "no",
                        ms(b2),
                        ms(c),
                        "built before" if d is None else ms(d),
                    ]
                    print(f"{name:<22} {preset:<7} " + " ".join(f"{v:>11}" for v in row), flush=True)
        if not args.gui_only:
            cut = f"{'at s':>5} {'SIGINT ms':>10} {'rc':>4} {'unchanged':>9}"
            print(f"\n{'resume (e)':<22} {'preset':<7} {'load s':>7} {cut} {cut}")
            for name in (f"depth {depth}", f"depth {depth} unreachable"):
                for preset in presets:
                    cuts, load = resume_sigint(paths[name], preset, tmp)
                    cells = " ".join(
                        f"{at:>5.1f} {ms(took):>10} {rc:>4} {'yes' if kept else 'no':>9}" for at, took, rc, kept in cuts
                    )
                    print(f"{name:<22} {preset:<7} {load:>7.2f} {cells}", flush=True)
            print(f"\n{'solution (f)':<22} {'now s':>8} {'before s':>8} {'same bytes':>10}")
            for name in (f"depth {depth}", f"depth {depth} unreachable"):
                now, before, same = solution_write(paths[name], tmp)
                print(f"{name:<22} {now:>8.3f} {before:>8.3f} {'yes' if same else 'NO':>10}", flush=True)
        gdepth = 8 if args.quick else 11
        gui = {f"depth {gdepth}": os.path.join(tmp, "gui.txt")}
        _treeik("generate", "--depth", str(gdepth), "--seed", "1", "-o", gui[f"depth {gdepth}"])
        if not args.quick:
            gui["depth 15"] = paths["depth 15"]
        print(f"\n{'workbench tab':<22} {'preset':<7} {'stop: work':>11} {'stop: frame':>11} {'close ms':>11} {'close load':>11}")
        for name, path in gui.items():
            edges = 2 ** (int(name.split()[1]) + 1) - 2
            for preset in presets:
                work, stop, close, close_load = workbench(path, edges, preset)
                print(f"{name:<22} {preset:<7} {ms(work):>11} {ms(stop):>11} {ms(close):>11} {ms(close_load):>11}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""How fast a run stops when asked (docs/performance.md, "Interrupting"; issue 11's goal: within 100 ms
at any size, the best pose so far kept and written).

    python benchmarks/interrupt_bench.py            # the full 65,534-edge tree (exact and --unreachable) and a 1,000-edge chain
    python benchmarks/interrupt_bench.py --quick    # a depth-10 tree and a 200-edge chain, seconds

For every scenario and preset (population default) it measures
  (a) ``treeik solve FILE --time-limit 1``: the wall time beyond 1 s, less the wall time of the same
      command with ``--max-generations 0`` (start-up, loading, construction, writing);
  (b) SIGINT sent 1.5 s after ``treeik solve FILE --max-generations 1000000 -o out.json`` started:
      the time from the signal to the exit, the exit status and whether out.json was written;
  (c) in Python, ``Engine.step(1000000)`` in a thread and ``CancelToken.cancel()`` from the main
      thread at 0.3, 1 and 2 s: the longest time from cancel() to step() returning.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

CLI = [sys.executable, "-m", "treeik.cli"]


def _treeik(*args: str) -> None:
    subprocess.run([*CLI, *args], check=True, stdout=subprocess.DEVNULL)


def _wall(args: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run([*CLI, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def time_limit_overshoot(path: str, preset: str) -> float:
    base = _wall(["solve", path, "--preset", preset, "--max-generations", "0"])
    return _wall(["solve", path, "--preset", preset, "--time-limit", "1"]) - 1.0 - base


def sigint(path: str, preset: str, tmp: str, after: float = 1.5) -> tuple[float, int, bool]:
    out = os.path.join(tmp, "out.json")
    if os.path.exists(out):
        os.remove(out)
    p = subprocess.Popen(
        [*CLI, "solve", path, "--preset", preset, "--max-generations", "1000000", "-o", out],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # a background job may inherit SIG_IGN
    )
    time.sleep(after)
    t = time.perf_counter()
    p.send_signal(signal.SIGINT)
    rc = p.wait()  # 0: the run had already ended (solved) before the signal
    return time.perf_counter() - t, rc, os.path.exists(out)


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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small scenarios only")
    ap.add_argument("--presets", default="fast,report", help="comma-separated presets (default fast,report)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        depth, chain = (10, 200) if args.quick else (15, 1000)
        files = {
            f"depth {depth}": ["--depth", str(depth)],
            f"depth {depth} unreachable": ["--depth", str(depth), "--unreachable", "0.2"],
            f"chain {chain}": ["--chain", str(chain)],
        }
        head = ("(a) overshoot ms", "(b) SIGINT ms", "rc", "written", "(c) cancel ms")
        print(f"{'scenario':<22} {'preset':<7} {head[0]:>17} {head[1]:>14} {head[2]:>4} {head[3]:>8} {head[4]:>14}")
        for name, shape in files.items():
            path = os.path.join(tmp, name.replace(" ", "_") + ".txt")
            _treeik("generate", *shape, "--seed", "1", "-o", path)
            for preset in args.presets.split(","):
                a = time_limit_overshoot(path, preset)
                b, rc, written = sigint(path, preset, tmp)
                c = cancel_latency(path, preset)
                ra = f"{a * 1e3:.0f}" if a > -0.05 else "ended before"  # solved (or stalled) before the limit
                print(
                    f"{name:<22} {preset:<7} {ra:>17} {b * 1e3:>14.0f} {rc:>4} {'yes' if written else 'no':>8} {c * 1e3:>14.0f}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())

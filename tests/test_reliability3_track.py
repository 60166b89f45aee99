"""Issue 25, round three, tracking: Ctrl+C stops ``treeik track`` mid-frame (a 4,094-edge tree under
a budget of 10^9 evaluations) and an interrupted ``track -o`` keeps its frames, written atomically;
``track`` on a motion of duration 1e9 runs in constant memory (frames streamed, the summary from
running figures); a tracker too large for memory is refused up front by the run's estimate; in the
workbench a closed tab ends its Track frame, and a Track export is sent in parts.

The liveness tests give generous bounds (10 s after the signal) and check that the same run without
the signal is still running then: they bound a hang, they do not time anything."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from test_gui_track import ORIGIN, WS, Socket
from treeik import tracking
from treeik.generate import breadth_first_tree as tree
from treeik.gui import protocol as P
from treeik.gui.server import create_app

pytestmark = pytest.mark.timeout(180)

#: A motion of duration 1e9 s (3e10 frames at 30 fps): target 4 of the report example circling.
LONG = "# a very long motion\nduration 1000000000\nloop\ntarget 4 circle 6 5 1 4 90\n"
#: A motion for the big trees: their first target circles (never reached: the trees are too short).
BIG_MOTION = "duration 1000\ntarget 1 circle 500 600 5 4\n"


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(args: list[str], cwd: Path, **kw: Any) -> subprocess.Popen[bytes]:
    """``treeik ARGS`` in a session of its own with SIGINT at its default (whatever pytest inherited)."""
    return subprocess.Popen(
        [sys.executable, "-m", "treeik.cli", *args],
        cwd=cwd,
        start_new_session=True,
        preexec_fn=_default_sigint,
        stdin=subprocess.DEVNULL,
        **kw,
    )


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


@pytest.fixture(scope="module")
def big(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("big")
    (d / "big.txt").write_text(tree(4094))  # depth 11; its targets are out of reach: no frame is exact
    (d / "move.txt").write_text(BIG_MOTION)
    (d / "long.txt").write_text(LONG)
    return d


# ---------------------------------------------------------------- 6. Ctrl+C
def test_ctrl_c_stops_track_mid_frame_on_a_4094_edge_tree(big: Path) -> None:
    args = ["track", "big.txt", "move.txt", "--budget-evals", "1000000000", "--seed", "1", "-o", "f.jsonl"]
    signalled = _start(args, big, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL)
    control = _start(args[:-1] + ["g.jsonl"], big, stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
    try:
        time.sleep(4.0)  # well into the first frame (10^9 evaluations: hours)
        assert signalled.poll() is None and control.poll() is None
        signalled.send_signal(signal.SIGINT)
        err = signalled.communicate(timeout=10)[1].decode()
        code = signalled.returncode
        assert control.poll() is None, "the same run without Ctrl+C is still tracking its frame"
    finally:
        for p in (signalled, control):
            if p.poll() is None:
                p.kill()
            p.communicate()
    assert code == 130, err
    assert "interrupted after 0 of 30000 frames" in err and "Traceback" not in err
    assert not (big / "f.jsonl").exists(), "no frame was tracked: nothing is written"
    assert not list(big.glob(".f.jsonl.*")), "no temporary file is left behind"


def test_an_interrupted_track_keeps_its_frames_written_atomically(big: Path) -> None:
    out = big / "kept.jsonl"
    p = _start(["track", "report-example", "long.txt", "--any-scenario", "--seed", "1", "-o", str(out)], big,
               stderr=subprocess.PIPE, stdout=subprocess.DEVNULL)  # fmt: skip
    try:
        time.sleep(3.0)
        assert p.poll() is None and not out.exists(), "the file appears whole, at the end"
        p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=10)[1].decode()
        code = p.returncode
    finally:
        if p.poll() is None:
            p.kill()
        p.communicate()
    assert code == 130, err
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert rows and [r["frame"] for r in rows] == list(range(len(rows)))
    assert f"interrupted after {len(rows)} of 30000000000 frames; the {len(rows)} frames tracked are in {out}" in err
    assert f"{len(rows)} frames at 30 fps" in err, "the summary covers the frames kept"
    assert not list(big.glob(".kept.jsonl.*"))


# ---------------------------------------------------------------- 7. constant memory
def test_track_on_a_motion_of_duration_1e9_stays_under_200_mb(big: Path) -> None:
    # frames to a pipe read to the end (standard output, not a terminal): the summary's rows used to be kept
    p = _start(["track", "report-example", "long.txt", "--any-scenario", "--seed", "1"], big,
               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)  # fmt: skip
    lines = [0]

    def drain() -> None:
        assert p.stdout is not None
        for _ in p.stdout:
            lines[0] += 1

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    peak = 0.0
    try:
        end = time.monotonic() + 12
        while time.monotonic() < end:
            time.sleep(0.25)
            assert p.poll() is None, "still tracking"
            peak = max(peak, _rss_mb(p.pid))
    finally:
        p.kill()
        p.wait()
        reader.join(timeout=10)
        if p.stdout is not None:
            p.stdout.close()
    assert lines[0] > 10_000, "it was tracking all along"
    assert peak < 200, f"peak RSS {peak:.0f} MB"


def test_the_summary_is_exact_up_to_its_sample_and_bounded_beyond(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(1)
    rows = [
        {"max_distance": float(e), "milliseconds": float(m), "step": float(s), "swept": bool(s < 25),
         "feasible": bool(e < 1), "evaluations": int(k), "transition": False}
        for e, m, s, k in zip(rng.exponential(1, 3000), rng.exponential(2, 3000), rng.uniform(0, 30, 3000),
                              rng.integers(1, 100, 3000), strict=True)
    ]  # fmt: skip
    s = tracking.summarise(None, rows)  # type: ignore[arg-type]
    err = np.array([r["max_distance"] for r in rows])
    steps = np.array([r["step"] for r in rows[1:]])
    ms = np.array([r["milliseconds"] for r in rows])
    assert s["offline_error"] == err.mean() and s["p95_error"] == np.percentile(err, 95)
    assert s["p95_step"] == np.percentile(steps, 95) and s["median_ms"] == np.median(ms)
    assert s["jumps"] == np.sum(steps > 20) and s["swept_crossings"] == np.sum(steps >= 25)
    monkeypatch.setattr(tracking.Summary, "SAMPLE", 500)
    acc = tracking.Summary()
    for r in rows:
        acc.add(r)
    assert acc.estimated and len(acc.err.values) == len(acc.ms.values) == len(acc.step.values) == 500
    f = acc.figures()
    assert f["frames"] == 3000 and f["max_error"] == err.max() and f["largest_step"] == steps.max()
    assert f["offline_error"] == pytest.approx(err.mean()) and abs(f["median_ms"] - np.median(ms)) < 0.3
    again = tracking.Summary()
    for r in rows:
        again.add(r)
    assert again.figures() == f, "the sample is drawn from a fixed seed: the same run prints the same"


# ---------------------------------------------------------------- 8. the memory estimate
def test_a_tracker_too_large_for_memory_is_refused_up_front(tmp_path: Path, cli: Any) -> None:
    (tmp_path / "huge.txt").write_text(tree(16382))
    (tmp_path / "move.txt").write_text(BIG_MOTION)
    r = cli("track", "huge.txt", "move.txt", "--population", "10000", "--frames", "1", "-o", "f.jsonl")
    assert r.returncode == 2, r.stderr
    assert "population: a population of 10000 on a tree of 16382 edges" in r.stderr
    assert "would need about" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "f.jsonl").exists()


# ---------------------------------------------------------------- the workbench
@pytest.fixture
def sock() -> Iterator[Socket]:
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url="http://127.0.0.1:8000") as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            s = Socket(ws)
            assert s.recv()["type"] == "hello"
            yield s


def test_a_closed_tab_ends_its_track_frame(monkeypatch: pytest.MonkeyPatch) -> None:
    """A frame that lasts until its cancel token fires (as a long frame of the core does): the load
    frame of a tab that closes must end, so the worker thread is free again."""
    real = tracking.track
    started, ended = threading.Event(), threading.Event()
    seen: list[Any] = []

    def slow_track(tracker: Any, frames: int, observers: Any = (), *, time_limit: Any = None, cancel: Any = None) -> Any:
        started.set()
        seen.append(cancel)
        deadline = time.monotonic() + 60
        while not (cancel is not None and cancel.cancelled) and time.monotonic() < deadline:
            time.sleep(0.005)
        ended.set()
        return real(tracker, frames, observers, time_limit=time_limit, cancel=cancel)

    monkeypatch.setattr(tracking, "track", slow_track)
    with TestClient(create_app(host="127.0.0.1", port=8000), base_url="http://127.0.0.1:8000") as c:
        with c.websocket_connect(WS, headers=ORIGIN) as ws:
            s = Socket(ws)
            s.recv()
            s.send("track_load", motion="circle", seed=1)
            s.until("track_loaded")
            assert started.wait(30), "the load frame started"
            assert not ended.is_set()
        # the tab is closed in the middle of its frame
        assert ended.wait(20), "the frame must end when its tab closes"
    assert seen and seen[0] is not None, "the frame was given a cancel token"


def test_a_track_export_is_sent_in_parts(sock: Socket, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(P, "MAX_EXPORT_CHARS", 2000)
    sock.send("track_load", motion="circle", seed=1, budget_evals=40)
    sock.until("track_loaded")
    sock.until("track_frame", source="load")
    sock.send("track_play", frames=12)
    while (m := sock.recv())["type"] != "track_state" or m.get("reason") != "finished":
        assert m["type"] != "error", m
    sock.send("track_export", what="frames-jsonl")
    first = sock.until("export", what="frames-jsonl")
    parts = [first] + [sock.until("export", what="frames-jsonl") for _ in range(first["parts"] - 1)]
    assert first["parts"] > 1 and [p["part"] for p in parts] == list(range(first["parts"]))
    assert all(len(p["text"]) <= 2000 for p in parts)
    rows = [json.loads(line) for line in "".join(p["text"] for p in parts).splitlines()]
    assert [r["frame"] for r in rows] == list(range(13))


def test_every_track_message_type_has_its_model() -> None:
    from treeik.gui import track_protocol as TP

    assert tuple(TP.MESSAGES) == TP.TRACK_TYPES  # checked at import too (a RuntimeError, not an assert)
    assert all(TP.MESSAGES[t].model_fields["type"].annotation.__args__ == (t,) for t in TP.TRACK_TYPES)

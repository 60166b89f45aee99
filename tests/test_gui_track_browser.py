"""Track mode in a real browser: Playwright drives Debian's Chromium (/usr/bin/chromium) against a
``treeik gui`` server on a free loopback port. It drags a target on the board and checks that the
matching leaf follows to the drop point, and plays a bundled motion (frames advance, the charts get
points). In CI (CI=true) this test must run."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from test_gui_browser import browser, open_page, server  # noqa: F401  (the shared fixtures: a treeik gui process and Chromium)

pytestmark = [pytest.mark.browser, pytest.mark.timeout(180)]

#: report-example: leaf RR (target 3, at (7, 5)) reaches (6, 4) exactly (the report's pose with RR turned).
DROP = (6.0, 4.0)
#: How close (CSS pixels) the leaf's drawn end point must come to the drop point.
PIXELS = 3.0


def _css(page: Any, x: float, y: float) -> tuple[float, float]:
    """The page position (CSS pixels) of board point (x, y) on the Track board."""
    p = page.evaluate(
        """([x, y]) => {
            const b = window.treeikTrack.board, v = b.view, r = b.canvas.getBoundingClientRect();
            return [r.left + v.x(x), r.top + v.y(y)];
        }""",
        [x, y],
    )
    return float(p[0]), float(p[1])


def _leaf_end(page: Any, target: int) -> dict[str, Any]:
    """The newest frame's drawn end point of the leaf matched to ``target`` (page CSS pixels) and its frame."""
    return page.evaluate(
        """(target) => {
            const t = window.treeikTrack, st = t.st, sc = st.loaded.scenario;
            const f = st.frames[st.frames.length - 1];
            const edge = sc.paths.indexOf(sc.leaves[target]);
            const s = t.board.individuals[0].segments[edge];
            const v = t.board.view, r = t.board.canvas.getBoundingClientRect();
            return {x: r.left + v.x(s[2]), y: r.top + v.y(s[3]), frame: f.frame, source: f.source,
                    target: f.targets[target], feasible: f.feasible, error: f.max_distance};
        }""",
        target,
    )


def _load(page: Any, motion: str, scenario: str) -> None:
    page.select_option("#track-motion", motion)
    page.select_option("#track-scenario", scenario)
    page.click("#track-load")
    want = motion or None
    page.wait_for_function(
        """(want) => { const l = window.treeikTrack.st.loaded;
            return l && (l.motion ? l.motion.name : null) === want && window.treeikTrack.st.frames.length > 0; }""",
        arg=want,
    )


def test_track_mode_in_chromium(server: str, browser: Any, tmp_path: Path) -> None:  # noqa: F811
    with open_page(browser, server) as page:
        page.wait_for_selector("#conn-state[data-state=open]")
        page.click("#mode-track")
        assert page.get_attribute("#mode-track", "aria-selected") == "true"
        assert page.is_visible("#track-board") and not page.is_visible("#board")
        # the bundled motions are listed, with the scenario each goes with
        page.wait_for_function("() => window.treeikTrack.st.loaded !== null")
        listed = page.text_content("#track-motion-list") or ""
        for name in ("circle", "figure-eight", "behind-obstacle"):
            assert name in listed
        assert "report-example" in listed and "chain-and-unbalanced" in listed

        # ---- direct manipulation: drag target 3 of the report example to a point it reaches exactly
        _load(page, "", "report-example")
        before = _leaf_end(page, 3)
        start = _css(page, 7.0, 5.0)
        assert math.dist((before["x"], before["y"]), start) < PIXELS  # the leaf starts on its target
        drop = _css(page, *DROP)
        page.mouse.move(*start)
        page.mouse.down()
        page.mouse.move(*drop, steps=25)
        page.mouse.up()
        page.wait_for_function(
            """() => { const st = window.treeikTrack.st, f = st.frames[st.frames.length - 1];
                return f.source === "drag" && !st.inFlight && st.pending === null; }"""
        )
        page.wait_for_timeout(200)  # let the page draw the last frame
        after = _leaf_end(page, 3)
        assert after["source"] == "drag" and after["frame"] > before["frame"] + 1  # several frames followed the mouse
        assert math.dist(after["target"], DROP) < 0.05  # the dropped target is where the mouse let go
        assert after["feasible"]
        assert math.dist((after["x"], after["y"]), drop) < PIXELS, (after, drop)
        assert math.dist((after["x"], after["y"]), (before["x"], before["y"])) > 30  # it really moved
        rate = page.text_content("#track-rate")
        print(f"drag updates per second in Chromium (report-example): {rate}")

        # ---- Track mode plays a bundled motion: frames advance, the charts get points
        _load(page, "circle", "report-example")
        page.fill("#track-frames", "40")
        page.click("#track-play")
        page.wait_for_function("() => window.treeikTrack.st.frames.length >= 20")
        page.wait_for_function("() => document.getElementById('track-chart-error').data[0].x.length >= 10")
        points = page.evaluate("() => document.getElementById('track-chart-feasible').data[1].x.length")
        assert points >= 10
        page.wait_for_function("() => window.treeikTrack.st.state === 'idle' && window.treeikTrack.st.frames.length === 41")
        frames = page.evaluate("() => window.treeikTrack.st.frames.map((f) => [f.frame, f.targets[3]])")
        assert [f[0] for f in frames] == list(range(41))
        assert frames[0][1] != frames[20][1]  # the circling target moved
        assert page.text_content("#track-stat-frame") == "40"

        # the time slider shows an earlier frame
        page.eval_on_selector("#track-time", "(el) => { el.value = '10'; el.dispatchEvent(new Event('input')); }")
        page.wait_for_function("() => document.getElementById('track-stat-frame').textContent === '10'")
        assert "frame 10" in (page.text_content("#track-time-label") or "")
        page.click("#track-live")
        page.wait_for_function("() => document.getElementById('track-stat-frame').textContent === '40'")

        # exports: the frames JSONL (one row per frame) and the animation
        with page.expect_download() as dl:
            page.click("[data-track-export=frames-jsonl]")
        path = tmp_path / dl.value.suggested_filename
        dl.value.save_as(path)
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        assert len(rows) == 41 and rows[-1]["frame"] == 40
        with page.expect_download() as dl:
            page.click("[data-track-export=animation-svg]")
        assert dl.value.suggested_filename.endswith("-animation.svg")

        # back to Run mode: its board shows again
        page.click("#mode-run")
        assert page.is_visible("#board") and not page.is_visible("#track-board")

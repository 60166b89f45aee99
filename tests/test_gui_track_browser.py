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


def _settled(page: Any) -> None:
    """Wait until the drag is solved and the limb has settled on the dragged point (and is drawn)."""
    page.wait_for_function(
        """() => { const st = window.treeikTrack.st, f = st.frames[st.frames.length - 1];
            return (f.source === "drag" || f.source === "settle") && !st.inFlight && st.pending === null && !st.settling; }"""
    )
    page.wait_for_timeout(200)  # let the page draw the last frame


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
        # it opens on circle (report-example); the bundled motions are listed, with the scenario each goes with
        page.wait_for_function("() => window.treeikTrack.st.loaded !== null")
        opened = page.evaluate("() => window.treeikTrack.st.loaded")
        assert opened["motion"]["name"] == "circle" and opened["scenario"]["label"] == "report-example"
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
        _settled(page)
        after = _leaf_end(page, 3)
        assert after["source"] in ("drag", "settle") and after["frame"] > before["frame"] + 1  # several frames followed the mouse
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


def _path_pixels(page: Any) -> dict[str, int]:
    """Of the motion path's points on the Track board, how many are drawn in the path's colour (dashed:
    not every one), and how many points there are."""
    return page.evaluate(
        """() => {
            const b = window.treeikTrack.board, v = b.view, dpr = window.devicePixelRatio || 1;
            const d = b.ctx.getImageData(0, 0, b.canvas.width, b.canvas.height);
            let drawn = 0, all = 0;
            for (const points of b.motionPath.targets) {
                if (!points) continue;
                for (const [x, y] of points) {
                    all += 1;
                    const i = (Math.round(v.y(y) * dpr) * d.width + Math.round(v.x(x) * dpr)) * 4;
                    const [r, g, bl] = [d.data[i], d.data[i + 1], d.data[i + 2]];
                    if (r > 200 && g > 150 && g < 230 && bl < 200) drawn += 1;  // orange over white
                }
            }
            return {drawn, all};
        }"""
    )


def _steps(page: Any) -> list[dict[str, Any]]:
    return page.evaluate(
        "() => window.treeikTrack.st.frames.map((f) => ({frame: f.frame, step: f.step, swept: f.swept, source: f.source,"
        " pinned: f.pinned, target: f.targets[3]}))"
    )


def test_track_continuity_in_chromium(server: str, browser: Any) -> None:  # noqa: F811
    """The joint-speed field, the motion's path on the board, the step chart, and a drag (mouse and
    keyboard) that moves the limb in steps within the limit, never a jump."""
    with open_page(browser, server) as page:
        page.wait_for_selector("#conn-state[data-state=open]")
        page.click("#mode-track")
        page.wait_for_function("() => window.treeikTrack.st.loaded !== null && window.treeikTrack.st.frames.length > 0")
        assert (page.text_content("label:has(#track-planner) span") or "").strip() == "Planner"
        # the fields' bounds are the table's rows
        rows = page.evaluate("() => window.treeikTrack.st.limits.params")
        speed_row = next(r for r in rows if r["name"] == "max_joint_speed")
        assert page.get_attribute("#track-speed", "max") == str(int(speed_row["maximum"]))

        # ---- the motion's path: one loop of the circling target, drawn dashed in the targets' colour
        path = page.evaluate("() => window.treeikTrack.board.motionPath")
        assert path["targets"][3] and all(p is None for p in path["targets"][:3])
        px = _path_pixels(page)
        assert px["all"] > 100 and px["drawn"] > px["all"] * 0.3, px

        # ---- a joint speed out of the table's bounds is refused in the page, a good one loads
        page.fill("#track-speed", "0")
        page.click("#track-load")
        page.wait_for_selector(".toast.error:has-text('Joint speed')")
        page.fill("#track-speed", "60")
        page.select_option("#track-planner", "warm")
        page.click("#track-load")
        page.wait_for_function("() => window.treeikTrack.st.loaded.max_joint_speed === 60")
        loaded = page.evaluate("() => window.treeikTrack.st.loaded")
        assert loaded["max_step"] == 2.0 and loaded["planner"] == "warm"  # 60 degrees a second at 30 fps
        assert "planner warm" in (page.text_content("#track-info") or "")

        # ---- the step chart: the largest joint step per frame, the limit, the marker traces
        page.fill("#track-frames", "30")
        page.click("#track-play")
        page.wait_for_function("() => window.treeikTrack.st.state === 'idle' && window.treeikTrack.st.frames.length === 31")
        page.wait_for_function("() => document.getElementById('track-chart-step').data[0].x.length >= 25")
        chart = page.evaluate(
            "() => document.getElementById('track-chart-step').data.map((t) => ({name: t.name, x: t.x.length, y: t.y}))"
        )
        assert [t["name"] for t in chart] == ["largest joint step", "step limit", "swept crossing", "forced transition"]
        assert set(chart[1]["y"]) == {2.0} and max(chart[0]["y"]) <= 2.0 + 1e-9
        frames = _steps(page)
        assert chart[2]["x"] == sum(not f["swept"] for f in frames)
        assert page.text_content("#track-sum-swept") == str(chart[2]["x"])

        # ---- drag continuity: the target dropped far away at once; the limb walks there within 2 degrees a frame
        _load(page, "", "report-example")  # the joint-speed field still says 60
        assert page.evaluate("() => window.treeikTrack.st.loaded.max_joint_speed") == 60
        first = _leaf_end(page, 3)
        page.mouse.move(*_css(page, 7.0, 5.0))
        page.mouse.down()
        page.mouse.move(*_css(page, *DROP), steps=3)
        page.mouse.up()
        _settled(page)
        frames = _steps(page)
        assert len(frames) > 5  # it took many frames: never a jump
        assert all(f["step"] <= 2.0 + 1e-9 and f["swept"] for f in frames), frames
        assert [f["frame"] for f in frames] == list(range(len(frames)))
        assert frames[-1]["pinned"] == [3] and page.evaluate("() => window.treeikTrack.board.pins") == [3]
        after = _leaf_end(page, 3)
        # it moved towards the dropped point, feasibly; whether it gets there depends on the
        # configuration it is in (a limb that cannot reach it stays continuous and inexact)
        drop = _css(page, *DROP)
        assert after["feasible"]
        assert math.dist((after["x"], after["y"]), drop) < math.dist((first["x"], first["y"]), drop) - PIXELS

        # ---- the keyboard: select target 3 with n, move it with the arrow keys
        page.focus("#track-board")
        assert page.evaluate("() => window.treeikTrack.board.selected") == 3  # the dragged target stays selected
        page.keyboard.press("Escape")
        assert page.evaluate("() => window.treeikTrack.board.selected") is None
        for _ in range(4):
            page.keyboard.press("n")
        assert page.evaluate("() => window.treeikTrack.board.selected") == 3
        step = page.evaluate("() => window.treeikTrack.keyStep(window.treeikTrack.st.loaded.scenario)")
        n0 = len(frames)
        for _ in range(3):
            page.keyboard.press("ArrowUp")
        page.keyboard.press("Shift+ArrowLeft")
        _settled(page)
        frames = _steps(page)
        moved = frames[-1]["target"]
        assert moved == pytest.approx([DROP[0] - 10 * step, DROP[1] - 3 * step], abs=1e-9)
        assert len(frames) > n0 and all(f["step"] <= 2.0 + 1e-9 for f in frames[n0:])
        # release gives the target back: no pin is left
        page.click("#track-release")
        page.wait_for_function(
            "() => { const st = window.treeikTrack.st; return st.frames[st.frames.length - 1].source === 'release'; }"
        )
        page.wait_for_function("() => window.treeikTrack.board.pins.length === 0")

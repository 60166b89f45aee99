"""The workbench in a real browser: Playwright drives Debian's Chromium (/usr/bin/chromium) against a
``treeik gui`` server started on a free loopback port. In CI (CI=true) this test must run."""

from __future__ import annotations

import csv
import io
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
BROKEN = b"8\n6\n3 5\n1 1\nL 4 0 360\nLX 2 0 360\n"  # line 6: a path with a letter other than L and R
COLOURS = {
    "obstacle": (214, 39, 40),
    "start": (44, 160, 44),
    "target": (255, 127, 14),
    "infeasible": (31, 119, 180),
    "feasible": (44, 160, 44),
}

pytestmark = [pytest.mark.browser, pytest.mark.timeout(180)]


def _require_chromium() -> None:
    if CHROMIUM.exists():
        return
    reason = f"the browser test needs Debian's Chromium at {CHROMIUM} (apt-get install -y chromium)"
    if os.environ.get("CI") == "true":
        pytest.fail(reason + "; in CI it must run")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    """A ``treeik gui`` process on a free loopback port; yields its URL."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "treeik.cli", "gui", "--no-browser", "--host", "127.0.0.1", "--port", "0"],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()
        m = re.search(r"http://127\.0\.0\.1:\d+/", line)
        assert m, f"the server did not start: {line!r}"
        yield m.group(0)
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        if proc.stderr is not None:
            proc.stderr.close()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    _require_chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        yield b
        b.close()


@contextmanager
def open_page(browser: Any, server: str, allowed: tuple[str, ...] = ()) -> Iterator[Any]:
    """A new page (1440 x 1000 CSS pixels, downloads accepted) at the workbench. Leaving the block normally asserts
    that the page threw no error and logged no console error (but those containing one of the ``allowed``
    fragments); its browser context is closed either way."""
    context = browser.new_context(viewport={"width": 1440, "height": 1000}, accept_downloads=True)
    try:
        page = context.new_page()
        problems: list[str] = []
        page.on("pageerror", lambda e: problems.append(f"page error: {e}"))

        def on_console(m: Any) -> None:
            if m.type == "error" and not any(a in m.text for a in allowed):
                problems.append(f"console {m.type}: {m.text}")

        page.on("console", on_console)
        page.goto(server)
        yield page
        assert problems == []
    finally:
        context.close()


def _count_colours(page: Any) -> dict[str, int]:
    """Pixels of the board canvas that have exactly each drawing colour."""
    return page.evaluate(
        """(colours) => {
            const c = document.getElementById("board");
            const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
            const out = {};
            for (const [name, [r, g, b]] of Object.entries(colours)) {
                let n = 0;
                for (let i = 0; i < d.length; i += 4) if (d[i] === r && d[i + 1] === g && d[i + 2] === b) n++;
                out[name] = n;
            }
            return out;
        }""",
        COLOURS,
    )


def _limb_point(page: Any) -> dict[str, Any]:
    """A point 40% along the best individual's first edge: CSS position and the canvas pixel there."""
    return page.evaluate(
        """() => {
            const app = window.treeikApp, board = app.board, v = board.view;
            const [x1, y1, x2, y2] = app.live[0].segments[0];
            const x = v.x(x1 + 0.4 * (x2 - x1)), y = v.y(y1 + 0.4 * (y2 - y1));
            const dpr = board.dpr;
            const p = board.ctx.getImageData(Math.round(x * dpr), Math.round(y * dpr), 1, 1).data;
            return {x, y, rgb: [p[0], p[1], p[2]], feasible: app.live[0].feasible};
        }"""
    )


def _stats(page: Any) -> dict[str, str]:
    return {
        k: page.text_content(f"#stat-{k}") or "" for k in ("generation", "best_score", "mean_score", "evaluations", "originality")
    }


def test_workbench_in_chromium(server: str, browser: Any, tmp_path: Path) -> None:
    # the refused upload's 422 answer is logged by Chromium as a failed resource: expected
    with open_page(browser, server, allowed=("status of 422",)) as page:
        page.wait_for_function("document.getElementById('stat-generation').textContent === '0'")

        # load a bundled scenario with a fixed seed (the run is then deterministic)
        page.select_option("#scenario-select", "bundled:report-example")
        page.fill("#seed", "20120")
        page.click("#load-button")
        page.wait_for_function("document.getElementById('seed-used').textContent === '20120'")
        page.wait_for_function("document.getElementById('stat-generation').textContent === '0'")
        at0 = _stats(page)

        page.click("#step-button")
        page.wait_for_function("document.getElementById('stat-generation').textContent === '1'")
        at1 = _stats(page)
        assert at1 != at0

        # the fast preset finds the report example's exact pose at once: Evolve stops there and says so
        page.click("#evolve-button")
        page.wait_for_selector("#run-note:not([hidden])")
        assert re.fullmatch(r"exact pose at generation 1 \([0-9.,]+ ms\)", page.text_content("#run-note") or ""), (
            page.text_content("#run-note")
        )
        page.wait_for_function("document.getElementById('run-state').textContent === 'idle'")
        assert page.text_content("#stat-generation") == "1"
        page.check("#continue-exact")  # then on past it

        page.fill("#generations", "20")
        assert page.text_content("#evolve-button") == "Evolve 20"
        page.click("#evolve-button")
        page.wait_for_function("document.getElementById('stat-generation').textContent === '21'")
        page.wait_for_function("document.getElementById('run-state').textContent === 'idle'")
        at21 = _stats(page)
        assert at21["generation"] == "21"
        assert int(at21["evaluations"].replace(",", "")) > int(at1["evaluations"].replace(",", ""))
        assert at21["mean_score"] != at1["mean_score"]
        # each figure carries its trend colour class
        assert page.get_attribute("#stat-best_score", "class") in ("better", "same", "worse")

        # the canvas shows the drawing colours
        counts = _count_colours(page)
        assert counts["obstacle"] > 0 and counts["target"] > 0 and counts["start"] > 0
        limb = _limb_point(page)
        expected = COLOURS["feasible"] if limb["feasible"] else COLOURS["infeasible"]
        assert tuple(limb["rgb"]) in (COLOURS["feasible"], COLOURS["infeasible"])
        assert tuple(limb["rgb"]) == expected or not limb["feasible"]  # a feasible best is drawn on top

        # hovering a limb shows its score and violations
        box = page.locator("#board").bounding_box()
        page.mouse.move(box["x"] + limb["x"], box["y"] + limb["y"])
        page.wait_for_selector("#tooltip:not([hidden])")
        assert re.search(r"score .* violation", page.text_content("#tooltip") or "")

        # the replay slider shows an earlier generation
        page.evaluate(
            """() => { const s = document.getElementById('replay'); s.value = '5';
                       s.dispatchEvent(new Event('input')); }"""
        )
        page.wait_for_selector("#board-badge:not([hidden])")
        assert "replaying generation 5" in (page.text_content("#board-badge") or "")
        page.click("#live-button")
        page.wait_for_selector("#board-badge", state="hidden")

        # a broken upload shows its error with the line
        page.set_input_files("#upload-input", files=[{"name": "broken.txt", "mimeType": "text/plain", "buffer": BROKEN}])
        page.wait_for_selector("#scenario-error:not([hidden])")
        error = page.text_content("#scenario-error") or ""
        assert "Line 6" in error and "broken.txt:6:" in error

        # statistics CSV downloads with every generation
        with page.expect_download() as info:
            page.click("[data-export='statistics-csv']")
        download = info.value
        assert download.suggested_filename == "report-example-statistics.csv"
        target = tmp_path / download.suggested_filename
        download.save_as(target)
        rows = list(csv.DictReader(io.StringIO(target.read_text())))
        assert [int(r["generation"]) for r in rows] == list(range(22))

        # pause and resume a streaming run, then stop it
        page.fill("#generations", "100000")
        page.click("#evolve-button")
        page.wait_for_function("document.getElementById('run-state').textContent === 'running'")
        page.click("#pause-button")
        page.wait_for_function("document.getElementById('run-state').textContent === 'paused'")
        assert page.text_content("#pause-button") == "Resume"
        page.click("#pause-button")
        page.wait_for_function("document.getElementById('run-state').textContent === 'running'")
        page.click("#stop-button")
        page.wait_for_function("document.getElementById('run-state').textContent === 'idle'")

"""The screenshots of docs/gui.md: the workbench's three modes at 1280 x 800 CSS pixels, taken by
Playwright in Debian's headless Chromium against a ``treeik gui`` server on a free loopback port.

    pip install -e '.[test]'
    python benchmarks/gui_screenshots.py            # writes docs/gui.png, docs/gui-editor.png, docs/gui-track.png
    python benchmarks/gui_screenshots.py --out /tmp/shots

- Run (docs/gui.png): narrow-passage, the report preset, seed 2012, 200 visible individuals, log
  scale on, Stop pressed during an Evolve of 1,000 generations (so the progress line shows).
- Edit (docs/gui-editor.png): joint-limits loaded, Edit, edge LLR selected.
- Track (docs/gui-track.png): motion circle on report-example, planner restart, seed 1, 10
  evaluations a frame, 105 frames played.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SIZE = {"width": 1280, "height": 800}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs", help="folder of the three PNG files (default docs/)")
    args = ap.parse_args()
    if not args.out.is_dir():
        print(f"{args.out}: no such folder", file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright

    server = subprocess.Popen(
        [sys.executable, "-m", "treeik.cli", "gui", "--no-browser", "--host", "127.0.0.1", "--port", "0"],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert server.stderr is not None
        m = re.search(r"http://127\.0\.0\.1:\d+/", server.stderr.readline())
        if not m:
            print("the server did not start", file=sys.stderr)
            return 1
        url = m.group(0)
        with sync_playwright() as p:
            args_ = ["--headless", "--no-sandbox", "--disable-gpu"]
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=args_)
            page = browser.new_page(viewport=SIZE)
            page.goto(url)
            page.wait_for_function("document.getElementById('stat-generation').textContent === '0'")
            run(page, args.out / "gui.png")
            edit(page, args.out / "gui-editor.png")
            track(page, args.out / "gui-track.png")
            browser.close()
    finally:
        server.terminate()
        server.wait(timeout=20)
    return 0


def run(pg: Any, path: Path) -> None:
    pg.select_option("#scenario-select", "bundled:narrow-passage")
    pg.select_option("#param-preset", "report")
    pg.fill("#seed", "2012")
    pg.fill("#visible", "200")
    pg.click("#load-button")
    pg.wait_for_function("document.getElementById('seed-used').textContent === '2012'")
    pg.check("#log-toggle")
    pg.fill("#generations", "1000")
    pg.click("#evolve-button")
    pg.wait_for_function("Number(document.getElementById('stat-generation').textContent) >= 150")
    pg.click("#stop-button")
    pg.wait_for_function("/^Last Evolve/.test(document.getElementById('progress-text').textContent)")
    pg.wait_for_timeout(500)
    pg.screenshot(path=str(path))
    print(f"wrote {path}", file=sys.stderr)


def edit(pg: Any, path: Path) -> None:
    pg.select_option("#scenario-select", "bundled:joint-limits")
    pg.click("#load-button")
    pg.wait_for_function("/^joint-limits/.test(document.getElementById('scenario-title').textContent)")
    pg.click("#mode-edit")
    pg.wait_for_function("/Valid/.test(document.getElementById('editor-status').textContent)")
    pg.click("#editor-open")
    pg.wait_for_function("/Editing joint-limits/.test(document.getElementById('scenario-title').textContent)")
    pg.click("#editor-tree [data-node='LLR']")
    pg.wait_for_function("/Live solve: (exact|best)/.test(document.getElementById('editor-status').textContent)")
    pg.wait_for_timeout(300)
    pg.screenshot(path=str(path))
    print(f"wrote {path}", file=sys.stderr)


def track(pg: Any, path: Path) -> None:
    pg.click("#mode-track")
    pg.wait_for_function("window.treeikTrack.st.loaded !== null")
    pg.select_option("#track-motion", "circle")
    pg.select_option("#track-scenario", "report-example")
    pg.select_option("#track-planner", "restart")
    pg.fill("#track-seed", "1")
    pg.fill("#track-budget", "10")
    pg.click("#track-load")
    pg.wait_for_function("window.treeikTrack.st.loaded?.motion && window.treeikTrack.st.frames.length > 0")
    pg.fill("#track-frames", "105")
    pg.click("#track-play")
    pg.wait_for_function("window.treeikTrack.st.state === 'idle' && window.treeikTrack.st.frames.length === 106")
    pg.wait_for_timeout(600)
    pg.screenshot(path=str(path))
    print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())

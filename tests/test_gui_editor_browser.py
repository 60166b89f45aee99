"""The workbench's Edit mode in a real browser: Playwright drives Debian's Chromium (/usr/bin/chromium)
against a ``treeik gui`` server. A depth-2 scenario is built from an empty board by mouse, keyboard and
form, solved live, undone and redone, saved and checked with the command line; a bundled scenario's
obstacle is moved onto the live pose and away again. In CI (CI=true) these tests must run."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
import treeik
from test_gui_browser import browser, open_page, server  # noqa: F401  (the shared fixtures: a treeik gui process and Chromium)

pytestmark = [pytest.mark.browser, pytest.mark.timeout(240)]


class Editor:
    """The page in Edit mode, with board coordinates turned into mouse positions."""

    def __init__(self, page: Any) -> None:
        self.page = page

    def at(self, x: float, y: float) -> tuple[float, float]:
        p = self.page.evaluate("([x, y]) => window.treeikEditor.toScreen(x, y)", [x, y])
        return p["x"], p["y"]

    def click(self, x: float, y: float) -> None:
        self.page.mouse.click(*self.at(x, y))

    def drag(self, a: tuple[float, float], b: tuple[float, float], release: bool = True) -> None:
        m = self.page.mouse
        m.move(*self.at(*a))
        m.down()
        m.move(*self.at(*b), steps=8)
        if release:
            m.up()

    def tool(self, name: str) -> None:
        self.page.check(f"input[name='editor-tool'][value='{name}']")

    def model(self) -> dict[str, Any]:
        return self.page.evaluate("() => window.treeikEditor.state.model")

    def node(self, path: str) -> None:
        self.page.click(f"#editor-tree [data-node='{path}']")

    def field(self, name: str, value: float) -> None:
        self.page.fill(f"#editor-field-{name}", str(value))
        self.page.press(f"#editor-field-{name}", "Enter")

    def add(self, parent: str, side: str, length: float | None = None, key: bool = False) -> None:
        """Give ``parent`` its child ``side`` ("l" or "r") by the button (by the key in the outline with ``key``),
        check that the new edge is the one selected, and set its length if one is given."""
        self.node(parent)
        if key:
            self.page.focus(f"#editor-tree [data-node='{parent}']")
            self.page.keyboard.press(side)
        else:
            self.page.click(f"#editor-add-{side}")
        assert self.page.get_attribute(f"#editor-tree [data-node='{parent + side.upper()}']", "aria-selected") == "true"
        if length is not None:
            self.field("length", length)

    def wait_text(self, selector: str, pattern: str) -> None:
        self.page.wait_for_function(
            "([sel, pat]) => new RegExp(pat).test(document.querySelector(sel).textContent)", arg=[selector, pattern]
        )

    def text(self, selector: str) -> str:
        return self.page.text_content(selector) or ""


@contextmanager
def _editing(browser: Any, server: str) -> Iterator[tuple[Any, Editor]]:  # noqa: F811 (fixtures from test_gui_browser)
    """The workbench switched to Edit mode once its first run is loaded; no page or console error when the block ends."""
    with open_page(browser, server) as page:
        page.wait_for_function("document.getElementById('stat-generation').textContent === '0'")
        page.click("#mode-edit")
        page.wait_for_selector("#editor-board", state="visible")
        yield page, Editor(page)


def test_build_a_depth_2_scenario_from_an_empty_board(server: str, browser: Any, tmp_path: Path) -> None:  # noqa: F811 (fixtures from test_gui_browser)
    with _editing(browser, server) as (page, ed):
        ed.wait_text("#editor-status", "exact pose")  # the loaded report example opened first

        # an empty 8 x 6 board: the start point in the middle, no tree yet (the core says so, at the tree)
        page.fill("#editor-new-width", "8")
        page.fill("#editor-new-height", "6")
        page.click("#editor-new")
        # an empty tree is a start, not an error: a hint instead of the file format's wording
        ed.wait_text("#editor-tree-hint", "An empty tree: Add L child")
        ed.wait_text("#editor-status", "Empty tree: add the first edge")
        assert "no edge lines" not in ed.text("#editor-problems")
        assert page.is_enabled("#editor-add-l"), "with nothing selected, the first edge grows from the start point"
        assert ed.model() == {"width": 8, "height": 6, "start": [4, 3], "targets": [], "edges": [], "obstacles": []}
        assert page.is_disabled("#editor-save") and page.is_disabled("#editor-run")

        # drag the start point (snapped to the grid), then click four targets
        ed.drag((4, 3), (3, 5))
        for x, y in [(1, 1), (5, 1), (6, 1), (7, 5)]:
            ed.tool("target")
            ed.click(x, y)
        ed.tool("select")
        m = ed.model()
        assert m["start"] == [3, 5] and m["targets"] == [[1, 1], [5, 1], [6, 1], [7, 5]]

        # the tree: root edges by button and form, R's children by keyboard in the outline
        for parent, side, length in [("", "l", 4), ("", "r", 3), ("L", "l", 2), ("L", "r", 2)]:
            ed.add(parent, side, length)
        ed.add("R", "l", 4, key=True)
        ed.add("R", "r", 1, key=True)
        # a limited joint shows its range; set it back to free with the button
        ed.field("min", -45)
        ed.field("max", 45)
        ed.wait_text("#editor-tree [data-node='RR']", "-45…45°")
        page.click("text=Free joint (0…360)")
        ed.wait_text("#editor-tree [data-node='RR']", "free")

        # every leaf shows the target it must reach (left to right)
        for path, k in [("LL", 1), ("LR", 2), ("RL", 3), ("RR", 4)]:
            assert f"→ target {k}" in ed.text(f"#editor-tree [data-node='{path}']")

        # two obstacles by click-drag, away from the targets' way
        ed.tool("obstacle")
        ed.drag((1, 2), (2, 2))
        ed.drag((4, 2), (4, 4))
        ed.tool("select")
        assert ed.model()["obstacles"] == [[1, 2, 2, 2], [4, 2, 4, 4]]

        ed.wait_text("#editor-status", "Valid: 6 edges, 4 leaves, depth 2, 2 obstacles")
        ed.wait_text("#editor-status", "exact pose")

        # undo the second obstacle (Ctrl+Z), redo it (Ctrl+Shift+Z), undo and redo once more (button, Ctrl+Y)
        page.focus("#editor-board")
        page.keyboard.press("Control+z")
        assert ed.model()["obstacles"] == [[1, 2, 2, 2]]
        ed.wait_text("#editor-status", "1 obstacles")
        page.keyboard.press("Control+Shift+z")
        assert len(ed.model()["obstacles"]) == 2
        page.click("#editor-undo")
        assert len(ed.model()["obstacles"]) == 1
        page.focus("#editor-board")
        page.keyboard.press("Control+y")
        assert ed.model()["obstacles"] == [[1, 2, 2, 2], [4, 2, 4, 4]]
        ed.wait_text("#editor-status", "exact pose")

        # save: the file passes `treeik validate` and `treeik solve` solves it exactly
        page.fill("#editor-label", "built")
        page.press("#editor-label", "Enter")
        ed.wait_text("#editor-status", "exact pose")
        page.wait_for_selector("#editor-save:not([disabled])")
        with page.expect_download() as info:
            page.click("#editor-save")
        download = info.value
        assert download.suggested_filename == "built.txt"
        saved = tmp_path / "built.txt"
        download.save_as(saved)
        text = saved.read_text()
        assert text.startswith("# ") and "# edges" in text  # the original format, with comments
        cli = [sys.executable, "-m", "treeik.cli"]
        v = subprocess.run([*cli, "validate", str(saved)], capture_output=True, text=True, timeout=60)
        assert v.returncode == 0, v.stderr
        s = subprocess.run([*cli, "solve", str(saved), "--json", "--seed", "1"], capture_output=True, text=True, timeout=120)
        assert s.returncode == 0, s.stderr
        doc = json.loads(s.stdout)
        assert doc["violations"] == 0 and doc["max_distance"] <= 1e-6
        sc = treeik.Scenario.load(saved)
        assert sc.paths == ["L", "LL", "LR", "R", "RL", "RR"] and sc.leaves == ["LL", "LR", "RL", "RR"]
        assert [e.length for e in sc.edges] == [4, 2, 2, 3, 4, 1] and all(e.free for e in sc.edges)

        # run it without leaving the page: the Run view loads it as an upload
        page.click("#editor-run")
        page.wait_for_function("document.getElementById('scenario-title').textContent.startsWith('built.txt')")
        assert page.get_attribute("#mode-run", "aria-selected") == "true"
        page.click("#step-button")
        page.wait_for_function("document.getElementById('stat-generation').textContent === '1'")


def test_an_obstacle_moved_onto_the_pose_is_reported_then_moved_away(server: str, browser: Any) -> None:  # noqa: F811 (fixtures from test_gui_browser)
    with _editing(browser, server) as (page, ed):
        ed.wait_text("#editor-status", "exact pose")
        ed.wait_text("#editor-status", "no violations")
        assert len(ed.model()["obstacles"]) == 11  # the report example, the loaded scenario
        page.uncheck("#editor-snap")

        # obstacle 1 (1, 2)-(2, 2) dragged by its middle onto the middle of the pose's edge L
        x1, y1, x2, y2 = ed.model()["obstacles"][0]
        home = ((x1 + x2) / 2, (y1 + y2) / 2)
        limb = page.evaluate("() => window.treeikEditor.limb()")
        edge = limb["L"]
        onto = ((edge["x1"] + edge["x2"]) / 2, (edge["y1"] + edge["y2"]) / 2)
        ed.drag(home, onto, release=False)
        # while it is held there, the current pose is evaluated against it: the violation is reported
        ed.wait_text("#editor-status", r"^Moving: .*[1-9]\d* violations?.*edges[^.]*\bL\b")
        page.mouse.up()
        page.wait_for_function("window.treeikEditor.state.model.obstacles[0][0] !== 1")
        # no pose avoids it (edge L must run straight up to the joint both LL and LR reach): the solve says so
        ed.wait_text("#editor-status", "Live solve: best pose")

        # moved away again (snapped back onto the grid): the scenario solves exactly with no violation
        page.check("#editor-snap")
        moved = ed.model()["obstacles"][0]
        ed.drag(((moved[0] + moved[2]) / 2, (moved[1] + moved[3]) / 2), home)
        page.wait_for_function("window.treeikEditor.state.model.obstacles[0][0] === 1")
        ed.wait_text("#editor-status", "exact pose")
        ed.wait_text("#editor-status", "no violations")
        assert ed.model()["obstacles"][0] == [x1, y1, x2, y2]


def test_adding_and_deleting_leaves_adds_and_removes_their_targets(server: str, browser: Any) -> None:  # noqa: F811 (fixtures from test_gui_browser)
    with _editing(browser, server) as (page, ed):
        page.fill("#editor-new-width", "10")
        page.fill("#editor-new-height", "10")
        page.click("#editor-new")
        ed.add("", "l", key=True)  # L: the first leaf, with a new target
        ed.add("", "r", key=True)  # R: a second leaf and target
        assert len(ed.model()["targets"]) == 2
        ed.add("L", "l")  # LL takes over L's target: still two
        assert len(ed.model()["targets"]) == 2
        r_target = ed.model()["targets"][1]
        ed.add("L", "r")  # LR: a new target, second in leaf order
        m = ed.model()
        assert len(m["targets"]) == 3 and m["targets"][2] == r_target
        assert "→ target 3" in ed.text("#editor-tree [data-node='R']")
        ed.wait_text("#editor-status", "Valid: 4 edges, 3 leaves")
        # deleting L's subtree removes the targets of LL and LR; R keeps its own
        ed.node("L")
        page.click("#editor-delete-subtree")
        m = ed.model()
        assert [e["path"] for e in m["edges"]] == ["R"] and m["targets"] == [r_target]
        # deleting a target by hand is not silently repaired: the core's count problem is shown at the targets
        page.focus("#editor-board")
        ed.click(*r_target)
        page.keyboard.press("Delete")
        ed.wait_text("#editor-problems", r"Targets: 0 target\(s\) but the tree has 1 leaves")
        assert "→ no target" in ed.text("#editor-tree [data-node='R']")
        assert page.get_attribute("#editor-tree [data-node='']", "aria-invalid") == "true"
        page.keyboard.press("Control+z")
        ed.wait_text("#editor-status", "Valid: 1 edges, 1 leaves")
        # by keyboard on the board: n selects the start point, then the target; arrows move it a grid step
        page.keyboard.press("n")
        assert ed.text("#editor-selected-name") == "start point"
        page.keyboard.press("n")
        assert ed.text("#editor-selected-name") == "target 1 (leaf R)"
        page.keyboard.press("ArrowUp")
        assert ed.model()["targets"] == [[r_target[0], pytest.approx(r_target[1] - 1, abs=1e-6)]]
        assert float(page.input_value("#editor-field-y")) == pytest.approx(r_target[1] - 1, abs=1e-6)

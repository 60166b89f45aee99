"""The workbench as its users expect it, in a real browser (Playwright drives Debian's Chromium against a
``treeik gui`` server): the board and the run controls on one screen in every mode, no horizontal
scrolling in a small window, progress and a loading state, changed settings marked, the log-scale chart
with an exact pose, keyboard-only upload and target moves, proper tabs, no cloud button, every control
named in the accessibility tree, the dark theme, and Escape that cancels an editor drag cleanly."""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from test_gui_browser import browser, server  # noqa: F401  (the shared fixtures: a treeik gui process and Chromium)

pytestmark = [pytest.mark.browser, pytest.mark.timeout(240)]

#: Where each mode's board and its run controls are.
MODES = {
    "run": ("#board", ["#evolve-button", "#step-button", "#stop-button"]),
    "edit": ("#editor-board", ["#editor-save", "#editor-run"]),
    "track": ("#track-board", ["#track-play", "#track-pause"]),
}
#: Roles a user operates; each must have a name.
CONTROLS = {
    "button", "checkbox", "combobox", "textbox", "slider", "spinbutton", "radio", "tab", "link", "listbox", "switch", "searchbox"
}


@contextmanager
def page_at(browser: Any, server: str, width: int, height: int, scheme: str = "light") -> Iterator[Any]:  # noqa: F811
    """The workbench at ``width`` x ``height`` once its first run is loaded; no page or console error when the block ends."""
    context = browser.new_context(viewport={"width": width, "height": height}, color_scheme=scheme, accept_downloads=True)
    try:
        page = context.new_page()
        problems: list[str] = []
        page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
        page.on("console", lambda m: problems.append(f"console: {m.text}") if m.type == "error" else None)
        page.goto(server)
        page.wait_for_function("document.getElementById('stat-generation').textContent === '0'")
        page.wait_for_function("document.getElementById('run-state').textContent === 'idle'")
        yield page
        assert problems == []
    finally:
        context.close()


def mode(page: Any, name: str) -> None:
    """Switch to a mode by its tab and wait until its board is shown (and, in Track mode, a tracker is loaded)."""
    page.click(f"#mode-{name}")
    page.wait_for_selector(MODES[name][0], state="visible")
    if name == "edit":
        page.wait_for_function("/Valid/.test(document.getElementById('editor-status').textContent)")
    if name == "track":
        page.wait_for_function("window.treeikTrack.st.loaded !== null && window.treeikTrack.st.frames.length > 0")


def box(page: Any, selector: str) -> dict[str, float]:
    return page.evaluate(
        "(s) => { const r = document.querySelector(s).getBoundingClientRect(); "
        "return {left: r.left, top: r.top, right: r.right, bottom: r.bottom}; }",
        selector,
    )


def in_viewport(page: Any, selector: str) -> bool:
    b, v = box(page, selector), page.viewport_size
    return b["left"] >= 0 and b["top"] >= 0 and b["right"] <= v["width"] and b["bottom"] <= v["height"] and b["bottom"] > b["top"]


def wait_text(page: Any, selector: str, pattern: str) -> None:
    page.wait_for_function(
        "([sel, pat]) => new RegExp(pat).test(document.querySelector(sel).textContent)", arg=[selector, pattern]
    )


def test_the_board_and_the_run_controls_share_the_screen_in_every_mode(server: str, browser: Any) -> None:  # noqa: F811
    with page_at(browser, server, 1280, 800) as page:
        for name, (board, controls) in MODES.items():
            mode(page, name)
            assert in_viewport(page, board), f"{name}: the board {box(page, board)} is not inside the 1280x800 viewport"
            for c in controls:
                assert in_viewport(page, c), f"{name}: {c} {box(page, c)} is not inside the viewport with the board"
            assert page.evaluate("document.scrollingElement.scrollTop") == 0, "nothing had to be scrolled"


def test_a_small_window_has_no_horizontal_scrolling_and_still_runs(server: str, browser: Any) -> None:  # noqa: F811
    with page_at(browser, server, 800, 600) as page:
        for name in ("run", "edit", "track", "run"):
            mode(page, name)
            width = page.evaluate("[document.scrollingElement.scrollWidth, document.scrollingElement.clientWidth]")
            assert width[0] <= width[1], f"{name}: the page is {width[0]} px wide in an 800 px window"
            assert in_viewport(page, MODES[name][0])
        page.click("#step-button")
        page.wait_for_function("document.getElementById('stat-generation').textContent === '1'")
        assert in_viewport(page, "#evolve-button")


def test_progress_and_the_loading_state(server: str, browser: Any) -> None:  # noqa: F811
    with page_at(browser, server, 1280, 800) as page:
        # loading: the pill says so, the run's buttons wait, the title names what is loading (read in the
        # same task as the click, before any answer can arrive)
        page.select_option("#scenario-select", "bundled:deep-tree")
        during = page.evaluate(
            """() => { document.getElementById('load-button').click();
                 return {pill: document.getElementById('run-state').textContent,
                         evolve: document.getElementById('evolve-button').disabled,
                         step: document.getElementById('step-button').disabled,
                         load: document.getElementById('load-button').disabled,
                         title: document.getElementById('scenario-title').textContent}; }"""
        )
        assert during == {"pill": "loading", "evolve": True, "step": True, "load": True, "title": "loading deep-tree…"}
        wait_text(page, "#scenario-title", "^deep-tree · 62 edges")
        assert page.text_content("#run-state") == "idle" and page.is_enabled("#evolve-button")

        # a long Evolve (the report's preset never stops early; one generation per frame): generation N of M,
        # the time per generation and the time left, then what it did once stopped
        page.select_option("#param-preset", "report")
        page.click("#apply-button")
        page.wait_for_function("document.getElementById('params-note').hidden")
        page.fill("#generations", "1000")
        page.click("#evolve-button")
        wait_text(page, "#progress-text", r"^generation [1-9][\d,]* of 1,000 · [\d.]+ (ms|s) per generation · about .+ left$")
        value = page.evaluate("[document.getElementById('progress-bar').value, document.getElementById('progress-bar').max]")
        assert 0 < value[0] < value[1] == 1000
        page.click("#stop-button")
        wait_text(page, "#progress-text", r"^Last Evolve: [1-9][\d,]* of 1,000 generations in .+ \(stopped\)$")


def test_changed_settings_are_marked_until_applied(server: str, browser: Any) -> None:  # noqa: F811
    with page_at(browser, server, 1280, 800) as page:
        assert page.is_hidden("#params-note") and page.locator(".field.changed").count() == 0
        page.fill("#param-population", "77")
        field = page.locator(".field:has(#param-population)")
        assert "changed" in (field.get_attribute("class") or "")
        # the mark is a word too, part of the field's accessible name, not colour alone
        assert page.locator("#param-population").evaluate("(el) => el.labels[0].innerText") != ""
        assert re.search(r"changed", page.get_by_role("spinbutton", name=re.compile("Population")).evaluate(
            "(el) => getComputedStyle(el.labels[0].querySelector('span'), '::after').content"))
        wait_text(page, "#params-note-text", r"^1 changed setting .* Evolve still continues the current one")
        # Evolve continues the loaded run: population stays what the run was loaded with
        page.click("#step-button")
        page.wait_for_function("document.getElementById('stat-generation').textContent === '1'")
        assert page.evaluate("window.treeikApp.config.population") == 60
        page.click("#apply-button")
        page.wait_for_function("window.treeikApp.config && window.treeikApp.config.population === 77")
        page.wait_for_function("document.getElementById('stat-generation').textContent === '0'")
        assert page.is_hidden("#params-note") and page.locator(".field.changed").count() == 0


def test_the_log_scale_draws_an_exact_pose_at_its_floor_with_readable_ticks(server: str, browser: Any) -> None:  # noqa: F811
    with page_at(browser, server, 1280, 800) as page:
        page.click("#step-button")  # the fast preset: the report example's exact pose in generation 1
        page.wait_for_function("document.getElementById('stat-generation').textContent === '1'")
        assert page.evaluate("window.treeikApp.live[0].score") <= 1e-12
        page.check("#log-toggle")
        page.wait_for_selector("#chart-floor-note:not([hidden])")
        assert "exact poses (score 0)" in (page.text_content("#chart-floor-note") or "")
        chart = page.evaluate(
            """() => { const gd = document.getElementById('chart-score');
                 return {type: gd.layout.yaxis.type, ys: gd.data.map((t) => t.y), xs: gd.data.map((t) => t.x),
                         shapes: (gd.layout.shapes || []).length,
                         ticks: [...gd.querySelectorAll('.ytick text')].map((t) => t.textContent)}; }"""
        )
        assert chart["type"] == "log"
        best, feasible = chart["ys"][0], chart["ys"][1]
        assert chart["xs"][0] == [0, 1] and best[1] == pytest.approx(1e-12) and feasible[1] == pytest.approx(1e-12)
        assert chart["shapes"] == 1, "the floor line"
        assert chart["ticks"] and not any(re.search(r"[µmnpf]$", t) for t in chart["ticks"]), chart["ticks"]
        assert len(set(chart["ticks"])) == len(chart["ticks"]), f"repeated tick labels: {chart['ticks']}"
        page.uncheck("#log-toggle")
        page.wait_for_selector("#chart-floor-note", state="hidden")
        assert page.evaluate("document.getElementById('chart-score').data[0].y[1]") <= 1e-12


def test_no_cloud_button_and_the_chart_toolbars_are_out_of_the_tab_order(server: str, browser: Any) -> None:  # noqa: F811
    with page_at(browser, server, 1280, 800) as page:
        page.hover("#chart-score")
        buttons = page.evaluate(
            "() => [...document.querySelectorAll('.modebar-btn')].map((b) => [b.getAttribute('data-title') || '', b.tabIndex])"
        )
        assert buttons, "the charts have their toolbars"
        assert not [t for t, _ in buttons if re.search(r"cloud|share|chart studio", t, re.I)], buttons
        assert all(i == -1 for _, i in buttons), buttons


def test_keyboard_only_upload_tabs_and_target_moves(server: str, browser: Any) -> None:  # noqa: F811
    with page_at(browser, server, 1280, 800) as page:

        def tab_to(element_id: str, limit: int = 80) -> None:
            for _ in range(limit):
                page.keyboard.press("Tab")
                if page.evaluate("document.activeElement && document.activeElement.id") == element_id:
                    return
            raise AssertionError(f"Tab never reached #{element_id}")

        # Upload file… is a button in the tab order; Enter opens the file chooser (a listener from here on
        # makes Playwright intercept choosers before the key is pressed, not while)
        page.on("filechooser", lambda _: None)
        page.evaluate("document.activeElement && document.activeElement.blur()")
        tab_to("upload-button")
        with page.expect_file_chooser() as chooser:
            page.keyboard.press("Enter")
        text = Path(__file__).resolve().parents[1].joinpath("python/treeik/scenarios/report-example.txt").read_bytes()
        chooser.value.set_files(files=[{"name": "mine.txt", "mimeType": "text/plain", "buffer": text}])
        wait_text(page, "#scenario-info", "press Load scenario")
        assert page.evaluate("document.getElementById('scenario-select').selectedOptions[0].textContent") == "mine.txt (uploaded)"
        page.keyboard.press("Tab")  # on to Load scenario
        assert page.evaluate("document.activeElement.id") == "load-button"
        page.keyboard.press("Enter")
        wait_text(page, "#scenario-title", "^mine.txt · 6 edges")

        # the mode tabs: one tab stop, arrow keys move between them, the panel is labelled by the selected tab
        page.focus("#mode-run")
        assert page.evaluate("[...document.querySelectorAll('[role=tab]')].map((t) => t.tabIndex)") == [0, -1, -1]
        page.keyboard.press("ArrowRight")
        page.wait_for_selector("#editor-board", state="visible")
        assert page.get_attribute("#mode-edit", "aria-selected") == "true"
        assert page.get_attribute("#workspace", "aria-labelledby") == "mode-edit"
        assert page.evaluate("document.activeElement.id") == "mode-edit"
        page.keyboard.press("ArrowRight")
        page.wait_for_selector("#track-board", state="visible")
        assert page.get_attribute("#mode-track", "aria-selected") == "true"
        assert page.evaluate("[...document.querySelectorAll('[role=tab]')].map((t) => t.tabIndex)") == [-1, -1, 0]
        page.wait_for_function("window.treeikTrack.st.loaded !== null && window.treeikTrack.st.frames.length > 0")

        # Track mode: the board takes the focus, n selects the targets in turn, an arrow key moves target 4 (leaf RR,
        # on a circle of radius 1 around (6, 5)) a step (0.1) up, to (7, 4.9), within 0.005 of a point the leaf reaches
        page.select_option("#track-motion", "")
        page.select_option("#track-scenario", "report-example")
        page.click("#track-load")
        page.wait_for_function(
            "window.treeikTrack.st.loaded && window.treeikTrack.st.loaded.motion === null"
            " && window.treeikTrack.st.frames.length > 0"
        )
        tab_to("track-board")
        page.keyboard.press("n")
        assert page.evaluate("window.treeikTrack.board.selected") == 0
        for _ in range(3):
            page.keyboard.press("n")
        assert page.evaluate("window.treeikTrack.board.selected") == 3
        before = page.evaluate("() => { const fs = window.treeikTrack.st.frames; return fs[fs.length - 1]; }")
        page.keyboard.press("ArrowUp")
        page.wait_for_function(
            """() => { const st = window.treeikTrack.st, f = st.frames[st.frames.length - 1];
                 return f.source !== 'load' && f.targets[3][0] === 7 && Math.abs(f.targets[3][1] - 4.9) < 1e-9
                        && !st.inFlight && st.pending === null && f.max_distance < 0.01; }"""
        )
        after = page.evaluate("() => { const fs = window.treeikTrack.st.frames; return fs[fs.length - 1]; }")
        assert after["feasible"], "the leaf followed its target"
        assert after["segments"][5] != before["segments"][5], "edge RR turned"


def test_every_control_is_named_in_the_accessibility_tree(server: str, browser: Any) -> None:  # noqa: F811
    with page_at(browser, server, 1280, 800) as page:
        cdp = page.context.new_cdp_session(page)
        for name in ("run", "edit", "track"):
            mode(page, name)
            nodes = cdp.send("Accessibility.getFullAXTree")["nodes"]
            seen, unnamed = 0, []
            for n in nodes:
                role = (n.get("role") or {}).get("value")
                if n.get("ignored") or role not in CONTROLS:
                    continue
                seen += 1
                label = ((n.get("name") or {}).get("value") or "").strip()
                if not label:
                    unnamed.append((role, n.get("backendDOMNodeId")))
            assert seen > 15, f"{name}: only {seen} controls in the accessibility tree"
            assert unnamed == [], f"{name}: controls without a name: {unnamed}"
            names = [
                ((n.get("name") or {}).get("value") or "")
                for n in nodes
                if not n.get("ignored") and (n.get("role") or {}).get("value") in CONTROLS
            ]
            twice = {x for x in names if names.count(x) > 1 and x in ("Board width", "Board height")}
            assert not twice, f"{name}: two fields named {twice}"
        # the tabs and their panel
        roles = {(n.get("role") or {}).get("value") for n in cdp.send("Accessibility.getFullAXTree")["nodes"]}
        assert {"tablist", "tab", "tabpanel"} <= roles


def test_trend_colours_meet_aa_contrast_with_a_mark_and_the_dark_theme_follows_the_system(server: str, browser: Any) -> None:  # noqa: F811
    def luminance(rgb: list[float]) -> float:
        c = [v / 255 for v in rgb]
        c = [v / 12.92 if v <= 0.03928 else ((v + 0.055) / 1.055) ** 2.4 for v in c]
        return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]

    for scheme in ("light", "dark"):
        with page_at(browser, server, 1280, 800, scheme) as page:
            colours = page.evaluate(
                """() => { const rgb = (s) => s.match(/\\d+(\\.\\d+)?/g).slice(0, 3).map(Number);
                     const card = rgb(getComputedStyle(document.querySelector('.stats-card')).backgroundColor);
                     const out = {card, body: rgb(getComputedStyle(document.documentElement).backgroundColor)};
                     for (const k of ['better', 'same', 'worse']) {
                       const el = document.querySelector('.key .' + k);
                       out[k] = rgb(getComputedStyle(el).color);
                       out[k + '-mark'] = getComputedStyle(el, '::before').content;
                     }
                     return out; }"""
            )
            card = luminance(colours["card"])
            for k in ("better", "same", "worse"):
                hi, lo = sorted([luminance(colours[k]), card], reverse=True)
                assert (hi + 0.05) / (lo + 0.05) >= 4.5, f"{scheme}: {k} {colours[k]} on {colours['card']}"
                assert colours[f"{k}-mark"] not in ("none", "normal", '""'), f"{k}: a mark besides the colour"
            dark = luminance(colours["body"]) < 0.05
            assert dark == (scheme == "dark"), f"{scheme}: the page background is {colours['body']}"


def test_escape_cancels_a_drag_and_save_writes_what_the_board_shows(server: str, browser: Any) -> None:  # noqa: F811
    with page_at(browser, server, 1280, 800) as page:
        mode(page, "edit")
        page.wait_for_function("/exact pose/.test(document.getElementById('editor-status').textContent)")

        def saved() -> str:
            page.wait_for_selector("#editor-save:not([disabled])")
            with page.expect_download() as info:
                page.click("#editor-save")
            return Path(info.value.path()).read_text()

        original = saved()
        at = lambda x, y: page.evaluate("([x, y]) => window.treeikEditor.toScreen(x, y)", [x, y])  # noqa: E731
        obstacle = page.evaluate("window.treeikEditor.state.model.obstacles[4]")
        assert obstacle == [4, 2, 5, 2]  # obstacle 5
        edge = page.evaluate("window.treeikEditor.limb()")["L"]
        start, onto = at(4.5, 2), at((edge["x1"] + edge["x2"]) / 2, (edge["y1"] + edge["y2"]) / 2)
        page.mouse.move(start["x"], start["y"])
        page.mouse.down()
        page.mouse.move(onto["x"], onto["y"], steps=8)
        wait_text(page, "#editor-status", r"^Moving: .*violation.*edges[^.]*\bL\b")  # held on edge L
        page.keyboard.press("Escape")
        page.mouse.up()
        assert page.evaluate("window.treeikEditor.state.model.obstacles[4]") == [4, 2, 5, 2]
        wait_text(page, "#editor-status", "exact pose, every leaf on its target, no violations")
        assert "violation (edges" not in (page.text_content("#editor-status") or "")
        assert saved() == original, "the abandoned position is not saved"


def test_a_big_tree_labels_its_targets_on_hover_and_labels_can_be_hidden(server: str, browser: Any) -> None:  # noqa: F811
    with page_at(browser, server, 1280, 800) as page:
        mode(page, "edit")
        assert page.evaluate("window.treeikEditor.board.labelMode") == "all"  # the report example: 4 targets
        page.click("#mode-run")
        page.select_option("#scenario-select", "bundled:deep-tree")
        page.click("#load-button")
        wait_text(page, "#scenario-title", "^deep-tree · 62 edges")
        page.click("#mode-edit")
        page.click("#editor-open")
        page.wait_for_function("window.treeikEditor.state.model.targets.length === 32")
        # 32 labels would cover each other: only the hovered or selected target's
        assert page.evaluate("window.treeikEditor.board.labelMode") == "hover"
        page.select_option("#editor-labels", "none")
        assert page.evaluate("window.treeikEditor.board.labelMode") == "none"
        page.select_option("#editor-labels", "all")
        assert page.evaluate("window.treeikEditor.board.labelMode") == "all"
        wait_text(page, "#scenario-title", "^Editing deep-tree.txt · 62 edges, 32 targets")

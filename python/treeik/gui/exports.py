"""The workbench's exports: statistics (through the one statistics writer, ``treeik.statsio``),
the board as SVG, the solution JSON and the run's configuration document (docs/gui.md)."""

from __future__ import annotations

import json
import re
from typing import Any

from treeik import render
from treeik._core import Scenario
from treeik.gui.protocol import ScenarioRef
from treeik.gui.worker import Snapshot
from treeik.statsio import stats_rows, stats_text


def stem(label: str) -> str:
    """A safe file-name stem from a scenario label."""
    base = label[:-4] if label.lower().endswith(".txt") else label
    return re.sub(r"[^A-Za-z0-9._-]+", "_", base).strip("._") or "treeik"


def statistics_csv(ref: ScenarioRef, history: list[Any]) -> tuple[str, str, str]:
    """(file name, MIME type, text) of the statistics as CSV."""
    return f"{stem(ref.name)}-statistics.csv", "text/csv", stats_text(history, "csv")


def statistics_json(ref: ScenarioRef, config: dict[str, Any], history: list[Any], dropped: int = 0) -> tuple[str, str, str]:
    """(file name, MIME type, text) of the statistics as one JSON document with the scenario and the config
    (``dropped``: generations no longer kept, between generation 0 and the first kept row)."""
    doc: dict[str, Any] = {"scenario": ref.name, "config": config, "statistics": stats_rows(history)}
    if dropped:
        doc["dropped_generations"] = dropped
    return f"{stem(ref.name)}-statistics.json", "application/json", json.dumps(doc, indent=1, allow_nan=False) + "\n"


def board_svg(ref: ScenarioRef, scenario: Scenario, snap: Snapshot, walls: bool) -> tuple[str, str, str]:
    """(file name, MIME type, text) of the board with a snapshot's individuals."""
    limbs = [(snap.segments[i].tolist(), bool(snap.violations[i] == 0)) for i in range(len(snap.segments))]
    text = render.svg(scenario, limbs, title=f"{ref.name}, generation {snap.generation}", walls=walls)
    return f"{stem(ref.name)}-generation-{snap.generation}.svg", "image/svg+xml", text


def solution(ref: ScenarioRef, doc: dict[str, Any]) -> tuple[str, str, str]:
    """(file name, MIME type, text) of a solution document."""
    return f"{stem(ref.name)}.solution.json", "application/json", json.dumps(doc, indent=1) + "\n"


def config_document(
    ref: ScenarioRef, config: dict[str, Any], seed: int, visible: int, generations_per_frame: int
) -> dict[str, Any]:
    """The run's whole configuration, loadable again by the page (docs/gui.md)."""
    scenario: dict[str, Any] = {"source": ref.source, "name": ref.name}
    if ref.source == "upload":
        scenario["text"] = ref.text
    return {
        "treeik": "gui-config",
        "version": 1,
        "scenario": scenario,
        "params": dict(config),
        "seed": str(seed),
        "visible": visible,
        "generations_per_frame": generations_per_frame,
    }


def config(ref: ScenarioRef, doc: dict[str, Any]) -> tuple[str, str, str]:
    """(file name, MIME type, text) of a configuration document."""
    return f"{stem(ref.name)}-config.json", "application/json", json.dumps(doc, indent=1) + "\n"


def parts(text: str, size: int) -> list[str]:
    """``text`` cut into pieces of at most ``size`` characters (one piece when it is short)."""
    return [text[i : i + size] for i in range(0, len(text), size)] or [""]

"""Frames JSONL: one JSON object per tracked frame (docs/format.md, "Frames
JSONL"), as ``treeik track`` writes it and ``treeik render --frames`` reads it."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from treeik._core import DocumentError, Scenario

#: Most bytes read from a frames file.
MAX_FRAMES_BYTES = 256 * 1024 * 1024

#: The fields every row has, in the order they are written.
FRAME_FIELDS = [
    "frame",
    "time",
    "max_distance",
    "score",
    "violations",
    "feasible",
    "evaluations",
    "milliseconds",
    "step",
    "swept",
    "transition",
    "angles",
    "targets",
    "start",
]


def _point(v: Any) -> bool:
    return (
        isinstance(v, list)
        and len(v) == 2
        and all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in v)
    )


def read_frames(path: str | Path, scenario: Scenario) -> list[dict[str, Any]]:
    """Read a frames file for ``scenario``; a malformed row raises ``DocumentError``
    naming ``FILE:LINE``. Rows need ``angles`` (one per edge, within the joints'
    limits); ``targets``, ``start`` and ``obstacles`` are checked when present."""
    from treeik._files import json_int, read_input

    data = read_input(Path(path), MAX_FRAMES_BYTES)  # a regular file only (a FIFO never blocks), read with a bound
    rows: list[dict[str, Any]] = []
    edges = scenario.edges
    for number, raw in enumerate(data.split(b"\n"), start=1):
        if not raw.strip():
            continue

        def bad(message: str, number: int = number) -> DocumentError:
            return DocumentError(f"{path}:{number}: {message}")

        try:
            row = json.loads(raw, parse_int=json_int)
        except (ValueError, UnicodeDecodeError) as e:
            raise bad(f"not a JSON object: {e}") from None
        if not isinstance(row, dict):
            raise bad("not a JSON object")
        angles = row.get("angles")
        if not isinstance(angles, list) or len(angles) != len(edges):
            raise bad(f"angles: needs a list of {len(edges)} numbers (one per edge)")
        for e, a in zip(edges, angles, strict=True):
            if not isinstance(a, (int, float)) or isinstance(a, bool) or not math.isfinite(a):
                raise bad(f"angles: edge {e.path}: {a!r} is not a finite number")
            if not e.free and not (e.min <= a <= e.max):
                raise bad(f"angles: edge {e.path}: {a} is outside the joint's limits [{e.min}, {e.max}]")
        if "targets" in row:
            t = row["targets"]
            if not isinstance(t, list) or len(t) != len(scenario.targets) or not all(_point(q) for q in t):
                raise bad(f"targets: needs a list of {len(scenario.targets)} [x, y] pairs")
        if "start" in row and not _point(row["start"]):
            raise bad("start: needs an [x, y] pair")
        if "obstacles" in row:
            o = row["obstacles"]
            ok = isinstance(o, list) and len(o) == len(scenario.obstacles)
            if not ok or not all(isinstance(s, list) and len(s) == 2 and all(_point(q) for q in s) for s in o):
                raise bad(f"obstacles: needs a list of {len(scenario.obstacles)} [[x1, y1], [x2, y2]] pairs")
        if "time" in row and (not isinstance(row["time"], (int, float)) or not math.isfinite(row["time"])):
            raise bad("time: not a finite number")
        rows.append(row)
    if not rows:
        raise DocumentError(f"{path}:1: no frames")
    return rows

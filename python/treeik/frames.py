"""Frames JSONL: one JSON object per tracked frame (docs/format.md, "Frames
JSONL"), as ``treeik track`` writes it and ``treeik render --frames`` reads it.

Rows are read one at a time (:func:`iter_frames`), each checked where it stands
(``FILE:LINE: message``): nesting, every number finite and within its range, the
lengths that fit the scenario. Memory does not grow with the number of rows."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from treeik._core import MAX_ANGLE, DocumentError, Scenario

#: Most bytes read from a frames file.
MAX_FRAMES_BYTES = 256 * 1024 * 1024

#: Deepest nesting of arrays and objects in a row (a row needs 4: obstacles' points).
MAX_NESTING = 16

#: Largest magnitude of a coordinate (targets, start, obstacles): the scenario parser's limit.
MAX_COORDINATE = 1e9


#: Largest frame time, seconds.
MAX_TIME = 1e15

#: A row's bytes: this much, plus ``ROW_BYTES_PER_NUMBER`` per number the scenario's rows hold.
ROW_BYTES = 1024 * 1024
ROW_BYTES_PER_NUMBER = 64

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

_BRACKETS = re.compile(rb'[\[\]{}"\\]')


def _nesting(raw: bytes) -> int:
    """The deepest nesting of arrays and objects in the JSON text ``raw`` (strings skipped)."""
    depth = deepest = 0
    in_string = False
    skip = -1
    for m in _BRACKETS.finditer(raw):
        if m.start() == skip:
            continue
        c = raw[m.start()]
        if in_string:
            if c == 0x5C:  # a backslash: the next character is escaped
                skip = m.end()
            elif c == 0x22:
                in_string = False
        elif c == 0x22:
            in_string = True
        elif c in b"[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in b"]}":
            depth -= 1
    return deepest


def _number(v: Any, limit: float) -> bool:
    """A JSON number (not a bool), finite, of magnitude at most ``limit``."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= limit


def _point(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(_number(c, MAX_COORDINATE) for c in v)


def row_limit(scenario: Scenario) -> int:
    """Most bytes of one row for ``scenario`` (``ROW_BYTES`` plus ``ROW_BYTES_PER_NUMBER`` per number)."""
    numbers = scenario.dof + 2 * len(scenario.targets) + 2 + 4 * len(scenario.obstacles) + len(FRAME_FIELDS)
    return ROW_BYTES + ROW_BYTES_PER_NUMBER * numbers


def check_row(row: Any, scenario: Scenario) -> str | None:
    """What is wrong with the parsed row ``row`` for ``scenario`` (None: nothing)."""
    if not isinstance(row, dict):
        return "not a JSON object"
    edges = scenario.edges
    angles = row.get("angles")
    if not isinstance(angles, list) or len(angles) != len(edges):
        return f"angles: needs a list of {len(edges)} numbers (one per edge)"
    for e, a in zip(edges, angles, strict=True):
        if not _number(a, math.inf):
            return f"angles: edge {e.path}: {_shown(a)} is not a finite number"
        if not e.free and not (e.min <= a <= e.max):
            return f"angles: edge {e.path}: {a:.6g} is outside the joint's limits [{e.min:g}, {e.max:g}]"
        bound = max(MAX_ANGLE, abs(e.min), abs(e.max))
        if abs(a) > bound:
            return f"angles: edge {e.path}: {a:.6g} is outside [-{bound:g}, {bound:g}] degrees"
    if "targets" in row:
        t = row["targets"]
        if not isinstance(t, list) or len(t) != len(scenario.targets) or not all(_point(q) for q in t):
            return f"targets: needs a list of {len(scenario.targets)} [x, y] pairs, each within ±{MAX_COORDINATE:g}"
    if "start" in row:
        if not _point(row["start"]):
            return f"start: needs an [x, y] pair within ±{MAX_COORDINATE:g}"
        x, y = row["start"]
        if not (0 <= x <= scenario.width and 0 <= y <= scenario.height):
            return f"start: ({x:.6g}, {y:.6g}) lies outside the board [0, {scenario.width:g}] x [0, {scenario.height:g}]"
    if "obstacles" in row:
        o = row["obstacles"]
        ok = isinstance(o, list) and len(o) == len(scenario.obstacles)
        if not ok or not all(isinstance(s, list) and len(s) == 2 and all(_point(q) for q in s) for s in o):
            return (
                f"obstacles: needs a list of {len(scenario.obstacles)} [[x1, y1], [x2, y2]] pairs, "
                f"each within ±{MAX_COORDINATE:g}"
            )
    if "time" in row and not (_number(row["time"], MAX_TIME) and row["time"] >= 0):
        return f"time: needs a finite number in [0, {MAX_TIME:g}]"
    return None


def _shown(v: Any) -> str:
    from treeik._files import cut

    return cut(repr(v))


def iter_frames(path: str | Path, scenario: Scenario) -> Iterator[tuple[int, dict[str, Any]]]:
    """The rows of a frames file for ``scenario``, one at a time, as ``(line number, row)``;
    a malformed row raises ``DocumentError`` naming ``FILE:LINE``, and a file without rows
    ``FILE:1: no frames``. Rows need ``angles`` (one per edge, within the joints' limits, a
    free joint's within ±1e6 degrees); ``targets``, ``start`` and ``obstacles`` (within ±1e9)
    and ``time`` are checked when present."""
    from treeik._files import json_int, open_input

    limit = row_limit(scenario)
    found = False
    with open_input(Path(path), MAX_FRAMES_BYTES, what="frames file") as lines:
        for number, raw in enumerate(lines.rows(limit), start=1):

            def bad(message: str, number: int = number) -> DocumentError:
                return DocumentError(f"{path}:{number}: {message}")

            if raw is None:
                raise bad(f"row longer than the limit of {limit} bytes for this scenario")
            if not raw.strip():
                continue
            if raw.count(b"[") + raw.count(b"{") > MAX_NESTING and _nesting(raw) > MAX_NESTING:
                raise bad(f"arrays and objects nested more than {MAX_NESTING} deep")
            try:
                row = json.loads(raw, parse_int=json_int)
            except RecursionError:
                raise bad(f"arrays and objects nested more than {MAX_NESTING} deep") from None
            except (ValueError, UnicodeDecodeError) as e:
                raise bad(f"not a JSON object: {_shown(str(e))}") from None
            problem = check_row(row, scenario)
            if problem is not None:
                raise bad(problem)
            found = True
            yield number, row
    if not found:
        raise DocumentError(f"{path}:1: no frames")


def read_frames(path: str | Path, scenario: Scenario) -> list[dict[str, Any]]:
    """Every row of a frames file for ``scenario`` (:func:`iter_frames`), in a list."""
    return [row for _, row in iter_frames(path, scenario)]

"""Solution JSON: the pose a run found, as render, the GUI, benchmarks and
anyone checking results read it (the format is in docs/format.md)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from treeik._core import DocumentError, Scenario
from treeik._files import cut, finite_json, json_int, read_input

#: Most bytes read from a solution file (a depth-16 tree's solution is ~15 MiB).
MAX_SOLUTION_BYTES = 64 * 1024 * 1024


def solution_document(
    scenario: Scenario,
    angles: Sequence[float],
    *,
    objective: str = "linear",
    walls: bool = True,
    seed: int = 0,
    preset: str = "reference",
    generations: int = 0,
    evaluations: int = 0,
    seconds: float = 0.0,
    scenario_name: str | None = None,
) -> dict[str, Any]:
    """The solution JSON document (a dict) for ``angles`` in ``scenario``."""
    ev = scenario.evaluate(list(angles), objective=objective, walls=walls)
    # Plain lists at once, much faster than one float() per number on a huge tree; any
    # non-finite number still becomes None.
    seg_array = np.asarray(ev.segments, dtype=np.float64)
    angle_array = np.asarray(angles, dtype=np.float64)
    segs, angle_list = seg_array.tolist(), angle_array.tolist()
    edges = [
        {"path": p, "angle": a, "start": [s[0], s[1]], "end": [s[2], s[3]]}
        for p, a, s in zip(scenario.paths, angle_list, segs, strict=True)
    ]
    if not (np.isfinite(seg_array).all() and np.isfinite(angle_array).all()):
        edges = finite_json(edges)
    target_array = np.asarray(scenario.targets, dtype=np.float64).reshape(-1, 2)
    distance_array = np.asarray(ev.leaf_distances, dtype=np.float64)
    leaves = [
        {"path": p, "target": t, "distance": d}
        for p, t, d in zip(ev.leaves, target_array.tolist(), distance_array.tolist(), strict=True)
    ]
    if not (np.isfinite(target_array).all() and np.isfinite(distance_array).all()):
        leaves = finite_json(leaves)
    doc = finite_json(
        {
            "scenario": scenario_name if scenario_name is not None else scenario.name,
            "seed": int(seed),
            "preset": preset,
            "objective": objective,
            "score": float(ev.score),
            "violations": int(ev.violations),
            "feasible": bool(ev.feasible),
            "max_distance": float(ev.max_distance),
            "generations": int(generations),
            "evaluations": int(evaluations),
            "seconds": float(seconds),
        }
    )
    # checked above: finite_json need not walk their numbers (262,136 coordinates at 65,534 edges)
    doc["edges"], doc["leaves"] = edges, leaves
    return doc


_EDGE = (
    '    {\n      "path": %s,\n      "angle": %r,\n      "start": [\n        %r,\n        %r\n      ],\n'
    '      "end": [\n        %r,\n        %r\n      ]\n    }'
)
_LEAF = '    {\n      "path": %s,\n      "target": [\n        %r,\n        %r\n      ],\n      "distance": %r\n    }'


def solution_text(doc: dict[str, Any]) -> str:
    """``json.dumps(doc, indent=2, allow_nan=False) + "\n"`` for a :func:`solution_document`, the
    same text several times faster: json's indenting encoder is pure Python and takes seconds on
    a 65,534-edge solution. Its edges and leaves are written here (numbers as ``repr`` writes
    them, as json does), everything else by json."""
    from json.encoder import encode_basestring_ascii as quote

    head = {k: v for k, v in doc.items() if k not in ("edges", "leaves")}
    edges = ",\n".join(_EDGE % (quote(e["path"]), e["angle"], *e["start"], *e["end"]) for e in doc["edges"])
    leaves = ",\n".join(_LEAF % (quote(e["path"]), *e["target"], e["distance"]) for e in doc["leaves"])
    body = []
    for name, items in (("edges", edges), ("leaves", leaves)):
        # the only words in these lists are their keys and the paths (L and R): a bare None is a
        # number finite_json replaced, a nan or inf one json would refuse
        if "nan" in items or "inf" in items:
            raise ValueError(f"solution {name}: a number is not finite")
        items = items.replace("None", "null")
        body.append(f'  "{name}": ' + ("[]" if not items else "[\n" + items + "\n  ]"))
    text = json.dumps(head, indent=2, allow_nan=False)
    return (text[:-2] + ",\n" if head else "{\n") + ",\n".join(body) + "\n}\n"


def _finite(x: int | float) -> bool:
    try:
        return math.isfinite(x)
    except OverflowError:  # an int beyond the float range (a 401-digit angle)
        return False


def parse_solution(doc: Any, scenario: Scenario, source: str = "solution") -> list[float]:
    """The angles (depth-first order) of a solution document for ``scenario``.

    Raises ``DocumentError`` naming the field when the document is malformed or
    does not fit the scenario.
    """
    if not isinstance(doc, Mapping):
        raise DocumentError(f"{source}: a solution must be a JSON object")
    edges = doc.get("edges")
    if not isinstance(edges, list):
        raise DocumentError(f"{source}: field 'edges' must be a list of {{path, angle}} objects")
    by_path: dict[str, float] = {}
    for i, e in enumerate(edges):
        if not isinstance(e, Mapping):
            raise DocumentError(f"{source}: edges[{i}] must be an object")
        path, angle = e.get("path"), e.get("angle")
        if not isinstance(path, str):
            raise DocumentError(f"{source}: edges[{i}].path must be a string")
        if isinstance(angle, bool) or not isinstance(angle, (int, float)) or not _finite(angle):
            raise DocumentError(f"{source}: edges[{i}].angle must be a finite number")
        if path in by_path:
            raise DocumentError(f"{source}: edges[{i}]: duplicate path {cut(repr(path))}")
        by_path[path] = float(angle)
    paths = scenario.paths
    unknown = sorted(set(by_path) - set(paths))
    if unknown:
        raise DocumentError(f"{source}: edge {cut(repr(unknown[0]))} is not an edge of scenario {cut(scenario.name, 200)}")
    missing = [p for p in paths if p not in by_path]
    if missing:
        raise DocumentError(f"{source}: no angle for edge {cut(repr(missing[0]))} of scenario {cut(scenario.name, 200)}")
    return [by_path[p] for p in paths]


def read_solution(path: str | Path, scenario: Scenario) -> list[float]:
    """Read a solution JSON file and return its angles for ``scenario``."""
    p = Path(path)
    try:
        text = read_input(p, MAX_SOLUTION_BYTES).decode("utf-8")
        doc = json.loads(text, parse_int=json_int)
    except UnicodeDecodeError:
        raise DocumentError(f"{p}: not UTF-8 text") from None
    except json.JSONDecodeError as e:
        raise DocumentError(f"{p}:{e.lineno}: invalid JSON: {e.msg}") from None
    except RecursionError:
        raise DocumentError(f"{p}: JSON nested too deeply") from None
    return parse_solution(doc, scenario, source=str(p))

"""Solution JSON: the pose a run found, as render, the GUI, benchmarks and
anyone checking results read it (the format is in docs/format.md)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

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
    segs = ev.segments
    return finite_json(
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
            "edges": [
                {
                    "path": p,
                    "angle": float(a),
                    "start": [float(segs[i][0]), float(segs[i][1])],
                    "end": [float(segs[i][2]), float(segs[i][3])],
                }
                for i, (p, a) in enumerate(zip(scenario.paths, angles, strict=True))
            ],
            "leaves": [
                {"path": p, "target": [float(t[0]), float(t[1])], "distance": float(d)}
                for p, t, d in zip(ev.leaves, scenario.targets, ev.leaf_distances, strict=True)
            ],
        }
    )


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

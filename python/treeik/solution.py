"""Solution JSON: the pose a run found, as render, the GUI, benchmarks and
anyone checking results read it (the format is in docs/format.md)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np

from treeik import _core
from treeik._core import DocumentError, Scenario
from treeik._files import cut, finite_json, json_int, read_input

if TYPE_CHECKING:
    from typing_extensions import Unpack

#: Most bytes read from a solution file (a depth-16 tree's solution is ~15 MiB).
MAX_SOLUTION_BYTES = 64 * 1024 * 1024


class RunFacts(TypedDict, total=False):
    """What a solution records beside the pose, each optional (:data:`RUN_DEFAULTS`): the objective
    and walls it is scored with, and the run that found it."""

    objective: str
    walls: bool
    seed: int
    preset: str
    generations: int
    evaluations: int
    seconds: float
    scenario_name: str | None  # None: the scenario's own name


#: Each :class:`RunFacts` field's value when it is not given (a pose made by hand: ``preset="reference"``).
RUN_DEFAULTS: RunFacts = {
    "objective": "linear",
    "walls": True,
    "seed": 0,
    "preset": "reference",
    "generations": 0,
    "evaluations": 0,
    "seconds": 0.0,
    "scenario_name": None,
}


def _run_facts(run: Mapping[str, Any]) -> dict[str, Any]:
    unknown = set(run) - set(RUN_DEFAULTS)
    if unknown:
        raise TypeError(f"unexpected keyword argument(s): {', '.join(sorted(unknown))}")
    return {**RUN_DEFAULTS, **run}


class Solution:
    """The solution of ``angles`` in ``scenario``, held as columns (one array per field) until it is
    asked for: :meth:`document` builds the dict, :meth:`text` its JSON text straight from the columns
    (the text of ``json.dumps(document, indent=2)``, without a Python object per edge or number)."""

    def __init__(self, scenario: Scenario, angles: Sequence[float], **run: Unpack[RunFacts]) -> None:
        facts = _run_facts(run)
        objective, walls, scenario_name = facts["objective"], facts["walls"], facts["scenario_name"]
        angle_array = np.asarray(angles, dtype=np.float64)
        ev = scenario.evaluate(angle_array, objective=objective, walls=walls)
        self.paths = scenario.paths
        self.leaf_paths = ev.leaves
        self.angles = angle_array
        self.segments = np.asarray(ev.segments, dtype=np.float64).reshape(-1, 4)
        self.targets = np.asarray(scenario.targets, dtype=np.float64).reshape(-1, 2)
        self.distances = np.asarray(ev.leaf_distances, dtype=np.float64)
        self.head = finite_json(
            {
                "scenario": scenario_name if scenario_name is not None else scenario.name,
                "seed": int(facts["seed"]),
                "preset": facts["preset"],
                "objective": objective,
                "score": float(ev.score),
                "violations": int(ev.violations),
                "feasible": bool(ev.feasible),
                "max_distance": float(ev.max_distance),
                "generations": int(facts["generations"]),
                "evaluations": int(facts["evaluations"]),
                "seconds": float(facts["seconds"]),
            }
        )

    def _edge_numbers(self) -> np.ndarray:
        return np.column_stack([self.angles, self.segments])

    def _leaf_numbers(self) -> np.ndarray:
        return np.column_stack([self.targets, self.distances])

    def document(self) -> dict[str, Any]:
        """The solution JSON document (a dict; any non-finite number is None)."""
        # Plain lists at once, much faster than one float() per number on a huge tree.
        edges = [
            {"path": p, "angle": a, "start": [sx, sy], "end": [ex, ey]}
            for p, (a, sx, sy, ex, ey) in zip(self.paths, self._edge_numbers().tolist(), strict=True)
        ]
        if not (np.isfinite(self.segments).all() and np.isfinite(self.angles).all()):
            edges = finite_json(edges)
        leaves = [
            {"path": p, "target": [tx, ty], "distance": d}
            for p, (tx, ty, d) in zip(self.leaf_paths, self._leaf_numbers().tolist(), strict=True)
        ]
        if not (np.isfinite(self.targets).all() and np.isfinite(self.distances).all()):
            leaves = finite_json(leaves)
        # checked above: finite_json need not walk their numbers (262,136 coordinates at 65,534 edges)
        return {**self.head, "edges": edges, "leaves": leaves}

    def text(self) -> str:
        """``json.dumps(self.document(), indent=2, allow_nan=False) + "\n"``, written from the columns
        (at 65,534 edges 20 MB in a few tens of ms instead of building 65,534 dicts and formatting them)."""
        edges, leaves = self._edge_numbers(), self._leaf_numbers()
        if not (np.isfinite(edges).all() and np.isfinite(leaves).all()):
            return solution_text(self.document())  # the nulls finite_json writes
        body = [
            _items("edges", _core.json_rows(list(self.paths), np.ascontiguousarray(edges), _EDGE_PIECES)),
            _items("leaves", _core.json_rows(list(self.leaf_paths), np.ascontiguousarray(leaves), _LEAF_PIECES)),
        ]
        return _join(self.head, body)


def solution_document(scenario: Scenario, angles: Sequence[float], **run: Unpack[RunFacts]) -> dict[str, Any]:
    """The solution JSON document (a dict) for ``angles`` in ``scenario`` (``run``: :class:`RunFacts`)."""
    return Solution(scenario, angles, **run).document()


_EDGE = (
    '    {\n      "path": %s,\n      "angle": %r,\n      "start": [\n        %r,\n        %r\n      ],\n'
    '      "end": [\n        %r,\n        %r\n      ]\n    }'
)
_LEAF = '    {\n      "path": %s,\n      "target": [\n        %r,\n        %r\n      ],\n      "distance": %r\n    }'
# the same rows for _core.json_rows: the text around the path and each number
_EDGE_PIECES = _EDGE.replace("%r", "%s").split("%s")
_LEAF_PIECES = _LEAF.replace("%r", "%s").split("%s")


def _items(name: str, items: str) -> str:
    return f'  "{name}": ' + ("[]" if not items else "[\n" + items + "\n  ]")


def _join(head: dict[str, Any], body: list[str]) -> str:
    text = json.dumps(head, indent=2, allow_nan=False)
    return (text[:-2] + ",\n" if head else "{\n") + ",\n".join(body) + "\n}\n"


def solution_text(doc: dict[str, Any]) -> str:
    """``json.dumps(doc, indent=2, allow_nan=False) + "\n"`` for a :func:`solution_document`, the
    same text several times faster: json's indenting encoder is pure Python and takes seconds on
    a 65,534-edge solution. Its edges and leaves are written here (numbers as ``repr`` writes
    them, as json does), everything else by json. :meth:`Solution.text` is faster still."""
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
        body.append(_items(name, items.replace("None", "null")))
    return _join(head, body)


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

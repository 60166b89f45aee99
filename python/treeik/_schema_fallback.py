"""TEMPORARY ADAPTER -- the lead deletes this file at the merge of issue 10.

It derives, from today's binding, the schema surface that /work/contract.md promises from
``treeik._core`` (``parameters()``, ``presets()``, ``check_config()``, ``CancelToken`` and
``Scenario.statistics``), so that the Python side can be written and tested against the
contract before arch-core's binding lands. Nothing imports it except ``treeik.schema.core()``;
at the merge that function returns ``treeik._core`` instead and this file goes.
"""

from __future__ import annotations

import json
import math
import threading
from dataclasses import dataclass, fields
from functools import lru_cache
from typing import Any

import numpy as np

from treeik import _core

_ORDER = (
    "population",
    "infeasible_share",
    "mutation",
    "mutation_chance",
    "mutation_angle",
    "generations_per_level",
    "crossover",
    "crossover_paths",
    "tournament",
    "direct_inheritance",
    "objective",
    "selection",
    "walls",
    "threads",
)

_SPEC: dict[str, dict[str, Any]] = {
    "population": {"type": "int", "minimum": 2, "maximum": 1_000_000, "help": "individuals per generation"},
    "infeasible_share": {
        "type": "float",
        "minimum": 0.0,
        "maximum": 1.0,
        "help": "share of the survivor places kept for infeasible individuals (IDEA's alpha)",
    },
    "mutation": {"type": "choice", "choices": "MUTATIONS", "help": "mutation operator"},
    "mutation_chance": {"type": "float", "minimum": 0.0, "maximum": 1.0, "help": "probability that a child is mutated"},
    "mutation_angle": {
        "type": "float",
        "minimum": 0.0,
        "maximum": 360.0,
        "exclusive_minimum": True,
        "help": "largest change of a joint angle by one mutation, degrees",
    },
    "generations_per_level": {
        "type": "int",
        "minimum": 1,
        "maximum": 2**32 - 1,
        "help": "one-depth mutation: generations spent on each level of the tree before the next",
    },
    "crossover": {"type": "choice", "choices": "CROSSOVERS", "help": "crossover operator"},
    "crossover_paths": {
        "type": "paths",
        "optional": True,
        "help": "paths of the subtrees crossover exchanges (none given: L and R, the first branching level)",
    },
    "tournament": {
        "type": "int",
        "minimum": 2,
        "maximum": 1_000_000,
        "help": "individuals drawn per parent tournament (at most the population)",
    },
    "direct_inheritance": {
        "type": "float",
        "minimum": 0.0,
        "maximum": 1.0,
        "help": "random-child crossover: probability that a child subtree is copied unchanged from one parent",
    },
    "objective": {"type": "choice", "choices": "OBJECTIVES", "help": "sum of leaf distances (linear) or of their squares"},
    "selection": {"type": "choice", "choices": "SELECTIONS", "help": "survivor selection"},
    "walls": {"type": "bool", "help": "the board's borders count as obstacles"},
    "threads": {
        "type": "int",
        "optional": True,
        "minimum": 1,
        "maximum": 1024,
        "help": "worker threads (none given: every core); results do not depend on it",
    },
}

_PRESET_HELP = {
    "fast": "exact poses from circle intersections, polished by Levenberg-Marquardt, in a memetic evolution",
    "seed": "the 2012 report's algorithm with the original program's defaults",
    "report": "the 2012 report's algorithm with the original program's defaults",
}

_SCENARIO = "10\n10\n5 5\n2 3\n8 3\nL 3 0 360\nR 3 0 360\n"


@lru_cache(maxsize=1)
def _defaults() -> dict[str, dict[str, Any]]:
    sc = _core.Scenario.parse(_SCENARIO, name="schema")
    out: dict[str, dict[str, Any]] = {}
    for preset in _core.PRESETS:
        out[preset] = json.loads(_core.Engine(sc, preset=preset, seed=0, threads=1).config_json())
        out[preset]["threads"] = None
        del out[preset]["seed"], out[preset]["preset"]
    return out


def parameters() -> list[dict[str, Any]]:
    """The parameter table, in the contract's shape."""
    defaults = _defaults()
    out = []
    for name in _ORDER:
        spec = _SPEC[name]
        choices = spec.get("choices")
        out.append(
            {
                "name": name,
                "type": spec["type"],
                "optional": bool(spec.get("optional", False)),
                "minimum": spec.get("minimum"),
                "maximum": spec.get("maximum"),
                "exclusive_minimum": bool(spec.get("exclusive_minimum", False)),
                "choices": list(getattr(_core, choices)) if choices else None,
                "defaults": {p: defaults[p].get(name) for p in defaults},
                "help": spec["help"],
            }
        )
    return out


def presets() -> list[dict[str, Any]]:
    """The presets, in the contract's shape (today's names: no aliases yet)."""
    return [{"name": p, "aliases": [], "strategy": p, "help": _PRESET_HELP.get(p, p)} for p in _core.PRESETS]


def _fail(field: str, message: str) -> _core.ConfigError:
    err = _core.ConfigError(f"{field}: {message}")
    err.field = field  # type: ignore[attr-defined]
    return err


def check_config(preset: str, params: dict[str, Any]) -> dict[str, Any]:
    """The full config (preset defaults + overrides), or ConfigError naming the field."""
    names = [p["name"] for p in presets()]
    if preset not in names:
        raise _fail("preset", f'unknown preset "{preset}"; choose one of: {", ".join(names)}')
    table = {p["name"]: p for p in parameters()}
    cfg = {k: v for k, v in _defaults()[preset].items()}
    for name, v in params.items():
        p = table.get(name)
        if p is None:
            raise _fail(name, f"unknown parameter; valid ones: {', '.join(table)}")
        if v is None:
            if not p["optional"]:
                raise _fail(name, "must be given (it has no 'none' value)")
            cfg[name] = None
            continue
        kind = p["type"]
        if kind == "int":
            if isinstance(v, bool) or not isinstance(v, int):
                raise _fail(name, f"must be an integer, got {v!r}")
        elif kind == "float":
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise _fail(name, f"must be a finite number, got {v!r}")
        elif kind == "bool":
            if not isinstance(v, bool):
                raise _fail(name, f"must be true or false, got {v!r}")
        elif kind == "choice":
            if v not in p["choices"]:
                raise _fail(name, f'unknown name "{v}"; choose one of: {", ".join(p["choices"])}')
        elif kind == "paths" and (not isinstance(v, list) or not all(isinstance(s, str) for s in v)):
            raise _fail(name, f"must be a list of subtree paths such as ['L', 'R'], got {v!r}")
        if kind in ("int", "float"):
            lo, hi = p["minimum"], p["maximum"]
            below = v <= lo if p["exclusive_minimum"] else v < lo
            if (lo is not None and below) or (hi is not None and v > hi):
                left = "(" if p["exclusive_minimum"] else "["
                raise _fail(name, f"must be in {left}{lo}, {hi}], got {v}")
        cfg[name] = v
    if cfg["tournament"] > cfg["population"]:
        raise _fail("tournament", f"tournament size {cfg['tournament']} is larger than the population {cfg['population']}")
    cfg["preset"] = preset
    return cfg


class CancelToken:
    """A thread-safe cancel flag (the binding's CancelToken will also interrupt a running step)."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        """Ask the run to stop."""
        self._event.set()

    @property
    def cancelled(self) -> bool:
        """Whether ``cancel()`` was called (since the last ``reset()``)."""
        return self._event.is_set()

    def reset(self) -> None:
        """Clear the flag."""
        self._event.clear()


@dataclass(frozen=True)
class _Statistics:
    generation: int
    evaluations: int
    seconds: float
    best_score: float
    best_violations: int
    best_feasible_score: float | None
    best_max_distance: float
    mean_score: float
    mean_violations: float
    var_score: float
    var_violations: float
    originality: float
    diversity: float

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class Scenario:
    """Namespace standing in for the binding's ``Scenario.statistics`` (called as an unbound method)."""

    @staticmethod
    def statistics(
        scenario: _core.Scenario,
        angles: Any,
        generation: int,
        evaluations: int,
        seconds: float,
        objective: str = "linear",
        walls: bool = True,
    ) -> Any:
        a = np.asarray(angles, dtype=np.float64)
        scores, violations = scenario.evaluate_many(a, objective=objective, walls=walls)
        order = np.argsort(scores, kind="stable")
        a, scores, violations = a[order], scores[order], violations[order]
        feasible = np.flatnonzero(violations == 0)
        pick = int(feasible[0]) if len(feasible) else 0
        best_max = scenario.evaluate(a[pick].tolist(), objective=objective, walls=walls).max_distance
        n = max(len(a), 1)
        distinct = {tuple(np.round(row / 1e-9).astype(np.int64).tolist()) for row in a}
        rad = np.radians(a)
        spread = 1.0 - np.minimum(np.hypot(np.sin(rad).sum(0), np.cos(rad).sum(0)) / n, 1.0)
        v = violations.astype(np.float64)
        return _Statistics(
            int(generation),
            int(evaluations),
            float(seconds),
            float(scores[0]),
            int(violations[0]),
            float(scores[feasible[0]]) if len(feasible) else None,
            float(best_max),
            float(scores.mean()),
            float(v.mean()),
            float(scores.var()),
            float(v.var()),
            len(distinct) / n,
            float(spread.mean()) if a.shape[1] else 0.0,
        )

"""What the Engine API tests share: the presets' pinned values (docs/algorithm.md's table),
a non-default value for every parameter, a small run, and what makes two runs the same run."""

from __future__ import annotations

from typing import Any

import numpy as np
from treeik import Engine, Scenario, Statistics, schema

#: The ``report`` preset's values of the parameters the 2012 program had (its defaults), as
#: docs/algorithm.md tabulates them. Parameters added later are checked from the table.
REPORT_PRESET: dict[str, Any] = {
    "preset": "report",
    "population": 500,
    "infeasible_share": 0.1,
    "mutation": "one-depth",
    "mutation_chance": 0.5,
    "mutation_angle": 36.0,
    "generations_per_level": 100,
    "crossover": "random-child",
    "crossover_paths": None,
    "tournament": 20,
    "direct_inheritance": 0.4,
    "objective": "linear",
    "selection": "idea",
    "walls": True,
    "threads": None,
}

#: The ``fast`` preset's values of the same parameters, as docs/algorithm.md tabulates them.
FAST_PRESET: dict[str, Any] = {
    **REPORT_PRESET,
    "preset": "fast",
    "population": 60,
    "infeasible_share": 0.2,
    "mutation": "random-subtree",
    "mutation_chance": 0.9,
    "mutation_angle": 20.0,
    "tournament": 4,
    "objective": "squared",
}

PINNED = {"report": REPORT_PRESET, "fast": FAST_PRESET}


def other_value(p: schema.Parameter, preset: str) -> Any:
    """A valid value of ``p`` other than ``preset``'s, made from the table (type, bounds, choices)."""
    default = p.default(preset)
    if p.type == "choice":
        return next(c for c in p.choices if c != default)
    if p.type == "bool":
        return not default
    if p.type == "paths":
        return ["L"] if default == ["R", "LL"] else ["R", "LL"]
    if p.type == "int":
        if default is None:
            return int(p.minimum or 0) + 1
        return default + 1 if p.maximum is None or default + 1 <= p.maximum else default - 1
    assert p.type == "float" and p.minimum is not None and p.maximum is not None
    return (default + p.maximum) / 2 if default < p.maximum else (p.minimum + default) / 2


def every_override(preset: str) -> dict[str, Any]:
    """One non-default value for every parameter of the table."""
    return {p.name: other_value(p, preset) for p in schema.parameters()}



def small(sc: Scenario, **kw: Any) -> Engine:
    """A small, fast report-preset run."""
    params: dict[str, Any] = {"preset": "report", "seed": 11, "population": 40, "tournament": 6}
    params.update(kw)
    return Engine(sc, **params)


def stats_key(s: Statistics) -> dict[str, Any]:
    d = s.to_dict()
    del d["seconds"]
    return d


def same_run(a: Engine, b: Engine) -> None:
    assert [stats_key(s) for s in a.history] == [stats_key(s) for s in b.history]
    np.testing.assert_array_equal(a.population.angles, b.population.angles)
    np.testing.assert_array_equal(a.population.scores, b.population.scores)
    np.testing.assert_array_equal(a.population.violations, b.population.violations)
    assert a.evaluations == b.evaluations
    assert a.generation == b.generation

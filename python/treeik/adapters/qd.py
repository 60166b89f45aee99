"""Batch scoring for quality-diversity libraries (pyribs, QDax): ``evaluate(objective, solutions)`` returns
``(objectives, measures)`` for a batch of poses, with objectives to *maximise* (minus the penalised score)
and measures taken from the limb's leaf positions (forward kinematics in numpy)."""

from __future__ import annotations

import numpy as np

from treeik._core import ConfigError
from treeik.objective import Objective

#: Measures ``evaluate`` can return: the first leaf's end point (2 numbers), the centroid of the leaves' end
#: points (2) or every leaf's end point (2 per leaf, in the scenario's leaf order).
MEASURES = ("first-leaf", "centroid", "leaves")


def measure_ranges(objective: Objective, measures: str = "first-leaf") -> list[tuple[float, float]]:
    """The range of each measure: the board, once per point."""
    points = objective.leaves if measures == "leaves" else 1
    return [(0.0, objective.scenario.width), (0.0, objective.scenario.height)] * points


def evaluate(objective: Objective, solutions: np.ndarray, measures: str = "first-leaf") -> tuple[np.ndarray, np.ndarray]:
    """``(objectives (n,), measures (n, m))`` of ``solutions`` (n, dof) in degrees; counts ``n`` evaluations."""
    if measures not in MEASURES:
        raise ConfigError(f"measures: must be one of {', '.join(MEASURES)}, not {measures!r}")
    x = np.asarray(solutions, dtype=np.float64)
    objectives = -objective.penalised(x)
    leaves = objective.leaf_positions(x)
    if measures == "first-leaf":
        m = leaves[:, 0, :]
    elif measures == "centroid":
        m = leaves.mean(axis=1)
    else:
        m = leaves.reshape(len(x), -1)
    return objectives, m

"""treeik's problem for any optimiser: ``Objective(scenario)`` scores a batch of poses ``(n, dof)`` in one
call into the core and returns ``(scores, violations)``, with the joint bounds, a ``solved(x, tol)``
check and a count of every evaluation. The adapters in ``treeik.adapters`` (pycma, nevergrad, pymoo,
pyribs-style batch scoring) are thin layers over it; docs/extending.md walks through them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from treeik._core import ConfigError, PoseError, Scenario

#: The tolerances the standard report counts success at (largest leaf distance, no violations).
TOLERANCES = (1e-3, 1e-6, 1e-9)


class Objective:
    """Vectorised scoring of poses of ``scenario``, counting every pose it scores.

    ``objective(x)`` takes joint angles in degrees, ``(n, dof)`` (or one pose ``(dof,)``), and returns
    ``(scores, violations)``: the score (``"squared"``: sum of squared leaf distances, the default;
    ``"linear"``: sum of distances) and the number of violations (edges crossing obstacles or walls, angles
    outside their joint's limits; 0 means feasible) of each pose. ``bounds`` are the joint limits (a free
    joint spans its full turn and wraps). The objective remembers the best feasible pose it has scored and,
    for each of ``tolerances``, the evaluation count and seconds (since construction or ``restart_clock``)
    at which it first scored a feasible pose with every leaf within that distance of its target
    (``reached``). ``solved`` and the other checks do not count as evaluations.
    """

    def __init__(
        self,
        scenario: Scenario | str | Path,
        *,
        objective: str = "squared",
        walls: bool = True,
        tolerances: Sequence[float] = TOLERANCES,
    ) -> None:
        if not isinstance(scenario, Scenario):
            from treeik.bundled import load_scenario

            scenario = load_scenario(scenario)
        if objective not in ("squared", "linear"):
            raise ConfigError(f"objective: must be 'squared' or 'linear', not {objective!r}")
        tols = sorted((float(t) for t in tolerances), reverse=True)
        if any(not (math.isfinite(t) and t > 0) for t in tols):
            raise ConfigError(f"tolerances: must be positive numbers, got {list(tolerances)!r}")
        self.scenario = scenario
        self.objective = objective
        self.walls = walls
        self.tolerances = tuple(tols)
        edges = scenario.edges
        #: Lower and upper joint limits, degrees (a free joint's full turn).
        self.lower = np.array([e.min for e in edges], dtype=np.float64)
        self.upper = np.array([e.max for e in edges], dtype=np.float64)
        #: Which joints are free (their angle wraps modulo 360).
        self.free = np.array([e.free for e in edges], dtype=bool)
        self.leaves = len(scenario.leaves)
        diagonal2 = scenario.width**2 + scenario.height**2
        #: The penalty per violation of ``penalised``: more than any feasible pose's score.
        self.penalty = self.leaves * (diagonal2 if objective == "squared" else math.sqrt(diagonal2))
        self.evaluations = 0
        self.best_score = math.inf
        self.best_angles: np.ndarray | None = None
        self.reached: dict[float, tuple[int, float]] = {}
        self._t0 = time.perf_counter()
        self._fk: _Kinematics | None = None

    @property
    def dof(self) -> int:
        """Number of variables: one joint angle per edge."""
        return self.scenario.dof

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` joint limits in degrees, one per edge."""
        return self.lower.copy(), self.upper.copy()

    def restart_clock(self) -> None:
        """Measure ``reached`` seconds from now."""
        self._t0 = time.perf_counter()

    def _poses(self, x: Any) -> np.ndarray:
        a = np.asarray(x, dtype=np.float64)
        if a.ndim == 1:
            a = a.reshape(1, -1)
        if a.ndim != 2 or a.shape[1] != self.dof:
            raise PoseError(f"poses must be an array (n, {self.dof}) of joint angles, got shape {np.shape(x)}")
        return np.ascontiguousarray(a)

    def __call__(self, x: Any) -> tuple[np.ndarray, np.ndarray]:
        """Scores and violation counts of the poses ``x`` (n, dof); counts ``n`` evaluations."""
        a = self._poses(x)
        scores, violations = self.scenario.evaluate_many(a, objective=self.objective, walls=self.walls)
        scores, violations = np.asarray(scores), np.asarray(violations)
        before = self.evaluations
        self.evaluations += len(a)
        self._watch(a, scores, violations, before)
        return scores, violations

    def penalised(self, x: Any) -> np.ndarray:
        """``score + penalty * violations`` of the poses ``x``: any feasible pose beats any infeasible one."""
        scores, violations = self(x)
        return scores + self.penalty * violations.astype(np.float64)

    def _watch(self, a: np.ndarray, scores: np.ndarray, violations: np.ndarray, before: int) -> None:
        feasible = violations == 0
        if not feasible.any():
            return
        masked = np.where(feasible, scores, np.inf)
        i = int(np.argmin(masked))
        if scores[i] < self.best_score:
            self.best_score, self.best_angles = float(scores[i]), a[i].copy()
        missing = [t for t in self.tolerances if t not in self.reached]
        if not missing:
            return
        loosest = missing[0]
        bound = self.leaves * loosest**2 if self.objective == "squared" else self.leaves * loosest
        # A score within the bound is necessary for every leaf within the tolerance; check those few exactly.
        for j in np.flatnonzero(masked <= bound):
            d = self.max_distance(a[j])
            for t in missing:
                if t not in self.reached and d <= t:
                    self.reached[t] = (before + int(j) + 1, time.perf_counter() - self._t0)

    def max_distance(self, angles: Any) -> float:
        """The largest leaf distance of one pose (not counted as an evaluation)."""
        return float(self.scenario.evaluate(np.asarray(angles, dtype=np.float64), walls=self.walls).max_distance)

    def solved(self, x: Any, tol: float = 1e-6) -> np.ndarray | bool:
        """Whether each pose of ``x`` is feasible with every leaf within ``tol`` of its target (one bool for
        one pose ``(dof,)``). Not counted as evaluations."""
        a = self._poses(x)
        out = np.zeros(len(a), dtype=bool)
        for i, pose in enumerate(a):
            ev = self.scenario.evaluate(pose, walls=self.walls)
            out[i] = ev.feasible and ev.max_distance <= tol
        return bool(out[0]) if np.ndim(x) == 1 else out

    def clip(self, x: Any) -> np.ndarray:
        """Angles brought inside the limits: free joints wrap to [lower, lower + 360), limited ones are clamped."""
        a = np.asarray(x, dtype=np.float64)
        wrapped = self.lower + np.mod(a - self.lower, 360.0)
        return np.where(self.free, wrapped, np.clip(a, self.lower, self.upper))

    def random(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` poses drawn uniformly within the limits (from ``rng``: reproducible from its seed)."""
        return rng.uniform(self.lower, self.upper, size=(n, self.dof))

    def decode(self, u: Any) -> np.ndarray:
        """Angles of points ``u`` of the unit cube [0, 1]^dof (linear onto each joint's range).

        Outside [0, 1] a free joint's coordinate wraps around (its range is a circle) and a limited one's is
        reflected at the bounds, so an unbounded optimiser (pycma) needs no bound handler.
        """
        u = np.asarray(u, dtype=np.float64)
        y = np.mod(u, 2.0)
        y = np.where(y > 1.0, 2.0 - y, y)
        y = np.where(self.free, np.mod(u, 1.0), y)
        return self.lower + y * np.where(self.free, 360.0, self.upper - self.lower)

    def encode(self, x: Any) -> np.ndarray:
        """The unit-cube point of angles ``x`` (the inverse of ``decode`` inside the limits)."""
        a = self.clip(x)
        return (a - self.lower) / np.where(self.free, 360.0, self.upper - self.lower)

    def leaf_positions(self, x: Any) -> np.ndarray:
        """Leaf end points ``(n, leaves, 2)`` of the poses ``x`` by forward kinematics in numpy (for measures
        such as a quality-diversity archive's; not counted as evaluations)."""
        if self._fk is None:
            self._fk = _Kinematics(self.scenario)
        return self._fk.leaf_positions(self._poses(x))


class _Kinematics:
    """Forward kinematics over a batch of poses in numpy, one depth level of the tree at a time."""

    def __init__(self, scenario: Scenario) -> None:
        paths = scenario.paths
        index = {p: i for i, p in enumerate(paths)}
        self.lengths = np.array([e.length for e in scenario.edges], dtype=np.float64)
        self.parent = np.array([index.get(p[:-1], -1) for p in paths])
        depth = np.array([len(p) for p in paths])
        self.levels = [np.flatnonzero(depth == d) for d in range(1, int(depth.max()) + 1)]
        self.start = np.asarray(scenario.start, dtype=np.float64)
        self.leaf_index = np.array([index[p] for p in scenario.leaves])

    def leaf_positions(self, a: np.ndarray) -> np.ndarray:
        n, e = a.shape
        direction = np.empty((n, e))
        end = np.empty((n, e, 2))
        for level in self.levels:
            parents = self.parent[level]
            root = parents < 0
            d = a[:, level] + np.where(root, 0.0, direction[:, np.maximum(parents, 0)])
            direction[:, level] = d
            base = np.where(root[None, :, None], self.start, end[:, np.maximum(parents, 0)])
            r = np.radians(d)
            end[:, level, 0] = base[..., 0] + self.lengths[level] * np.sin(r)
            end[:, level, 1] = base[..., 1] + self.lengths[level] * np.cos(r)
        return end[:, self.leaf_index]

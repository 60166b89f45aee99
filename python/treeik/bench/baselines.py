"""Generic black-box baselines on treeik's problem: CMA-ES (pycma) and scipy's differential evolution.

Both minimise the same penalised objective over angles encoded in [0, 1]^E:
coordinate i maps linearly onto joint i's range [min, max] (a free joint's
range is [0, 360)). The objective is the squared score plus a penalty per
violation large enough that every feasible pose beats every infeasible one.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from treeik._core import Scenario

#: A run succeeds when every leaf is within this distance of its target with no violations.
TARGET_DISTANCE = 1e-6


class _Stop(Exception):
    """Raised inside the objective to end an optimiser's run (solved, budget or time spent)."""


@dataclass
class Outcome:
    """How one run of one solver on one scenario ended."""

    solved: bool
    seconds: float  # to success, else the whole run
    evaluations: int  # to success, else the whole run
    best_score: float | None  # squared score of the best feasible pose found, None if none was feasible
    best_max_distance: float | None  # its largest leaf distance
    note: str = ""


class PenalisedObjective:
    """The baselines' objective on encoded angles, counting evaluations and watching for success.

    ``f(x) = squared score + penalty * violations`` with ``penalty`` = (number of
    leaves) x (board diagonal)^2, more than any feasible pose's squared score.
    Calling it with a batch (N, E) evaluates at most the rows left in the budget;
    it raises ``_Stop`` once a pose succeeds, the budget is spent or the deadline
    has passed, after recording the best feasible pose.
    """

    def __init__(self, scenario: Scenario, budget: int, deadline: float = math.inf) -> None:
        self.scenario = scenario
        self.budget = int(budget)
        self.deadline = deadline
        edges = scenario.edges
        self.lo = np.array([0.0 if e.free else e.min for e in edges])
        self.span = np.array([360.0 if e.free else e.max - e.min for e in edges])
        self.free = np.array([e.free for e in edges])
        self.leaves = len(scenario.leaves)
        self.penalty = self.leaves * (scenario.width**2 + scenario.height**2)
        self.evaluations = 0
        self.solved_at: tuple[float, int] | None = None  # (seconds, evaluations) of the first success
        self.best_sq = math.inf
        self.best_angles: np.ndarray | None = None
        self.t0 = time.perf_counter()

    def angles(self, x: np.ndarray) -> np.ndarray:
        """Joint angles (degrees) of encoded points ``x`` (..., E).

        Inside [0, 1] the map is linear. Outside, a free joint's coordinate wraps
        around (its range is a circle) and a limited joint's is reflected at the
        bounds, so an unbounded optimiser can be used without a bound handler.
        """
        x = np.asarray(x, dtype=float)
        y = np.mod(x, 2.0)
        y = np.where(y > 1.0, 2.0 - y, y)
        y = np.where(self.free, np.mod(x, 1.0), y)
        a = self.lo + y * self.span
        return np.where(self.free, np.mod(a, 360.0), a)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Penalised values of the rows of ``x`` (N, E)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if time.perf_counter() > self.deadline or self.evaluations >= self.budget:
            raise _Stop
        x = x[: self.budget - self.evaluations]
        a = self.angles(x)
        scores, violations = self.scenario.evaluate_many(a, objective="squared")
        self.evaluations += len(a)
        feasible = violations == 0
        if feasible.any():
            i = int(np.argmin(np.where(feasible, scores, np.inf)))
            if scores[i] < self.best_sq:
                self.best_sq = float(scores[i])
                self.best_angles = a[i].copy()
            # sum of squares <= leaves * t^2 is necessary for max distance <= t: check those few exactly
            for j in np.flatnonzero(feasible & (scores <= self.leaves * TARGET_DISTANCE**2)):
                if self.scenario.evaluate(a[j].tolist()).max_distance <= TARGET_DISTANCE:
                    self.best_sq, self.best_angles = float(scores[j]), a[j].copy()
                    self.solved_at = (time.perf_counter() - self.t0, self.evaluations - len(a) + int(j) + 1)
                    raise _Stop
        if self.evaluations >= self.budget:
            raise _Stop
        return scores + self.penalty * violations.astype(float)

    def outcome(self, note: str = "") -> Outcome:
        """The run's outcome so far."""
        best_score = best_max = None
        if self.best_angles is not None:
            ev = self.scenario.evaluate(self.best_angles.tolist(), objective="squared")
            best_score, best_max = float(ev.score), float(ev.max_distance)
        if self.solved_at is not None:
            return Outcome(True, self.solved_at[0], self.solved_at[1], best_score, best_max, note)
        return Outcome(False, time.perf_counter() - self.t0, self.evaluations, best_score, best_max, note)


def cma_es(scenario: Scenario, seed: int, budget: int, max_seconds: float = math.inf) -> Outcome:
    """CMA-ES (pycma) with IPOP restarts (population doubled at each restart) until success or budget.

    Each restart starts from a uniformly random point of [0, 1]^E with step size
    0.3 (a third of every joint's range). pycma runs unbounded: the objective wraps free joints and reflects
    limited ones at their bounds (pycma's own bound handler costs more time per
    sample than the pose evaluation). The tolerances on function value are lowered
    (1e-14) so that a run can descend to the 1e-12 squared score of an exact pose.
    """
    import cma

    obj = PenalisedObjective(scenario, budget, time.perf_counter() + max_seconds)
    rng = np.random.Generator(np.random.PCG64(seed))
    dim = scenario.dof
    popsize = 4 + int(3 * math.log(dim))
    restarts = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycma warns on restarts, flat fitness and the like
        try:
            while True:
                opts = {
                    "popsize": popsize,
                    "seed": int(rng.integers(1, 2**31 - 1)),
                    "verbose": -9,
                    "tolfun": 1e-14,
                    "tolfunhist": 1e-14,
                    "tolx": 1e-10,
                    "maxfevals": budget,
                }
                es = cma.CMAEvolutionStrategy(rng.random(dim).tolist(), 0.3, opts)
                while not es.stop():
                    xs = es.ask()
                    values = obj(np.asarray(xs))
                    es.tell(xs, values.tolist())
                restarts += 1
                popsize *= 2
        except _Stop:
            pass
    return obj.outcome(f"{restarts} restarts")


def differential_evolution(scenario: Scenario, seed: int, budget: int, max_seconds: float = math.inf) -> Outcome:
    """scipy's differential evolution (best1bin, vectorised, no polishing), restarted when it converges.

    The population is 15 x E for up to 20 edges, else about 300 (at least 2 x E).
    """
    from scipy.optimize import differential_evolution as de

    obj = PenalisedObjective(scenario, budget, time.perf_counter() + max_seconds)
    rng = np.random.Generator(np.random.PCG64(seed))
    dim = scenario.dof
    popsize = 15 if dim <= 20 else max(2, 300 // dim)
    restarts = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            while True:
                de(
                    lambda x: obj(x.T),
                    [(0.0, 1.0)] * dim,
                    popsize=popsize,
                    maxiter=10**9,
                    tol=1e-10,
                    atol=0.0,
                    polish=False,
                    vectorized=True,
                    updating="deferred",
                    rng=np.random.Generator(np.random.PCG64(int(rng.integers(2**63)))),
                )
                restarts += 1
        except _Stop:
            pass
    return obj.outcome(f"{restarts} restarts")

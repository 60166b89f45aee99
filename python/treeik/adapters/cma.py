"""pycma's ask/tell on a treeik objective: CMA-ES searches the unit cube, ``Objective.decode`` maps a point
onto the joint ranges (free joints wrap, limited ones reflect, so no bound handler is needed) and the value
told is the penalised score (any feasible pose beats any infeasible one).

    es = cma.CMAEvolutionStrategy(*start(objective, seed=1))
    while not es.stop():
        xs = es.ask()
        es.tell(xs, values(objective, xs))
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from treeik.adapters import need
from treeik.objective import Objective

#: Step size in the unit cube: a third of every joint's range.
SIGMA0 = 0.3


def options(objective: Objective, seed: int, popsize: int | None = None, budget: int | None = None) -> dict[str, Any]:
    """pycma options for a run on ``objective``: seeded, quiet, tolerances low enough to descend to an
    exact pose's squared score (about 1e-20), at most ``budget`` evaluations."""
    opts: dict[str, Any] = {
        "seed": int(seed) % (2**31 - 1) + 1,
        "verbose": -9,
        "tolfun": 1e-14,
        "tolfunhist": 1e-14,
        "tolx": 1e-12,
        "popsize": popsize or 4 + int(3 * math.log(objective.dof)),
    }
    if budget is not None:
        opts["maxfevals"] = int(budget)
    return opts


def start(
    objective: Objective, seed: int, popsize: int | None = None, budget: int | None = None
) -> tuple[list[float], float, dict[str, Any]]:
    """``(x0, sigma0, options)`` for ``cma.CMAEvolutionStrategy``: a random start in the unit cube drawn
    from ``seed``."""
    rng = np.random.default_rng(seed)
    return rng.random(objective.dof).tolist(), SIGMA0, options(objective, seed, popsize, budget)


def values(objective: Objective, xs: Any) -> list[float]:
    """The penalised scores of pycma's points ``xs`` (a list of unit-cube vectors), for ``es.tell``."""
    return objective.penalised(objective.decode(np.asarray(xs))).tolist()


def minimize(objective: Objective, *, seed: int = 1, budget: int = 10_000) -> np.ndarray | None:
    """CMA-ES with IPOP restarts (the population doubles at each restart) until ``budget`` evaluations or
    a pose within the objective's tightest tolerance; returns the best feasible pose (angles) or None."""
    cma = need("cma", "cma")
    rng = np.random.default_rng(seed)
    popsize = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycma warns on restarts, flat fitness and the like
        while objective.evaluations < budget and objective.tolerances[-1] not in objective.reached:
            x0, sigma0, opts = start(objective, int(rng.integers(2**31 - 1)), popsize, budget - objective.evaluations)
            es = cma.CMAEvolutionStrategy(x0, sigma0, opts)
            while not es.stop() and objective.tolerances[-1] not in objective.reached:
                xs = es.ask()
                es.tell(xs, values(objective, xs))
            popsize = 2 * es.popsize
    return objective.best_angles

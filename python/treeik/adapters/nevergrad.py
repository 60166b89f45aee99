"""nevergrad on a treeik objective: a bounded ``ng.p.Array`` of joint angles (degrees, within the joint
limits) and an optimiser from nevergrad's registry. Violations are passed either as nevergrad's constraint
violation (``constraints="violation"``: ``tell(candidate, score, constraint_violation=[v])``,
so nevergrad handles feasibility itself) or folded into the loss (``"penalty"``, the default: the penalised score, any
feasible pose better than any infeasible one)."""

from __future__ import annotations

from typing import Any

import numpy as np

from treeik._core import ConfigError
from treeik.adapters import need
from treeik.objective import Objective

#: How violations reach nevergrad.
CONSTRAINTS = ("violation", "penalty")


def parametrization(objective: Objective, seed: int) -> Any:
    """A bounded array of ``objective.dof`` joint angles, starting at the middle of the limits, seeded."""
    ng = need("nevergrad", "nevergrad")
    lower, upper = objective.bounds
    param = ng.p.Array(init=(lower + upper) / 2, lower=lower, upper=upper)
    param.random_state = np.random.RandomState(seed % 2**32)
    return param


def optimizer(objective: Objective, name: str = "NGOpt", *, budget: int, seed: int = 1, batch: int = 1) -> Any:
    """nevergrad's optimiser ``name`` on ``objective`` (``num_workers=batch`` candidates asked at once)."""
    ng = need("nevergrad", "nevergrad")
    try:
        cls = ng.optimizers.registry[name]
    except KeyError:
        raise ConfigError(f"nevergrad has no optimiser {name!r} (e.g. NGOpt, CMA, DE, TwoPointsDE, PSO, OnePlusOne)") from None
    return cls(parametrization=parametrization(objective, seed), budget=int(budget), num_workers=int(batch))


def minimize(
    objective: Objective,
    name: str = "NGOpt",
    *,
    budget: int = 10_000,
    seed: int = 1,
    batch: int = 1,
    constraints: str = "penalty",
) -> np.ndarray | None:
    """Run nevergrad's ``name`` for ``budget`` evaluations (or until the objective's tightest tolerance is
    reached), ``batch`` candidates scored per call; returns the best feasible pose or None."""
    if constraints not in CONSTRAINTS:
        raise ConfigError(f"constraints: must be one of {', '.join(CONSTRAINTS)}, not {constraints!r}")
    opt = optimizer(objective, name, budget=budget, seed=seed, batch=batch)
    while objective.evaluations < budget and objective.tolerances[-1] not in objective.reached:
        cands = [opt.ask() for _ in range(min(batch, budget - objective.evaluations))]
        x = np.array([c.value for c in cands])
        scores, violations = objective(x)
        for c, s, v in zip(cands, scores, violations, strict=True):
            if constraints == "violation":
                opt.tell(c, float(s), constraint_violation=[float(v)])
            else:
                opt.tell(c, float(s) + objective.penalty * float(v))
    return objective.best_angles

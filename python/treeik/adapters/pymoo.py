"""pymoo on a treeik objective: a vectorised ``Problem`` (one objective, the score; one inequality
constraint ``G = violations <= 0``) within the joint limits, and a few of pymoo's single-objective
algorithms by name."""

from __future__ import annotations

from typing import Any

import numpy as np

from treeik._core import ConfigError
from treeik.adapters import need
from treeik.objective import Objective

#: Algorithms ``algorithm()`` knows by name: pymoo module and class.
ALGORITHMS = {
    "DE": ("pymoo.algorithms.soo.nonconvex.de", "DE"),
    "GA": ("pymoo.algorithms.soo.nonconvex.ga", "GA"),
    "PSO": ("pymoo.algorithms.soo.nonconvex.pso", "PSO"),
}


def problem(objective: Objective) -> Any:
    """A pymoo ``Problem`` scoring whole populations through ``objective``; violations are the constraint."""
    core = need("pymoo.core.problem", "pymoo")
    lower, upper = objective.bounds

    class TreeikProblem(core.Problem):  # type: ignore[misc, name-defined]
        """treeik's objective for pymoo: F = score, G = violations (feasible when G <= 0)."""

        def __init__(self) -> None:
            super().__init__(n_var=objective.dof, n_obj=1, n_ieq_constr=1, xl=lower, xu=upper)

        def _evaluate(self, x: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            scores, violations = objective(x)
            out["F"] = scores.reshape(-1, 1)
            out["G"] = violations.astype(np.float64).reshape(-1, 1)

    return TreeikProblem()


def algorithm(name: str = "DE", pop_size: int | None = None) -> Any:
    """pymoo's algorithm ``name`` (``ALGORITHMS``) with ``pop_size`` (default: pymoo's)."""
    try:
        module, cls = ALGORITHMS[name]
    except KeyError:
        raise ConfigError(f"pymoo algorithm {name!r} is not known here; choose from {', '.join(ALGORITHMS)}") from None
    algo = getattr(need(module, "pymoo"), cls)
    return algo() if pop_size is None else algo(pop_size=pop_size)


def minimize(
    objective: Objective, name: str = "DE", *, budget: int = 10_000, seed: int = 1, pop_size: int | None = None
) -> np.ndarray | None:
    """Run pymoo's ``name`` for ``budget`` evaluations; returns the best feasible pose or None."""
    optimize = need("pymoo.optimize", "pymoo")
    optimize.minimize(
        problem(objective), algorithm(name, pop_size), ("n_evals", int(budget)), seed=int(seed) % 2**32, verbose=False
    )
    return objective.best_angles

"""pymoo's differential evolution on a suite instance: a vectorised ``Problem`` with the score as
its objective and the violations as an inequality constraint (``G = violations <= 0``).

    pip install '.[pymoo]'
    python examples/pymoo_de.py [INSTANCE]           # default full-d2-001

pymoo handles the constraint itself (a feasible pose beats an infeasible one, and infeasible ones
compare by their violation); the whole population is scored in one call into treeik's core.
docs/extending.md walks through it.
"""

from __future__ import annotations

import sys

import treeik
from pymoo.algorithms.soo.nonconvex.de import DE
from pymoo.optimize import minimize
from treeik.adapters import pymoo as treeik_pymoo
from treeik.suite import load_instance

name = sys.argv[1] if len(sys.argv) > 1 else "full-d2-001"
objective = treeik.Objective(load_instance(name))

result = minimize(treeik_pymoo.problem(objective), DE(pop_size=40), ("n_evals", 40_000), seed=1, verbose=False)

print(f"{name}: {objective.dof} joint angles, {objective.evaluations} evaluations")
if result.X is None:
    print("no feasible pose found")
else:
    d = objective.max_distance(result.X)
    print(f"pymoo's best: squared score {float(result.F[0]):.3g}, violations {float(result.G[0]):g}, "
          f"largest leaf distance {d:.3g}")

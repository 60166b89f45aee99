"""nevergrad's NGOpt on a suite instance: a bounded array of joint angles (degrees, within the joint
limits), the score as the loss and the violations as nevergrad's constraint violation.

    pip install '.[nevergrad]'
    python examples/nevergrad_ngopt.py [INSTANCE]    # default full-d2-001

``tell(candidate, score, constraint_violation=[violations])`` lets nevergrad rank infeasible poses
itself; ``treeik.adapters.nevergrad.minimize(..., constraints="penalty")`` folds them into the loss
instead. docs/extending.md walks through it.
"""

from __future__ import annotations

import sys

import nevergrad as ng
import treeik
from treeik.adapters import nevergrad as treeik_ng
from treeik.suite import load_instance

name = sys.argv[1] if len(sys.argv) > 1 else "full-d2-001"
objective = treeik.Objective(load_instance(name))
budget = 10_000

optimizer = ng.optimizers.NGOpt(parametrization=treeik_ng.parametrization(objective, seed=1), budget=budget)
for _ in range(budget):
    candidate = optimizer.ask()
    scores, violations = objective(candidate.value)
    optimizer.tell(candidate, float(scores[0]), constraint_violation=[float(violations[0])])
    if 1e-6 in objective.reached:
        break

print(f"{name}: {objective.dof} joint angles, {objective.evaluations} evaluations ({optimizer.optim.name})")
if objective.best_angles is None:
    print("no feasible pose found")
else:
    d = objective.max_distance(objective.best_angles)
    print(f"best feasible squared score {objective.best_score:.3g}, largest leaf distance {d:.3g}")

"""nevergrad's NGOpt on a suite instance: a bounded array of joint angles (degrees, within the joint
limits), asked for in batches and scored in one call each, violations folded into the loss.

    pip install '.[nevergrad]'
    python examples/nevergrad_ngopt.py [INSTANCE]    # default full-d2-001

The loss told is the penalised score (``Objective.penalised``: any feasible pose beats any infeasible
one). To let nevergrad handle feasibility itself, tell the score and the violations apart:
``optimizer.tell(candidate, score, constraint_violation=[violations])``
(``treeik.adapters.nevergrad.minimize(..., constraints="violation")``). docs/extending.md walks through it.
"""

from __future__ import annotations

import sys
import warnings

import nevergrad as ng
import numpy as np
import treeik
from treeik.adapters import nevergrad as treeik_ng
from treeik.suite import load_instance

# NGOpt may pick pycma, whose ask/tell through nevergrad warns about "orphanated injected" solutions.
warnings.filterwarnings("ignore", message="orphanated injected solution")

name = sys.argv[1] if len(sys.argv) > 1 else "full-d2-001"
objective = treeik.Objective(load_instance(name))
budget, batch = 4_000, 8

optimizer = ng.optimizers.NGOpt(
    parametrization=treeik_ng.parametrization(objective, seed=1), budget=budget, num_workers=batch
)
while objective.evaluations < budget and 1e-6 not in objective.reached:
    candidates = [optimizer.ask() for _ in range(batch)]
    losses = objective.penalised(np.array([c.value for c in candidates]))
    for candidate, loss in zip(candidates, losses, strict=True):
        optimizer.tell(candidate, float(loss))

print(f"{name}: {objective.dof} joint angles, {objective.evaluations} evaluations")
if objective.best_angles is None:
    print("no feasible pose found")
else:
    d = objective.max_distance(objective.best_angles)
    print(f"best feasible squared score {objective.best_score:.3g}, largest leaf distance {d:.3g}")

"""CMA-ES (pycma) on a suite instance, through pycma's own ask/tell loop, with IPOP restarts.

    pip install '.[cma]'
    python examples/cma_asktell.py [INSTANCE]        # default full-d2-001

CMA-ES searches the unit cube; ``treeik.adapters.cma.values`` decodes each point onto the joint
ranges (free joints wrap, limited ones reflect) and returns the penalised score (any feasible pose
beats any infeasible one). The objective counts every evaluation and notes when it first saw a
feasible pose within each tolerance. docs/extending.md walks through it.
"""

from __future__ import annotations

import sys

import cma
import treeik
from treeik.adapters import cma as treeik_cma
from treeik.suite import load_instance

name = sys.argv[1] if len(sys.argv) > 1 else "full-d2-001"
objective = treeik.Objective(load_instance(name))

budget = 40_000

# pycma's ask/tell loop, restarted with a doubled population when it stops short (IPOP).
popsize, restart = None, 0
while objective.evaluations < budget and 1e-6 not in objective.reached:
    restart += 1
    left = budget - objective.evaluations
    es = cma.CMAEvolutionStrategy(*treeik_cma.start(objective, seed=restart, popsize=popsize, budget=left))
    while not es.stop() and 1e-6 not in objective.reached:
        xs = es.ask()
        es.tell(xs, treeik_cma.values(objective, xs))
    popsize = 2 * es.popsize

print(f"{name}: {objective.dof} joint angles, {objective.evaluations} evaluations, {restart} CMA-ES runs")
if objective.best_angles is None:
    print("no feasible pose found")
else:
    d = objective.max_distance(objective.best_angles)
    print(f"best feasible squared score {objective.best_score:.3g}, largest leaf distance {d:.3g}")

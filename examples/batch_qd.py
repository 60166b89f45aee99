"""Quality diversity on a suite instance with pyribs: MAP-Elites over where the limb's first leaf ends
up, scored in batches by ``treeik.adapters.qd.evaluate`` (objectives to maximise, measures).

    pip install '.[qd]'
    python examples/batch_qd.py [INSTANCE]           # default full-d2-001

Each iteration the scheduler asks for a batch of poses, one call scores them all (minus the penalised
score: any feasible pose beats any infeasible one) and returns the first leaf's end point as the two
measures; the archive keeps the best pose of each cell of the board. The same ``evaluate`` fits QDax's
scoring-function shape. docs/extending.md walks through it.
"""

from __future__ import annotations

import sys

import treeik
from ribs.archives import GridArchive
from ribs.emitters import GaussianEmitter
from ribs.schedulers import Scheduler
from treeik.adapters import qd
from treeik.suite import load_instance

name = sys.argv[1] if len(sys.argv) > 1 else "full-d2-001"
objective = treeik.Objective(load_instance(name))
lower, upper = objective.bounds

archive = GridArchive(
    solution_dim=objective.dof, dims=[20, 20], ranges=qd.measure_ranges(objective, "first-leaf"), seed=1
)
emitters = [
    GaussianEmitter(
        archive,
        sigma=10.0,
        x0=(lower + upper) / 2,
        bounds=list(zip(lower, upper, strict=True)),
        batch_size=64,
        seed=s,
    )
    for s in range(1, 5)
]
scheduler = Scheduler(archive, emitters)
for _ in range(150):
    solutions = scheduler.ask()
    objectives, measures = qd.evaluate(objective, objective.clip(solutions), "first-leaf")
    scheduler.tell(objectives, measures)

stats = archive.stats
print(f"{name}: {objective.dof} joint angles, {objective.evaluations} evaluations in batches of 256")
print(f"archive: {stats.num_elites} of {archive.cells} cells filled; best objective {stats.obj_max:.3g} "
      f"(minus the best penalised squared score)")
if objective.best_angles is not None:
    print(f"best feasible squared score {objective.best_score:.3g} "
          f"(largest leaf distance {objective.max_distance(objective.best_angles):.3g})")

"""A strategy written in Python: a (1+lambda) evolution strategy with restarts.

What it shows (docs/extending.md walks through it):
- a strategy is a class with ``start`` and ``next``; it proposes poses as a numpy array
  and scores them all in one call (``problem.evaluate``, the core's batch evaluation,
  which also counts every evaluation);
- randomness comes only from the ``rng`` it is given, so a run repeats from its seed;
- ``PythonEngine`` gives it the Engine's surface, so the same driver runs it that runs
  the built-in presets, and so does ``treeik solve --strategy examples/python_strategy.py:OnePlusLambda``.

Run it from a checkout:  python examples/python_strategy.py
"""

from __future__ import annotations

import numpy as np
from treeik.strategy import Population, Problem


class OnePlusLambda:
    """Keep one parent; each generation try ``children`` Gaussian mutations of it and keep the best
    of parent and children. The step size follows the 1/5 success rule; when it has shrunk to
    nothing without a solution, start again from a random pose."""

    def __init__(self, children: int = 16, sigma: float = 30.0, smallest: float = 1e-9) -> None:
        self.children = children
        self.sigma0 = sigma
        self.smallest = smallest
        self.sigma = sigma

    def start(self, problem: Problem, rng: np.random.Generator) -> Population:
        self.sigma = self.sigma0
        return problem.evaluate(problem.random(rng, 1))

    def next(self, problem: Problem, population: Population, rng: np.random.Generator) -> Population:
        parent = population.best(1)
        if self.sigma < self.smallest:  # converged without solving: restart
            self.sigma = self.sigma0
            return problem.evaluate(problem.random(rng, 1))
        steps = rng.normal(0.0, self.sigma, size=(self.children, problem.dof))
        children = problem.evaluate(problem.clip(parent.angles + steps))
        # a child beats its parent when it is feasible and the parent is not, or when it scores lower
        parent_ok, child_ok = parent.violations[0] == 0, children.violations == 0
        wins = np.mean((child_ok & ~parent_ok) | ((child_ok == parent_ok) & (children.scores < parent.scores[0])))
        self.sigma *= np.exp((wins - 0.2) / 0.8)  # the 1/5 rule: grow on success, shrink otherwise
        return (parent + children).best(1)


def main() -> None:
    import treeik
    from treeik.driver import Stop, run
    from treeik.strategy import PythonEngine

    name = "report-example"  # a bundled scenario; treeik.Scenario.load(path) reads any scenario file
    scenario = treeik.load_scenario(name)
    engine = PythonEngine(scenario, OnePlusLambda(), seed=1)
    outcome = run(engine, Stop(max_generations=20_000, target_distance=1e-6))
    best = engine.best
    print(
        f"{name}: {engine.name}, seed {engine.seed}: {outcome.reason} after {engine.generation} generations, "
        f"{engine.evaluations} evaluations; score {best.score:.3g}, {best.violations} violations, "
        f"max leaf distance {best.max_distance:.3g}"
    )
    print("angles:", " ".join(f"{p}={a:.4f}" for p, a in zip(scenario.paths, best.angles, strict=True)))


if __name__ == "__main__":
    main()

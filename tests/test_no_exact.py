"""Scenarios with no exact pose (issue 11): the `fast` preset's relaxed and split constructions.

Generated trees with `--unreachable` come with the pose they were made from (feasible, so an
upper bound of the best score) and a lower bound in their header. The solver must beat the
generator's pose within a few generations, never claim an exact pose, and stay reproducible by
seed whatever the thread count. Budgets are in generations, not seconds, so the figures do not
depend on the machine (docs/performance.md measures the time to the best score).
"""

from __future__ import annotations

import re

import pytest
import treeik
from treeik.generate import generate


def unreachable(depth: int, tree: int) -> tuple[treeik.Scenario, float, float]:
    """A generated tree with no exact pose, its generator's pose score and the header's lower bound."""
    text, pose = generate("depth", depth, obstacles=10 * depth, seed=tree, unreachable=0.2, scenario_name=f"d{depth}-t{tree}")
    assert pose is not None
    bound = float(re.search(r"linear score of at least ([0-9]+(?:\.[0-9]+)?)", text).group(1))  # type: ignore[union-attr]
    return treeik.Scenario.parse(text, f"d{depth}-t{tree}"), pose["score"], bound


@pytest.mark.parametrize("depth", [5, 6, 7])
@pytest.mark.parametrize("tree", [1, 2, 3])
def test_fast_beats_the_generators_pose_within_40_generations(depth: int, tree: int) -> None:
    sc, generator_pose, bound = unreachable(depth, tree)
    engine = treeik.Engine(sc, preset="fast", seed=1, objective="linear", threads=1)
    engine.step(40)
    best = engine.best_feasible
    assert best is not None
    # Before the relaxed constructions, 8 of these 9 runs ended above the generator's pose.
    assert bound <= best.score < generator_pose
    assert not engine.solved()


def test_the_unreachable_leaves_are_the_only_ones_far_off() -> None:
    # The generator moved 3 targets (2 siblings apart, 1 beyond its reach): every other leaf of
    # the best pose found should touch its target, as the best pose does.
    sc, _, _ = unreachable(7, 1)
    engine = treeik.Engine(sc, preset="fast", seed=1, objective="linear", threads=1)
    engine.step(5)
    doc = engine.solution()
    far = [leaf["path"] for leaf in doc["leaves"] if leaf["distance"] > 1e-3]
    assert 1 <= len(far) <= 4, far


@pytest.mark.parametrize("objective", ["linear", "squared"])
def test_no_exact_runs_do_not_depend_on_the_thread_count(objective: str) -> None:
    sc, _, _ = unreachable(6, 1)
    runs = []
    for threads in (1, 3):
        engine = treeik.Engine(sc, preset="fast", seed=5, objective=objective, threads=threads)
        engine.step(30)
        pop = engine.population
        runs.append((engine.evaluations, pop.angles.tolist(), pop.scores.tolist()))
    assert runs[0] == runs[1]

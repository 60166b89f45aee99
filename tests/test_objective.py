"""treeik.Objective: the vectorised problem every adapter wraps, and the adapters themselves (pycma,
nevergrad, pymoo, pyribs-style batch scoring), each on a small suite instance."""

from __future__ import annotations

import math

import numpy as np
import pytest
import treeik
from treeik._core import ConfigError, PoseError
from treeik.adapters import cma as treeik_cma
from treeik.adapters import need, qd
from treeik.adapters import nevergrad as treeik_ng
from treeik.adapters import pymoo as treeik_pymoo
from treeik.suite import load_instance


@pytest.fixture(scope="module")
def scenario() -> treeik.Scenario:
    return load_instance("full-d2-001")


@pytest.fixture
def objective(scenario: treeik.Scenario) -> treeik.Objective:
    return treeik.Objective(scenario)


def test_scores_equal_the_cores_one_pose_evaluation(objective: treeik.Objective, scenario: treeik.Scenario) -> None:
    x = objective.random(np.random.default_rng(1), 50)
    scores, violations = objective(x)
    assert scores.shape == violations.shape == (50,)
    for pose, s, v in zip(x, scores, violations, strict=True):
        ev = scenario.evaluate(pose, objective="squared")
        assert (s, v) == (ev.score, ev.violations)
    assert objective.evaluations == 50
    one_score, _ = objective(x[0])
    assert one_score.shape == (1,) and objective.evaluations == 51


def test_bad_shapes_are_refused(objective: treeik.Objective) -> None:
    with pytest.raises(PoseError, match=r"\(n, 6\)"):
        objective(np.zeros((3, 5)))
    with pytest.raises(ConfigError, match="objective"):
        treeik.Objective(objective.scenario, objective="cubic")
    with pytest.raises(ConfigError, match="tolerances"):
        treeik.Objective(objective.scenario, tolerances=[1e-3, -1.0])
    assert objective.evaluations == 0


def test_solved_and_reached_agree_with_the_reference_pose(scenario: treeik.Scenario) -> None:
    _, doc = load_instance_reference("full-d2-001")
    exact = np.array([e["angle"] for e in doc["edges"]])
    objective = treeik.Objective(scenario)
    x = np.vstack([objective.random(np.random.default_rng(2), 9), exact])
    assert objective.solved(exact, 1e-9) is True
    assert list(objective.solved(x, 1e-9)) == [False] * 9 + [True]
    assert objective.evaluations == 0  # checks are not evaluations
    objective(x)
    # The exact pose is the 10th pose scored: every tolerance was first reached there.
    assert {t: e for t, (e, _) in objective.reached.items()} == {t: 10 for t in objective.tolerances}
    assert objective.best_score == scenario.evaluate(exact, objective="squared").score
    np.testing.assert_array_equal(objective.best_angles, exact)


def load_instance_reference(name: str) -> tuple[treeik.Scenario, dict]:
    from treeik.suite import find_instance

    inst = find_instance(name)
    return inst.cls.scenario(inst.seed)


def test_penalty_puts_every_feasible_pose_first(objective: treeik.Objective) -> None:
    x = objective.random(np.random.default_rng(3), 400)
    scores, violations = objective(x)
    penalised = objective.penalised(x)
    assert (violations == 0).any() and (violations > 0).any()
    assert penalised[violations == 0].max() < penalised[violations > 0].min()


def test_the_unit_cube_maps_onto_the_limits() -> None:
    objective = treeik.Objective(load_instance("limited-d4-001"))
    lower, upper = objective.bounds
    assert not objective.free.all()
    u = np.random.default_rng(4).uniform(-3.0, 4.0, size=(200, objective.dof))
    a = objective.decode(u)
    assert ((a >= lower - 1e-12) & (a <= upper + 1e-12)).all()
    inside = np.random.default_rng(5).uniform(0.0, 1.0, size=(50, objective.dof))
    np.testing.assert_allclose(objective.encode(objective.decode(inside)), inside, atol=1e-12)
    np.testing.assert_array_equal(objective.clip(a), a)


def test_leaf_positions_are_the_cores_kinematics(objective: treeik.Objective, scenario: treeik.Scenario) -> None:
    x = objective.random(np.random.default_rng(6), 20)
    leaves = objective.leaf_positions(x)
    assert leaves.shape == (20, len(scenario.leaves), 2)
    targets = np.asarray(scenario.targets)
    for pose, points in zip(x, leaves, strict=True):
        distances = np.hypot(*(points - targets).T)
        np.testing.assert_allclose(distances, scenario.evaluate(pose).leaf_distances, atol=1e-9)


def test_a_missing_optimiser_names_its_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib

    real = importlib.import_module

    def refuse(name: str, *args: object) -> object:
        if name.startswith("nevergrad"):
            raise ImportError(name)
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", refuse)
    with pytest.raises(ConfigError, match=r"pip install 'treeik\[nevergrad\]'"):
        need("nevergrad", "nevergrad")


# --- adapters -----------------------------------------------------------------------------------------------


def test_cma_ask_tell_is_reproducible_and_counts(scenario: treeik.Scenario) -> None:
    import cma

    runs = []
    for _ in range(2):
        objective = treeik.Objective(scenario)
        es = cma.CMAEvolutionStrategy(*treeik_cma.start(objective, seed=3, budget=600))
        told = 0
        while not es.stop():
            xs = es.ask()
            es.tell(xs, treeik_cma.values(objective, xs))
            told += len(xs)
        assert objective.evaluations == told <= 600 + es.popsize
        runs.append(objective.best_score)
    assert runs[0] == runs[1]


def test_cma_restarts_stop_at_the_budget(scenario: treeik.Scenario) -> None:
    objective = treeik.Objective(scenario)
    best = treeik_cma.minimize(objective, seed=1, budget=1500)
    assert objective.evaluations <= 1500 + 64
    if best is not None:
        assert scenario.evaluate(best, objective="squared").score == objective.best_score


@pytest.mark.parametrize("constraints", treeik_ng.CONSTRAINTS)
def test_nevergrad_with_either_constraint_handling(scenario: treeik.Scenario, constraints: str) -> None:
    results = []
    for _ in range(2):
        objective = treeik.Objective(scenario)
        treeik_ng.minimize(objective, "TwoPointsDE", budget=400, seed=2, batch=8, constraints=constraints)
        assert objective.evaluations == 400
        results.append(objective.best_score)
    assert results[0] == results[1]
    lower, upper = treeik.Objective(scenario).bounds
    param = treeik_ng.parametrization(treeik.Objective(scenario), seed=1)
    np.testing.assert_array_equal(param.bounds[0], lower)
    np.testing.assert_array_equal(param.bounds[1], upper)
    with pytest.raises(ConfigError, match="constraints"):
        treeik_ng.minimize(treeik.Objective(scenario), budget=10, constraints="ignore")
    with pytest.raises(ConfigError, match="no optimiser"):
        treeik_ng.optimizer(treeik.Objective(scenario), "NoSuchOptimizer", budget=10)


def test_pymoo_problem_has_violations_as_its_constraint(scenario: treeik.Scenario) -> None:
    objective = treeik.Objective(scenario)
    problem = treeik_pymoo.problem(objective)
    assert (problem.n_var, problem.n_obj, problem.n_ieq_constr) == (objective.dof, 1, 1)
    x = objective.random(np.random.default_rng(7), 30)
    out = problem.evaluate(x, return_as_dictionary=True)
    scores, violations = treeik.Objective(scenario)(x)
    np.testing.assert_array_equal(out["F"][:, 0], scores)
    np.testing.assert_array_equal(out["G"][:, 0], violations)
    results = []
    for _ in range(2):
        objective = treeik.Objective(scenario)
        treeik_pymoo.minimize(objective, "DE", budget=800, seed=4, pop_size=20)
        assert 0 < objective.evaluations <= 800 + 20
        results.append(objective.best_score)
    assert results[0] == results[1]
    with pytest.raises(ConfigError, match="choose from"):
        treeik_pymoo.algorithm("NSGA9")


def test_batch_scoring_gives_objectives_and_measures(objective: treeik.Objective) -> None:
    x = objective.random(np.random.default_rng(8), 40)
    objectives, measures = qd.evaluate(objective, x)
    assert objective.evaluations == 40
    np.testing.assert_array_equal(objectives, -treeik.Objective(objective.scenario).penalised(x))
    leaves = objective.leaf_positions(x)
    np.testing.assert_array_equal(measures, leaves[:, 0, :])
    np.testing.assert_array_equal(qd.evaluate(objective, x, "centroid")[1], leaves.mean(axis=1))
    assert qd.evaluate(objective, x, "leaves")[1].shape == (40, 2 * objective.leaves)
    assert len(qd.measure_ranges(objective, "leaves")) == 2 * objective.leaves
    with pytest.raises(ConfigError, match="measures"):
        qd.evaluate(objective, x, "colour")


def test_pyribs_map_elites_fills_its_archive(objective: treeik.Objective) -> None:
    from ribs.archives import GridArchive
    from ribs.emitters import GaussianEmitter
    from ribs.schedulers import Scheduler

    lower, upper = objective.bounds
    archive = GridArchive(solution_dim=objective.dof, dims=[8, 8], ranges=qd.measure_ranges(objective), seed=1)
    emitter = GaussianEmitter(
        archive, sigma=10.0, x0=(lower + upper) / 2, bounds=list(zip(lower, upper, strict=True)), batch_size=32, seed=1
    )
    scheduler = Scheduler(archive, [emitter])
    for _ in range(5):
        solutions = scheduler.ask()
        scheduler.tell(*qd.evaluate(objective, objective.clip(solutions)))
    assert objective.evaluations == 5 * 32
    assert archive.stats.num_elites > 1
    assert math.isfinite(archive.stats.obj_max)


@pytest.mark.parametrize("example", ["cma_asktell.py", "pymoo_de.py", "nevergrad_ngopt.py", "batch_qd.py"])
def test_examples_run_from_a_checkout_and_print_a_result(example: str) -> None:
    import re
    import subprocess
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / example
    done = subprocess.run([sys.executable, str(path), "chain-12-003"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    first, *rest = done.stdout.splitlines()
    m = re.match(r"chain-12-003: 12 joint angles, (\d+) evaluations", first)
    assert m and int(m.group(1)) > 0, done.stdout
    assert rest and ("squared score" in done.stdout or "no feasible pose" in done.stdout)

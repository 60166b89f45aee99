"""The solvers ``treeik bench --suite`` runs, named by a SPEC: a preset (``fast``, ``report``), a Python
strategy (``module:Class`` or ``file.py:Class``), an adapter with its algorithm (``cma``, ``pymoo:DE``,
``nevergrad:NGOpt``) or scipy's differential evolution (``scipy-de``).

Every solver runs one instance under the same protocol (TRAC-IK style): an evaluation budget and a time
limit, in-process, one thread, engine construction included; it stops early once a feasible pose has every
leaf within the tightest tolerance. What it reached and when is recorded per tolerance (``Result``), so
a failure's time is the whole run's.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from treeik._core import ConfigError, Scenario, TreeikError
from treeik.driver import Watcher
from treeik.objective import TOLERANCES, Objective

#: The adapters' SPEC prefixes and their extras (presets and strategies need none).
ADAPTERS = {"cma": "cma", "pymoo": "pymoo", "nevergrad": "nevergrad", "scipy-de": "bench"}


@dataclass
class Result:
    """How one run of a solver on one instance ended."""

    reached: dict[float, tuple[int, float]] = field(default_factory=dict)  # tolerance -> (evaluations, seconds)
    evaluations: int = 0
    seconds: float = 0.0
    best_score: float | None = None  # squared score of the best feasible pose, None if none was feasible
    best_max_distance: float | None = None
    note: str = ""


class _Stop(Exception):
    """Ends an adapter's run from inside the objective (budget, time or the tightest tolerance)."""


class _Budgeted(Objective):
    """An objective that ends the run (``_Stop``) at the budget, the deadline or the tightest tolerance."""

    def __init__(self, scenario: Scenario, budget: int, seconds: float) -> None:
        super().__init__(scenario)
        self.budget = budget
        self.deadline = time.perf_counter() + seconds

    def __call__(self, x: Any) -> tuple[np.ndarray, np.ndarray]:
        if self.evaluations >= self.budget or time.perf_counter() > self.deadline:
            raise _Stop
        a = np.asarray(x, dtype=np.float64)
        if a.ndim == 2 and len(a) > self.budget - self.evaluations:
            a = a[: self.budget - self.evaluations]
        out = super().__call__(a)
        if self.tolerances[-1] in self.reached:
            raise _Stop
        if a.ndim == 2 and len(a) < np.shape(x)[0]:
            raise _Stop  # the budget ran out inside this batch
        return out


def _finish(scenario: Scenario, angles: np.ndarray | None, result: Result) -> Result:
    if angles is not None:
        ev = scenario.evaluate(np.asarray(angles, dtype=np.float64), objective="squared")
        if ev.feasible:
            result.best_score, result.best_max_distance = float(ev.score), float(ev.max_distance)
    return result


def _adapter(run: Callable[[Objective, int], Any]) -> Callable[[Scenario, int, int, float], Result]:
    def solve(scenario: Scenario, seed: int, budget: int, seconds: float) -> Result:
        t0 = time.perf_counter()
        obj = _Budgeted(scenario, budget, seconds)
        note = ""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # optimisers warn on restarts, flat fitness and the like
            try:
                run(obj, seed)
            except _Stop:
                pass
        result = Result(dict(obj.reached), obj.evaluations, time.perf_counter() - t0, note=note)
        return _finish(scenario, obj.best_angles, result)

    return solve


def _scipy_de(obj: Objective, seed: int) -> None:
    from treeik.bench.baselines import de_runs

    for _ in de_runs(lambda u: obj.penalised(obj.decode(u)), obj.dof, seed):
        pass  # restarted when it converges, until the objective stops it


class _Reached(Watcher):
    """A run's watcher: when (evaluations, seconds since ``t0``) its best feasible pose first got within each
    tolerance, into ``reached``; cancels ``token`` once ``seconds`` have passed."""

    def __init__(self, reached: dict[float, tuple[int, float]], t0: float, seconds: float, token: Any) -> None:
        self.reached, self.t0, self.seconds, self.token = reached, t0, seconds, token

    def on_step(self, engine: Any, stats: Any) -> None:
        best = engine.best_feasible
        now = time.perf_counter() - self.t0
        if best is not None:
            for t in TOLERANCES:
                if t not in self.reached and best.max_distance <= t:
                    self.reached[t] = (int(engine.evaluations), now)
        if now >= self.seconds:
            self.token.cancel()


def _engine(make: Callable[[Scenario, int], Any]) -> Callable[[Scenario, int, int, float], Result]:
    def solve(scenario: Scenario, seed: int, budget: int, seconds: float) -> Result:
        from treeik._core import CancelToken
        from treeik.driver import Stop, run

        t0 = time.perf_counter()
        engine = make(scenario, seed)
        reached: dict[float, tuple[int, float]] = {}
        # The time limit is checked after every generation and ends the run through the cancel token (a
        # run overshoots by at most one generation, which its time includes). The driver's own time limit
        # would start a watchdog thread per run, which costs more than a whole small solve.
        token = CancelToken()
        if time.perf_counter() - t0 >= seconds:
            token.cancel()
        stop = Stop(max_evaluations=budget, target_distance=min(TOLERANCES))
        run(engine, stop, [_Reached(reached, t0, seconds, token)], cancel=token, started=t0)
        result = Result(reached, int(engine.evaluations), time.perf_counter() - t0, note=f"{engine.generation} generations")
        best = engine.best_feasible
        return _finish(scenario, None if best is None else np.asarray(best.angles), result)

    return solve


def solver(spec: str) -> Callable[[Scenario, int, int, float], Result]:
    """The solver named by ``spec``: ``(scenario, seed, budget, seconds) -> Result``; an unknown or
    unavailable one is refused (``ConfigError``) with the valid forms or the extra to install."""
    from treeik import schema

    name, _, algo = spec.partition(":")
    if spec in schema.preset_choices():
        from treeik.engine import Engine

        return _engine(lambda sc, seed: Engine(sc, preset=spec, seed=seed, threads=1))
    if spec == "cma":
        from treeik.adapters import cma, need

        need("cma", "cma")
        return _adapter(lambda o, seed: cma.minimize(o, seed=seed, budget=o.budget))  # type: ignore[attr-defined]
    if spec == "scipy-de":
        from treeik.adapters import need

        need("scipy.optimize", "bench")
        return _adapter(_scipy_de)
    if name in ("pymoo", "nevergrad") and algo:
        from treeik.adapters import need
        from treeik.adapters import nevergrad as ngad
        from treeik.adapters import pymoo as pmad

        if name == "pymoo":
            need("pymoo", "pymoo")
            pmad.algorithm(algo)  # refuse an unknown name now, not inside the first run
            return _adapter(lambda o, seed: pmad.minimize(o, algo, seed=seed, budget=o.budget))  # type: ignore[attr-defined]
        ng = need("nevergrad", "nevergrad")
        if algo not in ng.optimizers.registry:  # refuse an unknown name now, not inside the first run
            raise ConfigError(f"--solver {spec}: nevergrad has no optimiser {algo!r} (e.g. NGOpt, CMA, DE, TwoPointsDE, PSO)")
        return _adapter(lambda o, seed: ngad.minimize(o, algo, seed=seed, budget=o.budget, batch=8))  # type: ignore[attr-defined]
    if ":" in spec and name not in ADAPTERS:
        from treeik.strategy import PythonEngine, load_strategy

        label, cls = load_strategy(spec)
        try:
            cls()
        except Exception as e:  # a strategy class that cannot be built without arguments
            raise ConfigError(f"--solver {spec}: {label}() failed: {type(e).__name__}: {e}") from None
        return _engine(lambda sc, seed: PythonEngine(sc, cls(), seed=seed, name=label))
    presets = ", ".join(schema.preset_choices())
    raise ConfigError(
        f"--solver {spec!r}: not a solver; write a preset ({presets}), MODULE:CLASS or FILE.py:CLASS (a Python "
        "strategy), cma, pymoo:ALGORITHM (DE, GA, PSO), nevergrad:OPTIMIZER (e.g. NGOpt) or scipy-de"
    )


#: The thread runs are made in: not the main thread, so the driver needs no watchdog thread of its own
#: for Ctrl+C (it watches only the main thread), and one thread for every run of a process.
_RUNNER: ThreadPoolExecutor | None = None


def run_one(
    spec: str, solve: Callable[[Scenario, int, int, float], Result], scenario: Scenario, seed: int, budget: int, seconds: float
) -> Result:
    """``solve`` on ``scenario`` (in the runs' thread); a solver that raises is a failed run with the error as
    its note."""
    global _RUNNER
    if _RUNNER is None:
        _RUNNER = ThreadPoolExecutor(max_workers=1, thread_name_prefix="treeik-suite-run")

    def attempt() -> Result:
        t0 = time.perf_counter()
        try:
            return solve(scenario, seed, budget, seconds)
        except TreeikError:
            raise
        except Exception as e:  # an optimiser's own failure is that run's failure, not the report's
            return Result(seconds=time.perf_counter() - t0, note=f"{spec} failed: {type(e).__name__}: {e}")

    return _RUNNER.submit(attempt).result()

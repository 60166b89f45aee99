"""Strategies written in Python: a :class:`Strategy` proposes poses, a :class:`Problem`
evaluates them in batches through the core (``Scenario.evaluate_many``) and counts every
evaluation, and :class:`PythonEngine` gives the pair the Engine's surface (the driver's
``treeik.driver.Steppable``) so that the one driver (``treeik.driver.run``), the CLI
(``treeik solve --strategy module:Class``) and anything else that runs an Engine run it too.
See docs/extending.md and examples/python_strategy.py.

A strategy's population is a :class:`PoseBatch` and one of its members a :class:`ScoredPose`
(plain Python values; the core's ``treeik.Population`` and ``treeik.Individual`` are the
engine's). ``Population`` and ``Individual`` are their older names here, kept as aliases.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import secrets
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from treeik._core import CancelToken, ConfigError, Scenario
from treeik.poses import angle_bounds
from treeik.schema import DEFAULT_PRESET, check_seed, config_error, core
from treeik.strategy_errors import StopStrategy, StrategyFailed, failed, user_file


@dataclass(frozen=True)
class PoseBatch:
    """Poses and their evaluation: ``angles`` (k, edges) in degrees, ``scores`` (k,), ``violations`` (k,)."""

    angles: np.ndarray
    scores: np.ndarray
    violations: np.ndarray

    def __len__(self) -> int:
        return len(self.scores)

    def ranked(self) -> PoseBatch:
        """The same individuals best first: feasible before infeasible, then by score (ties keep their order)."""
        for name in ("scores", "violations"):
            v = np.asarray(getattr(self, name))
            if v.dtype.kind not in "fiu" or v.shape != (len(self.scores),):
                raise ConfigError(
                    f"PoseBatch.{name}: expected {len(self.scores)} numbers (a 1-D float or integer array), "
                    f"got dtype {v.dtype} and shape {v.shape}"
                )
        order = np.lexsort((self.scores, self.violations > 0))
        return PoseBatch(self.angles[order], self.scores[order], self.violations[order])

    def best(self, k: int) -> PoseBatch:
        """The ``k`` best individuals (see ``ranked``)."""
        r = self.ranked()
        return PoseBatch(r.angles[:k], r.scores[:k], r.violations[:k])

    def __add__(self, other: PoseBatch) -> PoseBatch:
        return PoseBatch(
            np.concatenate([self.angles, other.angles]),
            np.concatenate([self.scores, other.scores]),
            np.concatenate([self.violations, other.violations]),
        )


#: Older names of :class:`PoseBatch` and :class:`ScoredPose` (kept for strategies written against them).
Population = PoseBatch


class Problem:
    """The scenario as a strategy sees it: joint limits, and batch evaluation that counts every pose."""

    def __init__(self, scenario: Scenario, objective: str = "squared", walls: bool = True) -> None:
        self.scenario = scenario
        self.objective = objective
        self.walls = walls
        edges = scenario.edges
        #: Lower and upper joint limits, degrees, one per edge (a free joint spans [0, 360]).
        self.lower = np.array([e.min for e in edges], dtype=np.float64)
        self.upper = np.array([e.max for e in edges], dtype=np.float64)
        self.free = np.array([e.free for e in edges], dtype=bool)
        self._evaluations = 0
        # The run's limits, looked at by evaluate while the strategy's own code runs (set by PythonEngine).
        self._limited = False
        self._budget: int | None = None  # evaluations; only inside next()
        self._deadline: float | None = None  # time.perf_counter() value
        self._cancel: CancelToken | None = None

    @property
    def evaluations(self) -> int:
        """Poses evaluated so far (counted here; a strategy cannot set it)."""
        return self._evaluations

    @evaluations.setter
    def evaluations(self, value: Any) -> None:
        raise ConfigError(f"problem.evaluations is counted by treeik; a strategy cannot set it (to {str(value)[:40]})")

    @property
    def dof(self) -> int:
        """Edges (one angle each)."""
        return self.scenario.dof

    def _stop_if_due(self) -> None:
        """Inside the strategy's code: stop (StopStrategy) at a cancel, the time limit or the budget."""
        if not self._limited:
            return
        if self._cancel is not None and self._cancel.cancelled:
            raise StopStrategy("cancelled")
        if self._deadline is not None and time.perf_counter() >= self._deadline:
            raise StopStrategy("time-limit")
        if self._budget is not None and self._evaluations >= self._budget:
            raise StopStrategy("max-evaluations")

    def poses(self, angles: Any, what: str = "problem.evaluate") -> np.ndarray:
        """``angles`` as a (k, edges) float array, refused (ConfigError saying what was expected) when
        it is not numbers, has the wrong size, holds a non-finite angle or one beyond ±1e6 degrees,
        or holds more poses than the memory a run may use allows."""
        dof = self.dof
        try:
            a = np.asarray(angles)
        except Exception as e:  # ragged lists and the like
            raise ConfigError(
                f"{what}: expected angles as an array of shape (k, {dof}), got {type(angles).__name__}: {e}"
            ) from None
        if a.dtype.kind not in "fiu":
            raise ConfigError(f"{what}: expected angles as numbers (float array of shape (k, {dof})), got dtype {a.dtype}")
        if a.ndim > 2 or (a.ndim == 2 and a.shape[1] != dof) or a.size % dof or a.size == 0:
            raise ConfigError(f"{what}: expected angles of shape (k, {dof}) (one angle per edge, k >= 1), got shape {a.shape}")
        refusal = core().memory_refusal(self.scenario, a.size // dof)  # before any copy is made
        if refusal is not None:
            raise ConfigError(f"{what}: {refusal}")
        a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, dof)
        bound = angle_bounds(self.scenario)
        with np.errstate(invalid="ignore"):
            bad = ~(np.abs(a) <= bound)  # NaN fails too
        if bad.any():
            i, j = (int(x) for x in np.argwhere(bad)[0])
            raise ConfigError(
                f"{what}: pose {i}, edge {j}: {float(a[i, j])!r} degrees; expected finite angles within ±{bound[j]:g} degrees"
            )
        return a

    def evaluate(self, angles: Any) -> PoseBatch:
        """Score the poses ``angles`` (k, edges) in one call into the core (threads, no Python loop).
        Inside a run it also enforces the run's limits: past the time limit, the evaluation budget or
        a cancel it stops the strategy (treeik's loop keeps the last population)."""
        a = self.poses(angles)
        self._stop_if_due()
        scores, violations = self.scenario.evaluate_many(a, objective=self.objective, walls=self.walls)
        self._evaluations += len(a)
        return PoseBatch(a, np.asarray(scores), np.asarray(violations))

    def evaluate_one(self, angles: np.ndarray) -> Any:
        """The core's full evaluation of one pose (leaf distances, segments), counted like any other."""
        a = self.poses(angles, "problem.evaluate_one")
        if len(a) != 1:
            raise ConfigError(f"problem.evaluate_one: expected one pose of {self.dof} angles, got {len(a)} poses")
        self._stop_if_due()
        self._evaluations += 1
        return self.scenario.evaluate(a[0].tolist(), objective=self.objective, walls=self.walls)

    def clip(self, angles: np.ndarray) -> np.ndarray:
        """Angles brought inside the joint limits: free joints wrap to [0, 360), limited ones are clamped."""
        a = np.asarray(angles, dtype=np.float64)
        return np.where(self.free, np.mod(a, 360.0), np.clip(a, self.lower, self.upper))

    def random(self, rng: np.random.Generator, k: int) -> np.ndarray:
        """``k`` poses drawn uniformly within the joint limits."""
        return rng.uniform(self.lower, self.upper, size=(k, self.dof))


@runtime_checkable
class Strategy(Protocol):
    """What a Python strategy implements: a first population, then one generation at a time.

    Both methods evaluate what they propose with ``problem.evaluate`` and return the
    population to keep; randomness comes only from ``rng`` (seeded by the run's seed).
    """

    def start(self, problem: Problem, rng: np.random.Generator) -> PoseBatch: ...
    def next(self, problem: Problem, population: PoseBatch, rng: np.random.Generator) -> PoseBatch: ...


@dataclass(frozen=True)
class ScoredPose:
    """One pose of a Python strategy's population (the same fields as ``treeik.ScoredPose``)."""

    angles: np.ndarray
    score: float
    violations: int
    max_distance: float

    @property
    def feasible(self) -> bool:
        """No violations."""
        return self.violations == 0


#: Older name of :class:`ScoredPose`.
Individual = ScoredPose


class PythonEngine:
    """A Python strategy on a scenario, with the Engine's surface (``step``, ``generation``,
    ``evaluations``, ``best_feasible``, ``solved``, ``history``, ``solution``...), so the driver runs it.

    ``strategy`` is an object with ``start`` and ``next`` (see :class:`Strategy`); ``name`` is how
    solutions and summaries call it (default: its class name).
    """

    def __init__(
        self,
        scenario: Scenario,
        strategy: Any,
        *,
        seed: int | None = None,
        objective: str = "squared",
        walls: bool = True,
        name: str | None = None,
        cancel: CancelToken | None = None,
        deadline: float | None = None,
    ) -> None:
        if not isinstance(strategy, Strategy):
            raise ConfigError(
                f"strategy: {type(strategy).__name__} has no start(problem, rng) and next(problem, population, rng)"
            )
        core().check_config(DEFAULT_PRESET, {"objective": objective, "walls": walls})  # the core's names and types
        seed = check_seed(seed)
        self.seed = secrets.randbits(64) if seed is None else seed
        self.strategy = strategy
        self.name = name or type(strategy).__name__
        self.problem = Problem(scenario, objective, walls)
        self.rng = np.random.default_rng(self.seed)
        self.generation = 0
        self.seconds = 0.0
        self._cancel: CancelToken | None = None
        self._interrupted = False
        #: Why the last step stopped inside the strategy's code (a driver reason), or None.
        self.stop_reason: str | None = None
        self._source = user_file(strategy)
        self._scored: dict[int, ScoredPose] = {}  # members of the current population asked for, evaluated once
        self.problem._cancel, self.problem._deadline = cancel, deadline
        try:
            first = self._user("start", 0, lambda: strategy.start(self.problem, self.rng))
        except StopStrategy as e:
            if e.reason == "cancelled":
                raise KeyboardInterrupt from None
            raise StrategyFailed(
                f"strategy {self.name}: start() was stopped by the {e.reason.replace('-', ' ')} before it returned "
                f"a first population ({self.problem.evaluations} evaluations): there is no pose to keep"
            ) from None
        finally:
            self.problem._cancel = self.problem._deadline = None
        self._population = self._checked(first, "start", 0)
        self.history = [self.statistics()]

    def _user(self, method: str, generation: int, call: Any) -> Any:
        """``call()``, the strategy's own code: an exception becomes one located StrategyFailed line,
        SystemExit and KeyboardInterrupt a Ctrl+C (KeyboardInterrupt); StopStrategy goes on up."""
        self.problem._limited = True
        try:
            return call()
        except (StopStrategy, StrategyFailed):
            raise
        except (KeyboardInterrupt, SystemExit):
            raise KeyboardInterrupt from None
        except Exception as e:  # RecursionError and MemoryError included
            raise failed(self.name, method, generation, e, self._source) from None
        finally:
            self.problem._limited = False

    def _checked(self, pop: Any, method: str, generation: int) -> PoseBatch:
        """The population ``method`` returned, checked (shapes, dtypes, sizes, angles), best first."""
        said = f"strategy {self.name}: {method}() at generation {generation} returned"
        if not isinstance(pop, PoseBatch) or len(np.asarray(pop.scores).reshape(-1)) == 0:
            raise StrategyFailed(f"{said} {type(pop).__name__}; expected a non-empty treeik.strategy.PoseBatch")
        try:
            k = len(pop.scores)
            angles = self.problem.poses(pop.angles, "population angles")
            if len(angles) != k:
                raise ConfigError(f"population angles: {len(angles)} poses for {k} scores; expected one pose per score")
            ranked = PoseBatch(angles, np.asarray(pop.scores), np.asarray(pop.violations)).ranked()
        except (ConfigError, TypeError) as e:
            raise StrategyFailed(f"{said} a bad population: {e}") from None
        if (ranked.violations < 0).any():
            raise StrategyFailed(f"{said} a bad population: negative violations; expected counts >= 0")
        return ranked

    def set_cancel(self, cancel: CancelToken | None) -> None:
        """Look at ``cancel`` between generations and inside the strategy's ``problem.evaluate``."""
        self._cancel = cancel

    def set_limits(self, max_evaluations: int | None, deadline: float | None) -> None:
        """The driver's evaluation budget and deadline (a ``time.perf_counter()`` value), enforced inside
        the strategy's ``problem.evaluate`` as well as between generations."""
        self.problem._budget, self.problem._deadline = max_evaluations, deadline

    @property
    def interrupted(self) -> bool:
        """Whether the last ``step`` stopped early because the cancel token fired."""
        return self._interrupted

    def step(self, n: int = 1) -> list[Any]:
        """Advance ``n`` generations (fewer when the cancel token fires); returns their statistics."""
        out = []
        self._interrupted = False
        self.stop_reason = None
        for _ in range(n):
            if self._cancel is not None and self._cancel.cancelled:
                self._interrupted = True
                break
            t0 = time.perf_counter()
            g = self.generation + 1
            self.problem._cancel = self._cancel
            try:
                got = self._user("next", g, lambda: self.strategy.next(self.problem, self._population, self.rng))
            except StopStrategy as e:  # a limit inside next(): the generation is dropped, the population kept
                self.seconds += time.perf_counter() - t0
                self._interrupted, self.stop_reason = True, e.reason
                break
            finally:
                self.problem._cancel = None
            self._population = self._checked(got, "next", g)
            self._scored = {}
            self.seconds += time.perf_counter() - t0
            self.generation += 1
            out.append(self.statistics())
            self.history.append(out[-1])
        return out

    @property
    def evaluations(self) -> int:
        """Poses evaluated so far (counted by the Problem, never by the strategy)."""
        return self.problem.evaluations

    @property
    def scenario(self) -> Scenario:
        """The scenario being solved."""
        return self.problem.scenario

    @property
    def preset(self) -> str:
        """What runs: ``python:`` and the strategy's name (where the Engine names its preset)."""
        return f"python:{self.name}"

    @property
    def config(self) -> dict[str, Any]:
        """The run's settings."""
        return {"strategy": self.name, "objective": self.problem.objective, "walls": self.problem.walls, "seed": self.seed}

    @property
    def population(self) -> PoseBatch:
        """The current population, best first."""
        return self._population

    def statistics(self) -> Any:
        """Statistics of the current population (computed by the core, like the Engine's)."""
        p = self._population
        return core().Scenario.statistics(
            self.scenario,
            p.angles,
            self.generation,
            self.evaluations,
            self.seconds,
            objective=self.problem.objective,
            walls=self.problem.walls,
        )

    def _member(self, i: int) -> ScoredPose:
        # its largest leaf distance takes one evaluation, counted, once per population
        if i not in self._scored:
            p = self._population
            ev = self.problem.evaluate_one(p.angles[i])
            self._scored[i] = ScoredPose(p.angles[i].copy(), float(p.scores[i]), int(p.violations[i]), float(ev.max_distance))
        return self._scored[i]

    @property
    def best(self) -> ScoredPose:
        """The best individual: the lowest score, feasible or not (ties: fewer violations), as the
        Engine's ``best`` (docs/algorithm.md, "Glossary")."""
        p = self._population
        return self._member(int(np.lexsort((p.violations, p.scores))[0]))

    @property
    def best_feasible(self) -> ScoredPose | None:
        """The lowest-scoring feasible individual, or None (the population is ranked feasible first)."""
        return self._member(0) if self._population.violations[0] == 0 else None

    def solved(self, target_distance: float = 1e-6) -> bool:
        """Whether the best feasible pose has every leaf within ``target_distance`` of its target."""
        best = self.best_feasible
        return best is not None and best.max_distance <= target_distance

    def segments(self, k: int) -> np.ndarray:
        """Edge segments ``(k, edges, 4)`` of the ``k`` best individuals, for drawing."""
        p = self._population
        return np.array(
            [self.scenario.evaluate(a.tolist(), walls=self.problem.walls).segments for a in p.angles[: max(0, k)]]
        ).reshape(-1, self.problem.dof, 4)

    def solution(self, scenario_name: str | None = None) -> dict[str, Any]:
        """The solution JSON (a dict) of the best individual (the best feasible one when there is one)."""
        from treeik.engine import solution_of

        return solution_of(self, scenario_name)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Python strategies keep their own state; there is no checkpoint format for them."""
        raise ConfigError(f"checkpoint: a Python strategy ({self.name}) cannot be checkpointed")

    def __repr__(self) -> str:
        return f"PythonEngine({self.name}, scenario={self.scenario.name!r}, generation={self.generation}, seed={self.seed})"


def load_strategy(spec: str) -> tuple[str, Any]:
    """The strategy class named by ``module:Class`` or ``path/to/file.py:Class``, with a display name;
    ConfigError (field ``strategy``) when it cannot be found."""
    where, sep, attr = spec.rpartition(":")
    if not sep or not where or not attr.isidentifier():
        raise config_error("strategy", f"{spec!r}: write MODULE:CLASS or FILE.py:CLASS")
    try:
        if where.endswith(".py") or os.sep in where or "/" in where:
            path = Path(where)
            if not path.is_file():
                raise config_error("strategy", f"{where}: no such file")
            name = f"treeik_strategy_{path.stem}"
            loader = importlib.util.spec_from_file_location(name, path)
            if loader is None or loader.loader is None:
                raise config_error("strategy", f"{where}: not a Python module")
            module = importlib.util.module_from_spec(loader)
            sys.modules[name] = module
            loader.loader.exec_module(module)
        else:
            module = importlib.import_module(where)
    except ConfigError:
        raise
    except ImportError as e:
        raise config_error("strategy", f"{where}: cannot import: {e}") from None
    except Exception as e:  # a strategy file that fails while it loads: say where, without a traceback
        raise config_error("strategy", f"{where}: failed while loading: {type(e).__name__}: {e}") from None
    cls = getattr(module, attr, None)
    if cls is None:
        raise config_error("strategy", f"{where} has no {attr}")
    return f"{Path(where).stem if where.endswith('.py') else where}:{attr}", cls


def build_engine(
    spec: str,
    scenario: Scenario,
    *,
    seed: int | None,
    params: dict[str, Any],
    cancel: CancelToken | None = None,
    deadline: float | None = None,
) -> PythonEngine:
    """The engine of the strategy ``spec`` (``module:Class`` or ``FILE.py:Class``) on ``scenario``:
    the class built without arguments (an exception in its ``__init__`` is one located
    StrategyFailed line; SystemExit and KeyboardInterrupt a Ctrl+C), then started under ``cancel``
    and ``deadline``. ``params``: ``objective`` and ``walls`` at most."""
    import inspect

    name, cls = load_strategy(spec)
    try:
        inspect.signature(cls).bind()
    except TypeError as e:
        raise config_error("strategy", f"{spec}: cannot be built without arguments: {e}") from None
    except ValueError:
        pass  # no signature to look at (a builtin): just try
    try:
        strategy = cls()
    except (KeyboardInterrupt, SystemExit):
        raise KeyboardInterrupt from None
    except Exception as e:
        raise failed(name, "__init__", None, e, user_file(cls)) from None
    return PythonEngine(scenario, strategy, seed=seed, name=name, cancel=cancel, deadline=deadline, **params)

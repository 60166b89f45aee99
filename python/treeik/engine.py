"""The evolutionary engine, as Python sees it: a thin typed wrapper over the
Rust engine (``treeik._core.Engine``) adding solutions and checkpoints."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, overload

import numpy as np

from treeik import _core, _runfiles
from treeik._atomic import write_atomic
from treeik._core import CancelToken, Individual, Population, Scenario, Statistics
from treeik._files import ReadCancelled, read_input
from treeik._seed import SEED_RANGE, is_seed
from treeik.solution import Solution

#: Most bytes read from a checkpoint file (the report preset's default population on a 65,534-edge
#: tree writes 608 MB).
MAX_CHECKPOINT_BYTES = 1024 * 1024 * 1024

#: The parameter table (``treeik._core.parameters()``): name, type, bounds, per-preset defaults, help.
PARAMETER_TABLE: tuple[dict[str, Any], ...] = tuple(_core.parameters())

#: Parameters an Engine accepts besides ``preset``, ``seed`` and ``cancel``, in the table's order.
PARAMETERS: tuple[str, ...] = tuple(p["name"] for p in PARAMETER_TABLE)


def _bounds(p: dict[str, Any]) -> str:
    if p["type"] == "choice":
        return "one of " + ", ".join(p["choices"])
    if p["minimum"] is None:
        return {"bool": "true or false", "paths": "list of subtree paths"}.get(p["type"], p["type"])
    if p["type"] == "int":
        return f"{p['minimum']}..{p['maximum']}"
    return f"{'(' if p['exclusive_minimum'] else '['}{p['minimum']:g}, {p['maximum']:g}]"


def parameters_doc() -> str:
    """The accepted parameters as text, one per line (generated from the parameter table)."""
    presets = [p["name"] for p in _core.presets()]
    lines = []
    for p in PARAMETER_TABLE:
        defaults = ", ".join(f"{k} {json.dumps(p['defaults'][k])}" for k in presets)
        optional = ", or None" if p["optional"] else ""
        lines.append(f"    {p['name']} ({_bounds(p)}{optional}; default: {defaults})\n        {p['help']}")
    return "\n".join(lines)


def _preset_doc() -> str:
    return "\n".join(
        f"    {p['name']}" + (f" (also: {', '.join(p['aliases'])})" if p["aliases"] else "") + f": {p['help']}"
        for p in _core.presets()
    )


def solution_parts(engine: Any, scenario_name: str | None = None) -> Solution:
    """The solution of what an engine found, its best feasible individual, else its best, as a
    :class:`treeik.solution.Solution` (``.document()``, ``.text()``): for an ``Engine`` and a
    ``treeik.strategy.PythonEngine`` alike (both have the surface it reads)."""
    ind = engine.best_feasible or engine.best
    cfg = engine.config
    return Solution(
        engine.scenario,
        ind.angles,
        objective=cfg["objective"],
        walls=cfg["walls"],
        seed=engine.seed,
        preset=engine.preset,
        generations=engine.generation,
        evaluations=engine.evaluations,
        seconds=engine.seconds,
        scenario_name=scenario_name,
    )


def solution_of(engine: Any, scenario_name: str | None = None) -> dict[str, Any]:
    """The solution JSON (a dict) of what an engine found (see :func:`solution_parts`)."""
    return solution_parts(engine, scenario_name).document()


def _check_seed(seed: Any) -> None:
    if seed is not None and not is_seed(seed):
        err = _core.ConfigError(f"seed: must be {SEED_RANGE}, got {seed!r}")
        err.field = "seed"  # type: ignore[attr-defined]
        raise err


class Engine:
    """A seeded evolutionary run on one scenario; ``step()`` advances it (the full text is set below)."""

    def __init__(
        self,
        scenario: Scenario,
        *,
        preset: str = _core.DEFAULT_PRESET,
        seed: int | None = None,
        cancel: CancelToken | None = None,
        **params: Any,
    ):
        _check_seed(seed)
        if not isinstance(preset, str):
            err = _core.ConfigError(f"preset: must be a preset name, got {preset!r}")
            err.field = "preset"  # type: ignore[attr-defined]
            raise err
        if not isinstance(scenario, Scenario):
            err = _core.ConfigError(f"scenario: must be a Scenario, got {type(scenario).__name__}")
            err.field = "scenario"  # type: ignore[attr-defined]
            raise err
        self._core = _core.Engine(scenario, preset=preset, seed=seed, cancel=cancel, **params)

    @classmethod
    def _wrap(cls, core: _core.Engine) -> Engine:
        self = cls.__new__(cls)
        self._core = core
        return self

    def step(self, n: int = 1) -> list[Statistics]:
        """Advance up to ``n`` generations (the GIL is released; fewer if a step was interrupted); returns their statistics."""
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise _core.ConfigError(f"n: must be a non-negative integer, got {n!r}")
        return self._core.step(n)

    def set_cancel(self, cancel: CancelToken | None) -> None:
        """Look at ``cancel`` from now on (None: never cancelled)."""
        self._core.set_cancel(cancel)

    @property
    def interrupted(self) -> bool:
        """Whether the last step was cut short because the cancel token fired."""
        return self._core.interrupted

    @property
    def strategy(self) -> str:
        """The strategy's registry name (``report``, ``fast``)."""
        return self._core.strategy

    @property
    def generation(self) -> int:
        """Generations stepped so far."""
        return self._core.generation

    @property
    def evaluations(self) -> int:
        """Pose evaluations so far."""
        return self._core.evaluations

    @property
    def seconds(self) -> float:
        """Seconds spent stepping (excludes start-up)."""
        return self._core.seconds

    @property
    def seed(self) -> int:
        """The run's seed (drawn at random when none was given)."""
        return self._core.seed

    @property
    def preset(self) -> str:
        """The preset the parameters came from."""
        return self._core.preset

    @property
    def scenario(self) -> Scenario:
        """The scenario being solved."""
        return self._core.scenario

    @property
    def config(self) -> dict[str, Any]:
        """Every parameter, preset and seed included; ``Engine(scenario, **config)`` rebuilds the run."""
        cfg = json.loads(self._core.config_json())
        return cfg

    @property
    def history(self) -> list[Statistics]:
        """Statistics of every generation, generation 0 (the initial population) first."""
        return self._core.history

    def statistics(self) -> Statistics:
        """Statistics of the current population."""
        return self._core.statistics()

    @property
    def population(self) -> Population:
        """The population, best first: ``.angles`` (N, edges), ``.scores``, ``.violations``."""
        return self._core.population

    def top(self, k: int) -> Population:
        """The ``k`` best individuals (fewer if the population is smaller), as ``population`` gives them,
        without copying the others' angles (on a huge population that copy takes a while)."""
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise _core.ConfigError(f"k: must be a non-negative integer, got {k!r}")
        return self._core.top(k)

    @property
    def best(self) -> Individual:
        """The individual with the lowest score, feasible or not."""
        return self._core.best

    @property
    def best_feasible(self) -> Individual | None:
        """The feasible individual with the lowest score, or None."""
        return self._core.best_feasible

    def solved(self, target_distance: float = 1e-6) -> bool:
        """Whether the best feasible individual has every leaf within ``target_distance``."""
        if isinstance(target_distance, bool) or not isinstance(target_distance, (int, float)):
            raise _core.ConfigError(f"target_distance: must be a number, got {target_distance!r}")
        return self._core.solved(target_distance)

    def segments(self, k: int) -> np.ndarray:
        """Edge segments ``(k, edges, 4)`` of the ``k`` best individuals, for drawing."""
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise _core.ConfigError(f"k: must be a non-negative integer, got {k!r}")
        return self._core.segments(min(k, len(self._core.population)))

    def solution(self, scenario_name: str | None = None) -> dict[str, Any]:
        """The solution JSON (a dict) of the best feasible individual, else the best."""
        return solution_of(self, scenario_name)

    #: Output files a ``treeik run`` remembers in its checkpoints (see ``treeik._runfiles``).
    run_files: dict[str, Any] | None = None

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write a checkpoint (JSON) atomically; ``Engine.load`` continues the run bit-identically."""
        write_atomic(path, _runfiles.inject(self._core.checkpoint_json(), self.run_files))

    @overload
    @classmethod
    def load(cls, path: str | os.PathLike[str], scenario: Scenario | None = None, *, cancel: None = None) -> Engine: ...
    @overload
    @classmethod
    def load(cls, path: str | os.PathLike[str], scenario: Scenario | None = None, *, cancel: CancelToken) -> Engine | None: ...
    @classmethod
    def load(
        cls, path: str | os.PathLike[str], scenario: Scenario | None = None, *, cancel: CancelToken | None = None
    ) -> Engine | None:
        """Continue a run from a checkpoint written by ``save``.

        With ``scenario``, refuses a checkpoint made for another scenario; without,
        the scenario stored in the checkpoint is used. With ``cancel`` (a ``CancelToken``),
        the load looks at the token while it reads and re-evaluates the population (seconds
        for a huge one): once it fires, ``load`` returns None within a slice, keeping nothing
        (a load computes nothing the checkpoint does not hold: it resumes as before); the
        engine then looks at the token, as ``Engine(..., cancel=token)`` does.
        """
        p = Path(path)
        try:
            data = read_input(p, MAX_CHECKPOINT_BYTES, what="checkpoint", cancel=cancel)
        except ReadCancelled:
            return None
        # The core reads the bytes in place (and refuses them if they are not UTF-8): no copy as a str.
        files = _runfiles.read(data, str(p))
        skip = [_runfiles.KEY] if files is not None else []
        if scenario is None:
            core = _core.Engine.resume_json(data, str(p), cancel, skip)
        else:
            core = _core.Engine.from_checkpoint_json(scenario, data, str(p), cancel, skip)
        if core is None:
            return None
        engine = cls._wrap(core)
        engine.run_files = files
        return engine

    def __repr__(self) -> str:
        return repr(self._core)


Engine.__doc__ = f"""A seeded evolutionary run on one scenario; ``step()`` advances it.

``Engine(scenario, *, preset="{_core.DEFAULT_PRESET}", seed=None, cancel=None, **parameters)``.
Parameters not given (or None) take the preset's values; invalid or unknown
ones raise ``ConfigError`` naming the parameter (``.field``). ``cancel`` is a
``CancelToken``: when it fires, the running step returns at its next slice
boundary and ``interrupted`` is true. It is looked at from the start: fired
while the initial population is drawn, the engine is returned with the
individuals drawn so far (best first) and ``interrupted`` true, and the next
step draws the rest before generation 1 (the run is the uninterrupted one).

Presets:
{_preset_doc()}

Parameters (generated from the core's parameter table, ``treeik._core.parameters()``):
{parameters_doc()}
"""

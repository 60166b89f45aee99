"""The evolutionary engine, as Python sees it: a thin typed wrapper over the
Rust engine (``treeik._core.Engine``) adding solutions and checkpoints."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from treeik import _core
from treeik._atomic import write_atomic
from treeik._core import DocumentError, Individual, Population, Scenario, Statistics
from treeik.solution import solution_document

#: Most bytes read from a checkpoint file.
MAX_CHECKPOINT_BYTES = 512 * 1024 * 1024

#: Parameters an Engine accepts besides ``preset`` and ``seed``.
PARAMETERS = (
    "population",
    "infeasible_share",
    "mutation",
    "mutation_chance",
    "mutation_angle",
    "generations_per_level",
    "crossover",
    "crossover_paths",
    "tournament",
    "direct_inheritance",
    "objective",
    "selection",
    "walls",
    "threads",
)


_INTS = {"population": 2**32, "generations_per_level": 2**32, "tournament": 2**32, "threads": 2**32}
_FLOATS = ("infeasible_share", "mutation_chance", "mutation_angle", "direct_inheritance")
_NAMES = ("mutation", "crossover", "objective", "selection")


def _config_error(field: str, message: str) -> _core.ConfigError:
    err = _core.ConfigError(f"{field}: {message}")
    err.field = field  # type: ignore[attr-defined]
    return err


def _check_type(name: str, value: Any) -> None:
    """Refuse a value of the wrong type, naming the parameter (booleans are not numbers)."""
    if name in _INTS:
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < _INTS[name]:
            raise _config_error(name, f"must be a non-negative integer, got {value!r}")
    elif name in _FLOATS:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _config_error(name, f"must be a number, got {value!r}")
    elif name in _NAMES:
        if not isinstance(value, str):
            raise _config_error(name, f"must be a name, got {value!r}")
    elif name == "walls":
        if not isinstance(value, bool):
            raise _config_error(name, f"must be true or false, got {value!r}")
    elif name == "crossover_paths":
        if isinstance(value, str) or not isinstance(value, (list, tuple)) or not all(isinstance(p, str) for p in value):
            raise _config_error(name, f"must be a list of subtree paths such as ['L', 'R'], got {value!r}")


class Engine:
    """A seeded evolutionary run on one scenario; ``step()`` advances it.

    Parameters not given take the preset's values (``fast`` by default;
    ``seed`` is the 2012 report's algorithm with the original defaults).
    Invalid values raise ``ConfigError`` naming the parameter.
    """

    def __init__(self, scenario: Scenario, *, preset: str = "fast", seed: int | None = None, **params: Any):
        unknown = sorted(set(params) - set(PARAMETERS))
        if unknown:
            raise _config_error(unknown[0], f"unknown parameter; valid ones: preset, seed, {', '.join(PARAMETERS)}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64):
            raise _config_error("seed", f"must be an integer in [0, 2**64), got {seed!r}")
        if not isinstance(preset, str):
            raise _config_error("preset", f"must be a preset name, got {preset!r}")
        for name, value in params.items():
            if value is not None:
                _check_type(name, value)
        try:
            self._core = _core.Engine(scenario, preset=preset, seed=seed, **params)
        except (TypeError, OverflowError) as e:  # _check_type should have caught these
            raise _config_error("parameters", f"invalid value: {e}") from None

    @classmethod
    def _wrap(cls, core: _core.Engine) -> Engine:
        self = cls.__new__(cls)
        self._core = core
        return self

    def step(self, n: int = 1) -> list[Statistics]:
        """Advance ``n`` generations (the GIL is released); returns their statistics."""
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise _core.ConfigError(f"n: must be a non-negative integer, got {n!r}")
        return self._core.step(n)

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
        ind = self.best_feasible or self.best
        cfg = self.config
        return solution_document(
            self.scenario,
            ind.angles.tolist(),
            objective=cfg["objective"],
            walls=cfg["walls"],
            seed=self.seed,
            preset=self.preset,
            generations=self.generation,
            evaluations=self.evaluations,
            seconds=self.seconds,
            scenario_name=scenario_name,
        )

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write a checkpoint (JSON) atomically; ``Engine.load`` continues the run bit-identically."""
        write_atomic(path, self._core.checkpoint_json())

    @classmethod
    def load(cls, path: str | os.PathLike[str], scenario: Scenario | None = None) -> Engine:
        """Continue a run from a checkpoint written by ``save``.

        With ``scenario``, refuses a checkpoint made for another scenario; without,
        the scenario stored in the checkpoint is used.
        """
        p = Path(path)
        try:
            if p.stat().st_size > MAX_CHECKPOINT_BYTES:
                raise DocumentError(f"{p}: checkpoint larger than {MAX_CHECKPOINT_BYTES} bytes")
            text = p.read_bytes().decode("utf-8")
        except OSError as e:
            raise DocumentError(f"{p}: {e.strerror or e}") from None
        except UnicodeDecodeError:
            raise DocumentError(f"{p}: not a checkpoint (not UTF-8 text)") from None
        if scenario is None:
            return cls._wrap(_core.Engine.resume_json(text, str(p)))
        return cls._wrap(_core.Engine.from_checkpoint_json(scenario, text, str(p)))

    def __repr__(self) -> str:
        return repr(self._core)

"""One run of a sweep, as executed inside a worker process (local or Dask): build the
engine from the task, run it with the driver (``treeik.driver``) to its stopping rule, and return the row and
the per-generation history. Depends only on the task, so any worker gives the same result."""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable
from typing import Any

#: Fields of a row (and of a history) that measure time and so differ between two runs of one task.
TIMING_FIELDS = ("seconds", "worker")

EngineFactory = Callable[..., Any]


def _default_engine() -> EngineFactory:
    from treeik import Engine

    return Engine


def execute(task: dict[str, Any], engine: EngineFactory | None = None) -> dict[str, Any]:
    """Run one task (see ``Run.task``) and return ``{"row": ..., "history": [...]}``.

    The driver steps the engine one generation at a time, so a solved run stops at the same
    generation however fast the machine is; only ``time_limit`` depends on the clock.
    """
    from treeik._core import Scenario
    from treeik.driver import Stop, run

    factory = engine or _default_engine()
    scenario = Scenario.parse(task["scenario_text"], name=task["scenario"])
    params = dict(task["params"])
    params.setdefault("threads", 1)  # the sweep's parallelism is across runs, one core each
    t0 = time.perf_counter()
    eng = factory(scenario, preset=task["preset"], seed=task["seed"], **params)
    stop = task["stop"]
    rule = Stop(max_generations=stop["max_generations"], time_limit=stop["time_limit"], target_distance=stop["target_distance"])
    outcome = run(eng, rule, started=t0)
    seconds = time.perf_counter() - t0
    history = [s.to_dict() for s in eng.history]
    best = eng.best
    feasible = eng.best_feasible
    row = {
        "run_id": task["run_id"],
        "group": task["group"],
        "spec_index": task.get("index", 0),
        "scenario": task["scenario"],
        "scenario_sha256": task["scenario_sha256"],
        "preset": task["preset"],
        "seed": task["seed"],
        "combination": {"preset": task["preset"], **dict(sorted(task["params"].items()))},
        "config": _jsonable(eng.config),
        "stop": dict(stop),
        "stop_reason": outcome.reason,
        "solved": outcome.solved,
        "generations": int(eng.generation),
        "evaluations": int(eng.evaluations),
        "seconds": round(seconds, 6),
        "final": history[-1] if history else None,
        "best": {
            "score": float(best.score),
            "violations": int(best.violations),
            "max_distance": float(best.max_distance),
        },
        "best_feasible": None
        if feasible is None
        else {
            "score": float(feasible.score),
            "max_distance": float(feasible.max_distance),
            "angles": [float(a) for a in feasible.angles],
        },
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
    return {"row": row, "history": history}


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    return value


def strip_timing(row: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``row`` without the fields that measure time or name the worker (for comparing runs)."""
    out = {k: v for k, v in row.items() if k not in TIMING_FIELDS}
    if isinstance(out.get("final"), dict):
        out["final"] = {k: v for k, v in out["final"].items() if k not in TIMING_FIELDS}
    return out

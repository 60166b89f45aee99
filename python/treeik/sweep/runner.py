"""The driver of ``treeik sweep``: runs every combination of a spec once, in local worker
processes or on a Dask distributed cluster, and streams each finished run to the results
folder. Only this driver writes there, and it drops a run id it has already stored, so a
worker that dies (and whose task Dask runs again elsewhere) can neither lose nor duplicate a row."""

from __future__ import annotations

import argparse
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, TextIO

from treeik._core import ConfigError, Scenario, TreeikError
from treeik.sweep.execute import EngineFactory, execute
from treeik.sweep.spec import Run, Spec, SpecError, _Checker, load_spec
from treeik.sweep.store import RunStore

#: How often a broken local pool (a worker process was killed) is restarted before the sweep gives up.
POOL_RESTARTS = 3


@dataclass
class SweepResult:
    """What a sweep did: runs in the spec, skipped (already done), stored now, failed (run id -> message)."""

    total: int
    skipped: int
    stored: int
    failed: dict[str, str]


OnRow = Callable[[dict[str, Any], int], None]


def check_engine(spec: Spec, engine: EngineFactory | None = None) -> None:
    """Build an engine once per distinct scenario and combination so that a value the engine refuses
    (a ConfigError) is reported before any run starts, naming the parameter."""
    if engine is None:
        from treeik import Engine as engine  # noqa: N813
    ck = _Checker(str(spec.path), spec.text)
    seen: set[str] = set()
    parsed: dict[str, Scenario] = {}
    for run in spec.runs:
        key = run.scenario.sha256 + repr(sorted(run.combination.items()))
        if key in seen:
            continue
        seen.add(key)
        sc = parsed.get(run.scenario.sha256)
        if sc is None:
            sc = parsed[run.scenario.sha256] = Scenario.parse(run.scenario.text, name=run.scenario.label)
        try:
            engine(sc, preset=run.preset, seed=run.seed, **{"threads": 1, **run.params})
        except ConfigError as e:
            fld = getattr(e, "field", "") or ""
            where = ["params", fld] if "params" in spec.text and fld in run.params else [fld + "s"]
            combo = ", ".join(f"{k}={v!r}" for k, v in run.combination.items())
            err = ck.fail(where, f"the engine refuses {combo} on scenario {run.scenario.label}: {e}")
            raise err from None


def _ignore_sigint() -> None:
    # Ctrl-C goes to the whole process group; only the driver acts on it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _local_results(
    tasks: list[dict[str, Any]],
    workers: int,
    engine: EngineFactory | None,
    log: Callable[[str], None],
    fn: Callable[[dict[str, Any]], Any] | None = None,
) -> Iterator[tuple[dict[str, Any], dict[str, Any] | BaseException]]:
    """Results of ``tasks`` from a local process pool, as they finish; a pool broken by a killed worker is
    restarted and its unfinished tasks submitted again. ``fn`` runs a task (default: a sweep's run)."""
    pending = list(tasks)
    restarts = 0
    fn = fn or (execute if engine is None else partial(execute, engine=engine))
    ctx = multiprocessing.get_context("spawn")  # no fork of a process that may hold engine threads
    while pending:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_ignore_sigint)
        futures: dict[Future[dict[str, Any]], dict[str, Any]] = {}
        broken = False
        finished = False
        try:
            for t in pending:
                futures[pool.submit(fn, t)] = t
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for fut in done:
                    task = futures.pop(fut)
                    try:
                        res: dict[str, Any] | BaseException = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    except Exception as e:  # a run that raised: reported, the sweep goes on
                        res = e
                    pending.remove(task)
                    yield task, res
                if broken:
                    break
            finished = True
        finally:
            if not finished:  # interrupted, or the consumer stopped early: do not wait for running runs
                for proc in list(getattr(pool, "_processes", {}).values()):
                    proc.terminate()
            pool.shutdown(wait=finished, cancel_futures=True)
        if broken:
            restarts += 1
            log(f"a worker process died; restarting the pool ({restarts}/{POOL_RESTARTS}), {len(pending)} runs to go")
            if restarts > POOL_RESTARTS:
                raise TreeikError(f"worker processes keep dying; {len(pending)} runs left undone")


def _dask_results(
    tasks: list[dict[str, Any]],
    scheduler: str,
    engine: EngineFactory | None,
    log: Callable[[str], None],
    fn: Callable[[dict[str, Any]], Any] | None = None,
) -> Iterator[tuple[dict[str, Any], dict[str, Any] | BaseException]]:
    """Results of ``tasks`` from a Dask distributed cluster, as they finish. The scheduler reruns the tasks of
    a worker that dies; each task's key is its run id, so one run is one task however often it is retried.
    ``fn`` runs a task (default: a sweep's run)."""
    from distributed import Client, as_completed

    try:
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError) as e:
        raise TreeikError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    try:
        fn = fn or (execute if engine is None else partial(execute, engine=engine))
        futures = {client.submit(fn, t, key=f"treeik-run-{t['run_id']}", pure=False): t for t in tasks}
        log(f"submitted {len(futures)} runs to {scheduler} ({len(client.scheduler_info()['workers'])} workers)")
        for fut in as_completed(futures):
            task = futures[fut]
            try:
                res: dict[str, Any] | BaseException = fut.result()
            except Exception as e:
                res = e
            fut.release()
            yield task, res
    finally:
        client.close()


class _Progress:
    """A one-line progress bar on stderr, drawn only when stderr is a terminal."""

    def __init__(self, total: int, stream: TextIO | None = None) -> None:
        self.total = total
        self.stream = stream or sys.stderr
        self.enabled = total > 0 and self.stream.isatty()
        self.t0 = time.monotonic()
        self.done = 0
        self.failed = 0

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += not ok
        if not self.enabled:
            return
        width = 30
        filled = int(width * self.done / self.total)
        elapsed = time.monotonic() - self.t0
        eta = elapsed / self.done * (self.total - self.done)
        fail = f", {self.failed} failed" if self.failed else ""
        self.stream.write(
            f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} runs{fail}, {elapsed:.0f} s, ~{eta:.0f} s left "
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def run_sweep(
    spec: Spec,
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    engine: EngineFactory | None = None,
    on_row: OnRow | None = None,
    quiet: bool = False,
) -> SweepResult:
    """Run every run of ``spec`` not yet stored in ``out``: locally on ``workers`` processes (default: all
    cores) or on the Dask cluster at ``scheduler``. ``engine`` replaces ``treeik.Engine`` (it must be
    importable by the workers); ``on_row(row, stored_so_far)`` is called after each row is stored."""

    def say(msg: str) -> None:
        store.log(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {msg}")
        if not quiet:
            from treeik._files import for_terminal

            print(f"treeik sweep: {for_terminal(msg)}", file=sys.stderr)

    RunStore.check(out, resume=resume)
    check_engine(spec, engine)
    with RunStore(out, resume=resume) as store:
        store.write_spec(spec.text)
        by_id: dict[str, Run] = {r.run_id: r for r in spec.runs}
        todo = [r.task() for r in spec.runs if r.run_id not in store.done]
        skipped = len(spec.runs) - len(todo)
        where = f"Dask scheduler {scheduler}" if scheduler else f"{workers or os.cpu_count() or 1} local workers"
        say(f"{len(spec.runs)} runs in {spec.path.name}, {skipped} already done, {len(todo)} to run on {where}")
        for t in todo:
            store.log(f"queued {t['run_id']}")
        stored = 0
        failed: dict[str, str] = {}
        progress = _Progress(len(todo))
        if not todo:
            results: Iterator[Any] = iter(())
        elif scheduler:
            results = _dask_results(todo, scheduler, engine, say)
        else:
            results = _local_results(todo, max(1, workers or os.cpu_count() or 1), engine, say)
        try:
            for task, res in results:
                if isinstance(res, BaseException):
                    failed[task["run_id"]] = f"{type(res).__name__}: {res}"
                    store.log(f"failed {task['run_id']}: {failed[task['run_id']]}")
                    progress.update(False)
                    continue
                if res["row"]["run_id"] not in by_id:
                    continue
                if store.add(res["row"], res["history"]):
                    stored += 1
                    store.log(f"stored {task['run_id']} on {res['row'].get('worker', '?')}")
                    if on_row is not None:
                        on_row(res["row"], stored)
                else:
                    store.log(f"duplicate {task['run_id']} dropped")
                progress.update(True)
        finally:
            progress.close()
            close = getattr(results, "close", None)
            if close is not None:
                close()
        for run_id, msg in failed.items():
            say(f"run {run_id} ({by_id[run_id].scenario.label}, seed {by_id[run_id].seed}) failed: {msg}")
        say(f"stored {stored} runs in {out}" + (f"; {len(failed)} failed" if failed else ""))
    return SweepResult(len(spec.runs), skipped, stored, failed)


def cmd_sweep(args: argparse.Namespace) -> int:
    """``treeik sweep``: run a spec; exit 0 when every run finished, 1 when some failed, 2 on bad input."""
    if args.workers is not None and args.workers < 1:
        raise SpecError("--workers must be at least 1")
    spec = load_spec(args.spec)
    result = run_sweep(spec, Path(args.out), workers=args.workers, scheduler=args.scheduler, resume=args.resume)
    return 1 if result.failed else 0


def add_parser(sub: Any) -> None:
    """Register ``treeik sweep`` on the subcommand parsers ``sub``."""
    p = sub.add_parser(
        "sweep",
        help="run every combination of a sweep spec (locally or on a Dask cluster)",
        description="Run every combination of scenarios, presets, operators, parameters and "
        "seeds in SPEC.toml once, streaming results to --out (see docs/experiments.md).",
    )
    p.add_argument("spec", metavar="SPEC.toml")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: every core)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a Dask distributed scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder (runs.jsonl, histories/, spec.toml)")
    p.add_argument("--resume", action="store_true", help="skip runs already stored in DIR")
    p.set_defaults(func=cmd_sweep)

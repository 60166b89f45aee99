"""The workbench's worker pools: a fixed number of daemon threads that do engine work off the
event loop. At most ``size`` jobs run at once (the rest wait in order), and shutting a pool
down never waits for a job stuck inside a long generation (docs/gui.md, docs/reliability.md)."""

from __future__ import annotations

import os
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any


def cores() -> int:
    """The cores this process may run on (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


class Pool(Executor):
    """A bounded pool of daemon threads, usable wherever a ``concurrent.futures.Executor`` is
    (``loop.run_in_executor``). Unlike ``ThreadPoolExecutor`` its threads are daemons, so the
    interpreter's exit does not join a thread that is still inside ``Engine.step``."""

    def __init__(self, size: int, name: str) -> None:
        if size < 1:
            raise ValueError(f"a pool needs at least one thread, got {size}")
        self.size = size
        self.name = name
        self._jobs: queue.SimpleQueue[tuple[Future[Any], Callable[..., Any], tuple[Any, ...], dict[str, Any]] | None] = (
            queue.SimpleQueue()
        )
        self._lock = threading.Lock()
        self._closed = False
        self._running = 0
        self._threads: list[threading.Thread] = []
        for i in range(size):
            t = threading.Thread(target=self._work, name=f"{name}-{i}", daemon=True)
            t.start()
            self._threads.append(t)

    @property
    def running(self) -> int:
        """Jobs being done right now."""
        with self._lock:
            return self._running

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:  # type: ignore[override]
        """Queue ``fn(*args, **kwargs)``; its future. Refused (``RuntimeError``) after shutdown."""
        with self._lock:
            if self._closed:
                raise RuntimeError(f"the {self.name} pool is shut down")
            fut: Future[Any] = Future()
            self._jobs.put((fut, fn, args, kwargs))
            return fut

    def _work(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            fut, fn, args, kwargs = job
            if not fut.set_running_or_notify_cancel():
                continue
            with self._lock:
                self._running += 1
            try:
                result = fn(*args, **kwargs)
            except BaseException as e:  # handed to the awaiting coroutine, never lost in the thread
                fut.set_exception(e)
            else:
                fut.set_result(result)
            finally:
                with self._lock:
                    self._running -= 1
                del job, fut, fn, args, kwargs

    def shutdown(self, wait: bool = False, *, cancel_futures: bool = True, timeout: float | None = None) -> None:
        """Refuse new jobs, cancel the queued ones and end the threads once their job returns.

        ``wait``: join the threads, for at most ``timeout`` seconds (a thread still inside a long
        generation is left to finish on its own; it is a daemon, so it does not hold up the exit).
        """
        with self._lock:
            if not self._closed:
                self._closed = True
                if cancel_futures:
                    while True:
                        try:
                            job = self._jobs.get_nowait()
                        except queue.Empty:
                            break
                        if job is not None:
                            job[0].cancel()
                for _ in self._threads:
                    self._jobs.put(None)
        if wait:
            deadline = None if timeout is None else time.monotonic() + timeout
            for t in self._threads:
                t.join(None if deadline is None else max(0.0, deadline - time.monotonic()))

    def alive(self) -> int:
        """Threads still running (for tests and shutdown reports)."""
        return sum(t.is_alive() for t in self._threads)

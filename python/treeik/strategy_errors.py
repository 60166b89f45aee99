"""What goes wrong in a Python strategy's own code, said in one located line (docs/extending.md,
"When a strategy fails"): an exception in the user's ``__init__``, ``start`` or ``next`` becomes a
:class:`StrategyFailed` naming the class, the method, the generation, the exception and the file
and line in the user's file where it was raised; the ``treeik`` command prints that line and exits
with ``EXIT_STRATEGY`` (the full traceback only with ``--debug`` or ``TREEIK_DEBUG=1``).

The run's limits reach into the strategy's code through ``Problem.evaluate``: once the time limit,
the evaluation budget or a cancel (Ctrl+C) says stop, ``evaluate`` raises :class:`StopStrategy`,
which treeik's own loop catches (a ``BaseException``, so that a strategy's ``except Exception``
does not swallow it)."""

from __future__ import annotations

import os
import traceback
from types import TracebackType
from typing import Any

#: Characters of an exception's message shown in the one line.
MAX_MESSAGE_CHARS = 200


class StopStrategy(BaseException):
    """Raised by ``Problem.evaluate`` when the run must stop (``reason``: one of the driver's
    ``REASONS``: ``cancelled``, ``time-limit``, ``max-evaluations``); caught by treeik's loop."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class StrategyFailed(Exception):
    """The user's strategy raised ``error`` in ``method`` (at ``generation``); ``str()`` is the one
    located line. ``error`` and its traceback are kept for ``--debug``."""

    def __init__(self, line: str, error: BaseException | None = None) -> None:
        super().__init__(line)
        self.line = line
        self.error = error


def _short(text: str) -> str:
    text = " ".join(text.split())
    return text if len(text) <= MAX_MESSAGE_CHARS else text[: MAX_MESSAGE_CHARS - 1] + "…"


def _treeik_file(filename: str) -> bool:
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.abspath(filename).startswith(here + os.sep)


def where(tb: TracebackType | None, user_file: str | None) -> str | None:
    """``FILE:LINE`` of the innermost frame of ``tb`` in ``user_file`` (the strategy's own file),
    else in the innermost frame outside treeik's package; None when there is none."""
    frames = traceback.extract_tb(tb) if tb is not None else []
    if user_file is not None:
        mine = [f for f in frames if os.path.abspath(f.filename) == os.path.abspath(user_file)]
        if mine:
            return f"{mine[-1].filename}:{mine[-1].lineno}"
    outside = [f for f in frames if not _treeik_file(f.filename)]
    if outside:
        return f"{outside[-1].filename}:{outside[-1].lineno}"
    return None


def user_file(obj: Any) -> str | None:
    """The file a strategy (instance or class) is defined in, if any."""
    import inspect

    cls = obj if isinstance(obj, type) else type(obj)
    try:
        return inspect.getsourcefile(cls) or inspect.getfile(cls)
    except (TypeError, OSError):
        return None


def failed(name: str, method: str, generation: int | None, error: BaseException, source: str | None) -> StrategyFailed:
    """The :class:`StrategyFailed` for ``error`` raised by strategy ``name``'s ``method``."""
    at = "" if generation is None else f" at generation {generation}"
    place = where(error.__traceback__, source)
    located = f" ({place})" if place else ""
    what = type(error).__name__
    message = _short(str(error))
    line = f"strategy {name}: {method}(){at} raised {what}{': ' + message if message else ''}{located}"
    return StrategyFailed(line, error)


def debug_wanted(flag: bool = False) -> bool:
    """Whether the full traceback is wanted: ``--debug`` or ``TREEIK_DEBUG`` set to a non-empty value other than 0."""
    return flag or os.environ.get("TREEIK_DEBUG", "") not in ("", "0")


def traceback_text(error: BaseException) -> str:
    """The full traceback of ``error`` (for ``--debug``)."""
    return "".join(traceback.format_exception(type(error), error, error.__traceback__))

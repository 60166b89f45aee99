"""treeik as a benchmark for optimisers: the frozen, versioned problem suite (``classes``), its
manifest and hash (``write``), the standard report (``report``), the solvers it runs (``solvers``)
and the best-known records (``leaderboard``). ``treeik suite`` and ``treeik bench --suite`` are the
command lines."""

from __future__ import annotations

from treeik.suite.classes import (
    CLASSES,
    INSTANCES,
    VERSION,
    Instance,
    SuiteClass,
    SuiteError,
    find_instance,
    instances,
    load_instance,
)

__all__ = [
    "CLASSES",
    "INSTANCES",
    "VERSION",
    "Instance",
    "SuiteClass",
    "SuiteError",
    "find_instance",
    "instances",
    "load_instance",
]

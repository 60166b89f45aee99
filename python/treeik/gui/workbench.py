"""The workbench's server-wide state: the command-line scenario, the open tabs and the worker
pools. Its own module: the routes (app.py) make it and every tab (tab.py, session.py) reads it,
and it needs nothing of theirs but :class:`OpenTab`."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

from treeik._core import Scenario
from treeik.bundled import DEFAULT_SCENARIO, bundled_path, bundled_scenarios, load_scenario
from treeik.gui import protocol as P
from treeik.gui.pool import Pool, cores


class OpenTab(Protocol):
    """What the workbench asks of an open tab when the server stops."""

    def abort(self) -> None:
        """Fire every cancel token of the tab's work, without waiting for it."""


class Workbench:
    """Server-wide state: the command-line scenario, the run registry, the worker pools.

    ``steps`` computes generations (one thread per core: the cap on generations computed at
    once for the whole server; each tab has at most one under way); ``executor`` does the short
    work the routes and handlers need (parsing, building an engine, snapshots, exports), so a
    long generation never holds up another tab's ``load``."""

    def __init__(self, cli_file: str | None, max_runs: int, idle_timeout: float) -> None:
        self.cli_name: str | None = None
        self.cli_text: str | None = None
        self.default = DEFAULT_SCENARIO  # the bundled scenario the page opens on without a file
        if cli_file is not None and not Path(cli_file).exists() and cli_file in bundled_scenarios():
            self.default = cli_file  # a bundled name, as every command takes one
        elif cli_file is not None:
            path = Path(cli_file)
            sc = load_scenario(path)  # refuses a bad file now, with its line (an unknown name: the names)
            self.cli_text = sc.to_text()
            self.cli_name = path.name
        self.max_runs = max_runs
        self.idle_timeout = idle_timeout
        self.runs: set[OpenTab] = set()
        self.steps = Pool(cores(), "treeik-step")
        self.executor = Pool(max(2, cores()), "treeik-work")

    def shutdown(self) -> None:
        """Fire every run's cancel token and stop the pools without waiting for a generation under way."""
        for run in list(self.runs):
            run.abort()
        self.steps.shutdown(wait=False)
        self.executor.shutdown(wait=False)

    def bundled(self) -> list[str]:
        """Names of the bundled scenarios."""
        return bundled_scenarios()

    def load(self, ref: P.ScenarioRef) -> Scenario:
        """The scenario a reference names; never opens a path coming from the browser."""
        if ref.source == "bundled":
            return Scenario.load(bundled_path(ref.name))
        if ref.source == "cli":
            assert self.cli_text is not None
            return Scenario.parse(self.cli_text, name=ref.name)
        return Scenario.parse(ref.text or "", name=ref.name)

"""``treeik bench``: treeik's presets against CMA-ES and differential evolution, side by side.

Modules: ``baselines`` (the penalised objective, CMA-ES, differential evolution),
``suite`` (the scenarios and budgets), ``runner`` (runs and timing), ``report``
(Markdown tables and the plot). Only ``add_parser`` is imported with the CLI;
the optional ``bench`` extra (cma, scipy, matplotlib) is needed to run.
"""

from __future__ import annotations

from typing import Any


def add_parser(sub: Any) -> None:
    """Register the ``bench`` subcommand on the CLI's subparsers."""
    from treeik.bench.runner import add_parser as _add

    _add(sub)

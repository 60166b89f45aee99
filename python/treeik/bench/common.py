"""What both benchmarks (the solver comparison in ``runner`` and ``scaling``) use: their error and
the line about the machine they ran on."""

from __future__ import annotations

import os
import platform

from treeik._core import TreeikError


class BenchError(TreeikError):
    """The benchmark cannot run as asked (unknown solver, missing package or engine)."""


def environment() -> str:
    """One line about the machine and the package versions."""
    import numpy

    import treeik

    versions = [f"treeik {treeik.__version__}", f"numpy {numpy.__version__}"]
    for mod in ("cma", "scipy"):
        try:
            versions.append(f"{mod} {__import__(mod).__version__}")
        except ImportError:
            pass
    cpu = platform.processor() or platform.machine()
    return f"{os.cpu_count()} CPUs ({cpu}), Python {platform.python_version()}, " + ", ".join(versions)

"""Argument types and exit statuses shared by the command line's subcommands.

``treeik.cli`` and the subcommands that register themselves on it (``treeik.track``) both import
this module, so neither imports the other's private helpers.
"""

from __future__ import annotations

import argparse
import math

from treeik._seed import is_seed

EXIT_OK = 0
EXIT_UNSOLVED = 1
EXIT_INPUT = 2
#: A Python strategy's own code raised (``solve --strategy``): one located line on stderr.
EXIT_STRATEGY = 3


def nonneg_int(text: str) -> int:
    """An integer >= 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must not be negative")
    return v


def seed(text: str) -> int:
    """A seed (see ``treeik._seed``)."""
    v = nonneg_int(text)
    if not is_seed(v):
        raise argparse.ArgumentTypeError("a seed must be below 2**64")
    return v


def positive_float(text: str) -> float:
    """A finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return v

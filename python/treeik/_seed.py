"""The one seed check: a seed is an unsigned 64-bit integer (booleans are not seeds).

Every front end (the Python API, the parameter schema, the CLI, the workbench's messages, sweep
specs and their result rows) asks :func:`is_seed`; each only words the refusal for its own input.
"""

from __future__ import annotations

from typing import Any

#: Largest seed (seeds are unsigned 64-bit integers).
MAX_SEED = 2**64 - 1

#: How every refusal describes a seed.
SEED_RANGE = "an integer in [0, 2**64 - 1]"


def is_seed(v: Any) -> bool:
    """Whether ``v`` is a seed: an ``int`` (not a ``bool``) in ``[0, MAX_SEED]``."""
    return isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= MAX_SEED

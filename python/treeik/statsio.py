"""Writing per-generation statistics as CSV or JSON Lines (chosen by extension)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable
from typing import Any

from treeik._atomic import write_atomic
from treeik._core import STATISTICS_FIELDS, ConfigError, Statistics


def stats_format(path: str | os.PathLike[str]) -> str:
    """``"csv"`` or ``"jsonl"`` from the file's extension; ConfigError otherwise."""
    p = str(path).lower()
    if p.endswith(".csv"):
        return "csv"
    if p.endswith(".jsonl") or p.endswith(".ndjson"):
        return "jsonl"
    raise ConfigError(f"stats: {path}: use a .csv or .jsonl file name")


def _clean(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def stats_text(history: Iterable[Statistics], fmt: str, extra: dict[str, Any] | None = None) -> str:
    """The statistics as CSV (header + one row per generation) or JSON Lines."""
    extra = extra or {}
    rows = [{**extra, **s.to_dict()} for s in history]
    if fmt == "jsonl":
        return "".join(json.dumps({k: _clean(v) for k, v in r.items()}) + "\n" for r in rows)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=[*extra.keys(), *STATISTICS_FIELDS], lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return buf.getvalue()


def write_stats(path: str | os.PathLike[str], history: Iterable[Statistics], extra: dict[str, Any] | None = None) -> None:
    """Write the statistics atomically to ``path`` (format from its extension)."""
    write_atomic(path, stats_text(history, stats_format(path), extra))

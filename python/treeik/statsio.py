"""The one writer (and reader) of per-generation statistics: CSV or JSON Lines, chosen by
extension, columns in the order of ``Statistics.FIELDS`` (``treeik.STATISTICS_FIELDS``)
after any extra columns such as the seed. The CLI, the sweep's histories and the
workbench's exports all write through it (the columns are listed in docs/algorithm.md)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Mapping
from typing import Any

from treeik._atomic import write_atomic
from treeik._core import STATISTICS_FIELDS, ConfigError

#: The columns of a statistics file, in order (extra columns come first).
COLUMNS: tuple[str, ...] = tuple(STATISTICS_FIELDS)


def stats_format(path: str | os.PathLike[str]) -> str:
    """``"csv"`` or ``"jsonl"`` from the file's extension; ConfigError otherwise."""
    p = str(path).lower()
    if p.endswith(".csv"):
        return "csv"
    if p.endswith(".jsonl") or p.endswith(".ndjson"):
        return "jsonl"
    raise ConfigError(f"stats: {path}: use a .csv or .jsonl file name")


def _finite(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def stats_rows(history: Iterable[Any], extra: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """Rows (dicts in column order, non-finite numbers as None) of Statistics objects or of their dicts."""
    extra = dict(extra or {})
    rows = []
    for s in history:
        d = s if isinstance(s, Mapping) else s.to_dict()
        rows.append({**{k: _finite(v) for k, v in extra.items()}, **{k: _finite(d.get(k)) for k in COLUMNS}})
    return rows


def stats_text(history: Iterable[Any], fmt: str, extra: Mapping[str, Any] | None = None) -> str:
    """The statistics as CSV (header + one row per generation, an empty cell for none) or JSON Lines."""
    rows = stats_rows(history, extra)
    if fmt == "jsonl":
        return "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows)
    if fmt != "csv":
        raise ConfigError(f"stats: unknown format {fmt!r}; use csv or jsonl")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*(extra or {}), *COLUMNS])
    for r in rows:
        w.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in r.values()])
    return buf.getvalue()


def write_stats(path: str | os.PathLike[str], history: Iterable[Any], extra: Mapping[str, Any] | None = None) -> None:
    """Write the statistics atomically to ``path`` (format from its extension)."""
    write_atomic(path, stats_text(history, stats_format(path), extra))


def read_stats_csv(path: str | os.PathLike[str]) -> list[dict[str, float | None]]:
    """A statistics CSV back as rows of floats (``None`` for an empty cell)."""
    with open(path, newline="", encoding="utf-8") as f:
        return [{k: (float(v) if v != "" else None) for k, v in r.items()} for r in csv.DictReader(f)]

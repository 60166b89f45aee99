"""Records: the best-known squared score of every suite instance, with the solver and the command that
found it (``leaderboard.csv`` beside this module). The report reads it for "within 1% of best known";
only ``treeik bench --suite ... --update-leaderboard`` changes it, and only where a run beat a record."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from treeik.suite.classes import SuiteError

#: The leaderboard shipped with the package (in a checkout: the tracked file).
DEFAULT = Path(__file__).with_name("leaderboard.csv")

FIELDS = ("suite", "instance", "best_score", "max_distance", "solver", "command")


@dataclass
class Record:
    """The best-known score of one instance and where it came from."""

    suite: str
    instance: str
    best_score: float
    max_distance: float
    solver: str
    command: str


def read(path: str | Path = DEFAULT) -> dict[tuple[str, str], Record]:
    """The records of ``path`` by (suite, instance); a missing file is an empty leaderboard."""
    p = Path(path)
    if not p.exists():
        return {}
    out: dict[tuple[str, str], Record] = {}
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise SuiteError(f"{p}: cannot read the leaderboard: {e}") from None
    reader = csv.DictReader(io.StringIO(text))
    if reader.fieldnames is None or tuple(reader.fieldnames) != FIELDS:
        raise SuiteError(f"{p}:1: the header must be {','.join(FIELDS)}")
    for row in reader:
        try:
            r = Record(
                row["suite"], row["instance"], float(row["best_score"]), float(row["max_distance"]), row["solver"], row["command"]
            )
        except (TypeError, ValueError):
            raise SuiteError(f"{p}:{reader.line_num}: best_score and max_distance must be numbers") from None
        if not (math.isfinite(r.best_score) and r.best_score >= 0):
            raise SuiteError(f"{p}:{reader.line_num}: best_score must be a number >= 0")
        out[(r.suite, r.instance)] = r
    return out


def text(records: Iterable[Record]) -> str:
    """The CSV text of ``records``, sorted by suite and instance."""
    out = io.StringIO()
    w = csv.DictWriter(out, fieldnames=FIELDS, lineterminator="\n")
    w.writeheader()
    for r in sorted(records, key=lambda r: (r.suite, r.instance)):
        d = asdict(r)
        d["best_score"], d["max_distance"] = repr(r.best_score), repr(r.max_distance)
        w.writerow(d)
    return out.getvalue()


#: A run beats a record when its score is lower by more than this share of the record (and 1e-30 absolute),
#: so the last bits of a re-evaluation never churn the file.
MARGIN = 1e-9


def beats(score: float, record: Record | None) -> bool:
    """Whether a feasible pose of squared score ``score`` beats ``record``."""
    return record is None or score < record.best_score * (1 - MARGIN) - 1e-30


def update(rows: Iterable[dict[str, Any]], command: str, path: str | Path = DEFAULT) -> list[Record]:
    """Put into the leaderboard at ``path`` every run of ``rows`` that beat its instance's record (the best
    such run per instance); returns the new records. The file is rewritten only if something changed."""
    from treeik._atomic import write_atomic

    records = read(path)
    changed: list[Record] = []
    for row in rows:
        score = row.get("best_score")
        if score is None:
            continue
        key = (row["suite"], row["instance"])
        if beats(float(score), records.get(key)):
            records[key] = Record(
                row["suite"], row["instance"], float(score), float(row["best_max_distance"]), row["solver"], command
            )
            changed.append(records[key])
    if changed:
        write_atomic(path, text(records.values()))
    return [records[(r.suite, r.instance)] for r in {(c.suite, c.instance): c for c in changed}.values()]


def initial(version: str) -> list[Record]:
    """The first records of suite ``version``: every instance's reference pose (exact, or the generator's pose
    from before its targets were moved)."""
    from treeik.suite.write import build

    manifest, _ = build(version)
    return [
        Record(version, e["name"], float(e["reference_score"]), float(e["reference_max_distance"]), "reference", e["command"])
        for e in manifest["instances"]
    ]

"""The results folder of a sweep: ``runs.jsonl`` (one row per finished run, appended,
flushed and fsynced by the driver alone), ``histories/<run id>.csv`` (written atomically)
and a copy of the spec. A killed sweep leaves at most a truncated last line, which is
dropped when the folder is opened again."""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from treeik._atomic import write_atomic
from treeik._core import TreeikError
from treeik._files import MAX_HISTORY_BYTES, MAX_RUNS_BYTES, InputError, cut, json_int, read_input
from treeik.statsio import stats_text

RUNS = "runs.jsonl"
HISTORIES = "histories"
SPEC_COPY = "spec.toml"
LOG = "sweep.log"


class StoreError(TreeikError):
    """A results folder that cannot be read or written."""


def read_rows(folder: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Rows of ``folder/runs.jsonl``, first row per run id; a truncated last line is ignored."""
    rows, _ = _scan(Path(folder) / RUNS)
    return rows


def _scan(path: Path) -> tuple[list[dict[str, Any]], int]:
    """Rows of a runs file and the byte length of its intact part (everything up to the last whole row)."""
    if not path.exists():
        return [], 0
    data = _read(path, MAX_RUNS_BYTES)
    rows: list[dict[str, Any]] = []
    seen: set[str] = set()
    good = 0
    pos = 0
    lineno = 0
    while pos < len(data):
        end = data.find(b"\n", pos)
        lineno += 1
        last = end == -1
        chunk = data[pos:] if last else data[pos:end]
        try:
            row = json.loads(chunk) if chunk.strip() else None
        except (json.JSONDecodeError, UnicodeDecodeError):
            if last or not data[end + 1 :].strip():
                break  # a row cut off by a kill: drop it, the run will be done again
            raise StoreError(f"{path}:{lineno}: not a JSON row; the file was edited or damaged") from None
        if last:
            break  # no newline yet: the write of this row did not finish
        if row is not None:
            if not isinstance(row, dict) or "run_id" not in row:
                raise StoreError(f"{path}:{lineno}: a row without a run_id")
            if row["run_id"] not in seen:
                seen.add(row["run_id"])
                rows.append(row)
        pos = end + 1
        good = pos
    return rows, good


class RunStore:
    """Writer of a results folder; only the sweep's driver process holds one."""

    @staticmethod
    def check(folder: str | os.PathLike[str], *, resume: bool = False) -> None:
        """Raise ``StoreError`` if ``folder`` holds finished runs and ``resume`` is not set."""
        rows, _ = _scan(Path(folder) / RUNS)
        if rows and not resume:
            raise StoreError(
                f"{folder}: already holds {len(rows)} finished runs; pass --resume to continue "
                f"that sweep, or choose another --out folder"
            )

    def __init__(self, folder: str | os.PathLike[str], *, resume: bool = False) -> None:
        self.check(folder, resume=resume)
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        (self.folder / HISTORIES).mkdir(exist_ok=True)
        runs = self.folder / RUNS
        rows, good = _scan(runs)
        if runs.exists() and runs.stat().st_size != good:
            with open(runs, "r+b") as f:  # cut the half-written last row so the next append starts a line
                f.truncate(good)
                f.flush()
                os.fsync(f.fileno())
        self.done: set[str] = {r["run_id"] for r in rows}
        self._file = open(runs, "ab")  # noqa: SIM115 - kept open for the whole sweep
        self._log = open(self.folder / LOG, "a", encoding="utf-8")  # noqa: SIM115

    def write_spec(self, text: str) -> None:
        """Keep a copy of the specification beside the results."""
        write_atomic(self.folder / SPEC_COPY, text)

    def log(self, message: str) -> None:
        """Append one line to ``sweep.log``."""
        self._log.write(message.rstrip("\n") + "\n")
        self._log.flush()

    def add(self, row: dict[str, Any], history: Sequence[dict[str, Any]] | None) -> bool:
        """Store a finished run (history first, unless None, then its row); ``False`` if the run id is already
        stored."""
        run_id = row["run_id"]
        if run_id in self.done:
            return False
        if history is not None:
            write_atomic(self.folder / HISTORIES / f"{run_id}.csv", history_csv(history))
        line = json.dumps(row, sort_keys=True, separators=(",", ":"), allow_nan=False) + "\n"
        self._file.write(line.encode("utf-8"))
        self._file.flush()
        os.fsync(self._file.fileno())
        self.done.add(run_id)
        return True

    def close(self) -> None:
        """Close the files."""
        self._file.close()
        self._log.close()

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def history_csv(history: Sequence[Any]) -> str:
    """Per-generation statistics as CSV text: the one statistics writer (``treeik.statsio``)."""
    return stats_text(history, "csv")


def _read(path: Path, limit: int) -> bytes:
    try:
        return read_input(path, limit)
    except InputError as e:
        raise StoreError(str(e)) from None


def scan_rows(folder: str | os.PathLike[str]) -> tuple[list[tuple[int, Any]], list[str]]:
    """Every complete line of ``folder/runs.jsonl`` as ``(line number, parsed JSON)``, and a
    ``FILE:LINE: message`` for each line that is not JSON; nothing is checked beyond that, nothing raises
    but a file that cannot be read at all (``StoreError``). A truncated last line is ignored."""
    path = Path(folder) / RUNS
    data = _read(path, MAX_RUNS_BYTES)
    out: list[tuple[int, Any]] = []
    problems: list[str] = []
    lines = data.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    elif lines:
        lines.pop()  # no newline yet: the write of this row did not finish
    for lineno, chunk in enumerate(lines, 1):
        if not chunk.strip():
            continue
        try:
            out.append((lineno, json.loads(chunk, parse_int=json_int)))
        except UnicodeDecodeError:
            problems.append(f"{path}:{lineno}: not UTF-8 text")
        except json.JSONDecodeError as e:
            problems.append(f"{path}:{lineno}: not a JSON row ({e.msg})")
        except (ValueError, RecursionError) as e:
            problems.append(f"{path}:{lineno}: not a JSON row ({cut(e, 80)})")
    return out, problems


def history_path(folder: str | os.PathLike[str], run_id: str) -> Path:
    """Where the history of run ``run_id`` is kept."""
    return Path(folder) / HISTORIES / f"{run_id}.csv"


def read_history(folder: str | os.PathLike[str], run_id: str) -> list[dict[str, float | None]]:
    """The per-generation statistics of one run, as floats (``None`` for an empty cell).

    A missing file raises ``FileNotFoundError``; a damaged one (not text, not CSV, a cell that is not a
    number, a row longer than the header) ``StoreError`` with ``FILE:LINE``."""
    path = history_path(folder, run_id)
    if not path.exists():
        raise FileNotFoundError(2, "No such file or directory", str(path))
    try:
        text = _read(path, MAX_HISTORY_BYTES).decode("utf-8")
    except UnicodeDecodeError:
        raise StoreError(f"{path}: not UTF-8 text (a damaged or binary file)") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    out: list[dict[str, float | None]] = []
    try:
        header = next(reader, None)
        if header is None:
            return out
        for cells in reader:
            line = reader.line_num
            if len(cells) > len(header):
                raise StoreError(f"{path}:{line}: {len(cells)} cells but the header names {len(header)} columns")
            row: dict[str, float | None] = {}
            for col, v in zip(header, cells, strict=False):
                if v == "":
                    row[col] = None
                    continue
                try:
                    x = float(v)
                except ValueError:
                    raise StoreError(f"{path}:{line}: column {cut(col)!r}: {cut(v)!r} is not a number") from None
                row[col] = x
            out.append(row)
    except csv.Error as e:
        raise StoreError(f"{path}:{reader.line_num}: not CSV ({e})") from None
    return out


def iter_histories(
    folder: str | os.PathLike[str], rows: Sequence[dict[str, Any]]
) -> Iterator[tuple[dict[str, Any], list[dict[str, float | None]]]]:
    """Each row with its history (rows whose history file is missing are skipped)."""
    for row in rows:
        try:
            yield row, read_history(folder, row["run_id"])
        except FileNotFoundError:
            continue

"""The output files of a ``treeik run`` remembered inside its checkpoint, so that ``run --resume``
goes on writing the same statistics file (and the same checkpoint) unless told otherwise.

They travel as one extra top-level key written first in the checkpoint's JSON object
(``{"treeik_run_files": {...}, ...rest of the engine's checkpoint}``) and are
passed over when the engine reads the text (it refuses other unknown keys). Only the text's first bytes are
touched, so this works whatever the engine's own checkpoint format holds, and costs nothing for
a large checkpoint (no copy of its text, written or read)."""

from __future__ import annotations

import json
import re
from typing import Any

from treeik._core import DocumentError

KEY = "treeik_run_files"
_PREFIX = '{"' + KEY + '":'
#: The start of a checkpoint that remembers its files, whitespace allowed.
_HEAD = re.compile(rb'[ \t\r\n]*\{[ \t\r\n]*"' + KEY.encode() + rb'"[ \t\r\n]*:[ \t\r\n]*')

#: Longest remembered entry (JSON text) read back.
_MAX_ENTRY = 64 * 1024


def inject(checkpoint: str, files: dict[str, Any] | None) -> str:
    """``checkpoint`` (a JSON object's text) with ``files`` added as its first key (unchanged if ``None``)."""
    if not files:
        return checkpoint
    body = checkpoint.lstrip()
    if not body.startswith("{"):
        return checkpoint
    rest = body[1:].lstrip()
    sep = "" if rest.startswith("}") else ","
    return _PREFIX + json.dumps(files, sort_keys=True, allow_nan=False) + sep + rest


class _Duplicate(Exception):
    """A JSON object with a repeated key."""


def _unique(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            from treeik._files import cut

            raise _Duplicate(cut(repr(k)))
        out[k] = v
    return out


def read(data: bytes, source: str = "checkpoint") -> dict[str, Any] | None:
    """The remembered files at the start of a checkpoint file's bytes (None: there are none).

    Only the first bytes are read; the engine then passes over the member (its load's ``skip``),
    so a large checkpoint is never copied. Bytes that are not UTF-8 are left for the engine to refuse."""
    # As written ('{"treeik_run_files":'), or re-spaced by another tool (json.dumps, jq, an editor).
    head = _HEAD.match(data, 0, 4096)
    if head is None:
        return None
    at = head.end()
    text = data[at : at + 4 * _MAX_ENTRY].decode("utf-8", errors="replace")
    try:
        files, _ = json.JSONDecoder(object_pairs_hook=_unique).raw_decode(text[:_MAX_ENTRY])
    except _Duplicate as e:
        raise DocumentError(f"{source}: field {KEY!r}: duplicate key {e}") from None
    except (ValueError, RecursionError):
        raise DocumentError(f"{source}: field {KEY!r} is not valid JSON") from None
    if not isinstance(files, dict):
        raise DocumentError(f"{source}: field {KEY!r} must be an object")
    return files


def stats_path(files: dict[str, Any] | None) -> str | None:
    """The statistics file a run was started with, if it is a usable name."""
    v = (files or {}).get("stats")
    return v if isinstance(v, str) and v and "\0" not in v else None


def refuse_stats(stats: str, checkpoint: str) -> str | None:
    """Why a resume of ``checkpoint`` must not write the statistics file ``stats`` the checkpoint names
    (None: it may). A checkpoint never chooses where output goes: the file must lie in the checkpoint's
    own folder, have a statistics extension (``.csv``, ``.jsonl``), and be new or a statistics file
    already (its first line a treeik statistics header or row), so a shared checkpoint cannot replace
    any other file."""
    import os

    from treeik.statsio import COLUMNS

    if not os.path.isabs(stats):
        return "which is not an absolute path"
    folder = os.path.dirname(os.path.realpath(checkpoint))
    target = os.path.realpath(stats)
    if os.path.dirname(target) != folder:
        return "which is not in the checkpoint's folder"
    if not target.lower().endswith((".csv", ".jsonl")):
        return "which is not a .csv or .jsonl file"
    if not os.path.lexists(stats):
        return None
    if not os.path.isfile(target):
        return "which is not a regular file"
    try:
        with open(target, "rb") as f:
            head = f.readline(64 * 1024).decode("utf-8").strip()
    except (OSError, UnicodeDecodeError):
        return "which cannot be read as a statistics file"
    if target.lower().endswith(".csv"):
        fields = head.split(",")
        ok = fields[-len(COLUMNS) :] == list(COLUMNS)
    else:
        try:
            row = json.loads(head)
        except ValueError:
            row = None
        ok = isinstance(row, dict) and all(c in row for c in COLUMNS)
    return None if ok else "which is not a statistics file of a run"


def wrote_checkpoint(files: dict[str, Any] | None) -> bool:
    """Whether the run was writing its checkpoint (to the file it is resumed from)."""
    return (files or {}).get("checkpoint") is True


def checkpoint_every(files: dict[str, Any] | None) -> int | None:
    """The ``--checkpoint-every`` the run was started with."""
    v = (files or {}).get("checkpoint_every")
    return v if isinstance(v, int) and not isinstance(v, bool) and 0 < v < 2**63 else None

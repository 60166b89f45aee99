"""Bounded fuzzing of every reader a user's file reaches from Python: the
scenario parser, the solution JSON reader and the checkpoint reader. Each input
either gives a result or is refused with a treeik exception; nothing else
escapes (no TypeError, KeyError, RecursionError, PanicException ...)."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import pytest
import treeik
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from treeik import DocumentError, Engine, Scenario, ScenarioError, TreeikError
from treeik.solution import parse_solution, read_solution

#: Examples per test; ``TREEIK_FUZZ_EXAMPLES=5000 pytest tests/test_fuzz.py`` fuzzes longer.
FUZZ = settings(
    max_examples=int(os.environ.get("TREEIK_FUZZ_EXAMPLES", "120")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

REPORT = treeik.load_scenario("report-example")
REPORT_TEXT = treeik.bundled_path("report-example").read_text()
SOLUTION_TEXT = treeik.bundled_path("report-example").with_suffix(".solution.json").read_text()


def _checkpoint_text() -> str:
    e = Engine(REPORT, preset="seed", seed=3, population=8, tournament=2)
    e.step(2)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "c.json"
        e.save(p)
        return p.read_text()


CHECKPOINT_TEXT = _checkpoint_text()

#: JSON-ish values: what a JSON reader can hand over, plus numbers JSON cannot hold.
scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
    | st.sampled_from(["L", "R", "LL", "X", "", "linear", "treeik-checkpoint-1"])
)
json_values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner, max_size=5),
    max_leaves=20,
)


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every location (key/index chain) inside a JSON document."""
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


def _replace(doc: Any, where: tuple[Any, ...], value: Any) -> Any:
    if not where:
        return value
    head, *rest = where
    copy = dict(doc) if isinstance(doc, dict) else list(doc)
    copy[head] = _replace(doc[head], tuple(rest), value)
    return copy


def _mutate_json(text: str, data: st.DataObject) -> str:
    """The document with 1-3 values replaced, dropped or duplicated."""
    doc = json.loads(text)
    for _ in range(data.draw(st.integers(1, 3))):
        spots = _paths(doc)
        where = data.draw(st.sampled_from(spots))
        action = data.draw(st.sampled_from(["replace", "drop", "extra"]))
        if action == "replace" or not where:
            doc = _replace(doc, where, data.draw(json_values))
        elif action == "drop":
            parent = doc
            for k in where[:-1]:
                parent = parent[k]
            parent = dict(parent) if isinstance(parent, dict) else list(parent)
            del parent[where[-1]]
            doc = _replace(doc, where[:-1], parent)
        else:
            target = doc
            for k in where:
                target = target[k]
            if isinstance(target, dict):
                target = {**target, "extra": data.draw(json_values)}
            elif isinstance(target, list):
                target = [*target, data.draw(json_values)]
            doc = _replace(doc, where, target)
    return json.dumps(doc, allow_nan=True)


def _mutate_bytes(text: str, data: st.DataObject) -> bytes:
    """The text with bytes flipped, a slice cut out, or truncated."""
    b = bytearray(text.encode())
    for _ in range(data.draw(st.integers(1, 4))):
        kind = data.draw(st.sampled_from(["flip", "cut", "truncate", "insert"]))
        i = data.draw(st.integers(0, max(len(b) - 1, 0)))
        if kind == "flip" and b:
            b[i] ^= 1 << data.draw(st.integers(0, 7))
        elif kind == "cut":
            del b[i : i + data.draw(st.integers(1, 40))]
        elif kind == "truncate":
            del b[i:]
        else:
            b[i:i] = data.draw(st.sampled_from([b"[", b"{", b'"', b"NaN", b"1e999", b"-", b"\xff", b"\x00"]))
    return bytes(b)


# ---------------------------------------------------------------- scenarios


def _check_scenario(data: bytes) -> None:
    lines = max(data.count(b"\n") + (0 if data.endswith(b"\n") else 1), 1)
    try:
        sc = Scenario.parse(data, name="fuzz.txt")
    except ScenarioError as e:
        assert str(e).startswith(f"fuzz.txt:{e.line}: ")
        assert len(str(e)) > len(f"fuzz.txt:{e.line}: ")
        assert 1 <= e.line <= lines
        return
    assert Scenario.parse(sc.to_text()) == sc


@FUZZ
@given(st.data())
def test_mutated_scenario_parses_or_is_located(data: st.DataObject) -> None:
    _check_scenario(_mutate_bytes(REPORT_TEXT, data))


@FUZZ
@given(st.binary(max_size=300) | st.text(alphabet="0123456789 .,-LR\n\r\t#e", max_size=300).map(str.encode))
def test_random_scenario_bytes(data: bytes) -> None:
    _check_scenario(data)


# ---------------------------------------------------------------- solutions


def _check_solution(doc: Any) -> None:
    try:
        angles = parse_solution(doc, REPORT)
    except DocumentError as e:
        assert str(e)
        return
    assert len(angles) == REPORT.dof
    assert all(isinstance(a, float) and math.isfinite(a) for a in angles)


@FUZZ
@given(json_values)
def test_random_solution_documents(doc: Any) -> None:
    _check_solution(doc)


@FUZZ
@given(st.data())
def test_mutated_solution_documents(data: st.DataObject) -> None:
    _check_solution(json.loads(_mutate_json(SOLUTION_TEXT, data)))


@FUZZ
@given(st.data())
def test_mutated_solution_files(tmp_path: Path, data: st.DataObject) -> None:
    p = tmp_path / "s.json"
    p.write_bytes(_mutate_bytes(SOLUTION_TEXT, data))
    try:
        angles = read_solution(p, REPORT)
    except DocumentError as e:
        assert str(p) in str(e)
        return
    assert len(angles) == REPORT.dof


def test_deeply_nested_solution_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "deep.json"
    p.write_text("[" * 200_000 + "]" * 200_000)
    with pytest.raises(DocumentError, match="deep.json"):
        read_solution(p, REPORT)


# -------------------------------------------------------------- checkpoints


def _check_checkpoint(tmp_path: Path, content: bytes) -> None:
    p = tmp_path / "c.json"
    p.write_bytes(content)
    for scenario in (None, REPORT):
        try:
            e = Engine.load(p, scenario)
        except TreeikError as err:
            assert str(p) in str(err) or type(err) is not DocumentError, str(err)
            continue
        # Whatever is accepted must also run on.
        e.step(1)
        assert len(e.population) == e.config["population"]


@FUZZ
@given(st.data())
def test_mutated_checkpoint_documents(tmp_path: Path, data: st.DataObject) -> None:
    _check_checkpoint(tmp_path, _mutate_json(CHECKPOINT_TEXT, data).encode())


@FUZZ
@given(st.data())
def test_mutated_checkpoint_bytes(tmp_path: Path, data: st.DataObject) -> None:
    _check_checkpoint(tmp_path, _mutate_bytes(CHECKPOINT_TEXT, data))


@FUZZ
@given(json_values)
def test_random_checkpoint_documents(tmp_path: Path, doc: Any) -> None:
    _check_checkpoint(tmp_path, json.dumps(doc, allow_nan=True).encode())

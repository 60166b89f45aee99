"""Scenario files through the Python API: refusals with file and line, the
accepted quirks, limits, properties and the text round trip."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest
import treeik
from conftest import BASE, REFUSALS, with_line
from hypothesis import given, settings
from hypothesis import strategies as st
from treeik import Scenario, ScenarioError, TreeikError


@pytest.mark.parametrize(("case", "content", "line", "fragment"), REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusal_via_parse(case: str, content: str | bytes, line: int, fragment: str) -> None:
    with pytest.raises(ScenarioError) as info:
        Scenario.parse(content, name="bad.txt")
    e = info.value
    assert (e.file, e.line) == ("bad.txt", line)
    assert str(e).startswith(f"bad.txt:{line}: ")
    assert fragment in str(e)


@pytest.mark.parametrize(("case", "content", "line", "fragment"), REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusal_via_load(write, case: str, content: str | bytes, line: int, fragment: str) -> None:
    path = write("bad.txt", content)
    with pytest.raises(ScenarioError) as info:
        Scenario.load(path)
    assert (info.value.file, info.value.line) == (str(path), line)
    assert str(info.value) == f"{path}:{line}: {str(info.value).split(': ', 1)[1]}"
    assert fragment in str(info.value)


def test_errors_are_value_errors() -> None:
    with pytest.raises(ValueError):
        Scenario.parse("")
    assert issubclass(ScenarioError, TreeikError)
    with pytest.raises(ScenarioError) as info:
        Scenario.parse("")
    assert info.value.file == "<string>"


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError) as info:
        Scenario.load(tmp_path / "nope.txt")
    assert info.value.file == str(tmp_path / "nope.txt")
    with pytest.raises(ScenarioError, match="directory"):
        Scenario.load(tmp_path)


def test_two_million_leaves_are_refused_at_the_target_limit(write) -> None:
    # Two million targets then a full tree's first edges: refused at target 65,537
    # long before the file is read to the end.
    lines = ["3000", "3000", "1500 1500"]
    lines += [f"{i % 3000} {i // 3000}" for i in range(2_000_000)]
    lines += ["L 1 0 360", "R 1 0 360"]
    path = write("huge.txt", "\n".join(lines) + "\n")
    with pytest.raises(ScenarioError) as info:
        Scenario.load(path)
    assert info.value.line == 3 + 65_536 + 1
    assert "too many targets: the limit is 65536" in str(info.value)


def test_too_many_edges_are_refused_at_the_edge_limit() -> None:
    paths = [
        format(b, f"0{d}b").replace("0", "L").replace("1", "R") for d in range(1, 18) for b in range(1 << d)
    ]
    text = "10\n10\n5 5\n1 1\n" + "".join(f"{p} 1 0 360\n" for p in paths[:70_000])
    with pytest.raises(ScenarioError) as info:
        Scenario.parse(text)
    assert info.value.line == 4 + 65_536 + 1
    assert "too many edges: the limit is 65536" in str(info.value)


def test_too_many_obstacles() -> None:
    text = BASE + "".join(f"{i % 8} 0 {i % 8} 1\n" for i in range(100_001))
    with pytest.raises(ScenarioError) as info:
        Scenario.parse(text)
    assert info.value.line == 15 + 100_000 - 1
    assert "too many obstacles: the limit is 100000" in str(info.value)


def test_file_over_64_mib_is_refused_by_its_size(tmp_path: Path) -> None:
    path = tmp_path / "sparse.txt"
    with open(path, "wb") as f:
        f.truncate(1 << 40)  # sparse: 1 TiB that is never read
    assert os.path.getsize(path) == 1 << 40
    with pytest.raises(ScenarioError) as info:
        Scenario.load(path)
    assert info.value.line == 1
    assert f"file is {1 << 40} bytes, larger than the limit of {64 << 20} bytes (64 MiB)" in str(info.value)


def test_text_over_64_mib_is_refused() -> None:
    with pytest.raises(ScenarioError, match="64 MiB"):
        Scenario.parse(b"#" * (64 * 1024 * 1024 + 1))


QUIRKS = {
    "CRLF": BASE.replace("\n", "\r\n").encode(),
    "BOM": b"\xef\xbb\xbf" + BASE.encode(),
    "tabs and spaces": "\n".join(
        "  \t" + ln.replace(" ", " \t  ") + "\t " for ln in BASE.splitlines()
    ).encode(),
    "blank lines": ("\n\n" + BASE.replace("\n", "\n \t \n\n") + "\n  \n").encode(),
    "decimal commas": BASE.replace("3 5\n", "3,0 5,00\n").replace("RR 1 0 360", "RR 1,0 0,0 360,0").encode(),
    "Windows-1250 comments": (
        b"# Scenariusz: \xb9\xe6\xea\xb3\xf1\xf3\x9c\x9f\xbf \xa5\xc6\xca\xa3\xd1\xd3\x8c\x8f\xaf\r\n"
        + BASE.replace("L 4 0 360\n", "  # kraw\xeadzie\nL 4 0 360\n", 1).encode("latin-1")
    ),
    "real board size": BASE.replace("8\n6\n", "8.0\n6.000\n", 1).encode(),
    "all at once": b"\xef\xbb\xbf# \xb3\xf3d\xbc\r\n"
    + "\r\n".join(
        "\t" + ln.replace(" ", "\t ") + "  " for ln in BASE.replace("3 5", "3,0 5").splitlines()
    ).encode()
    + b"\r\n\r\n",
}


@pytest.mark.parametrize("quirk", list(QUIRKS))
def test_quirks_are_accepted(quirk: str) -> None:
    reference = Scenario.parse(BASE)
    sc = Scenario.parse(QUIRKS[quirk])
    assert sc == reference
    assert sc.start == (3.0, 5.0)
    assert sc.targets == [(1.0, 1.0), (5.0, 1.0), (6.0, 1.0), (7.0, 5.0)]


def test_quirky_file_loads_from_disk(write) -> None:
    sc = Scenario.load(write("quirky.txt", QUIRKS["all at once"]))
    assert sc == Scenario.parse(BASE)


def test_decimal_comma_is_a_decimal_separator() -> None:
    sc = Scenario.parse(with_line(9, "LL 1,5 -22,5 22,5"))
    ll = sc.edges[sc.paths.index("LL")]
    assert (ll.length, ll.min, ll.max, ll.free) == (1.5, -22.5, 22.5, False)


@pytest.mark.parametrize(("width", "value"), [("8", 8.0), ("8.5", 8.5), ("8,25", 8.25), ("1e1", 10.0)])
def test_integer_and_real_board_sizes(width: str, value: float) -> None:
    assert Scenario.parse(with_line(1, width)).width == value


def test_edge_lines_in_any_order() -> None:
    lines = BASE.splitlines()
    head, edges, tail = lines[:7], lines[7:13], lines[13:]
    reference = Scenario.parse(BASE)
    for k in range(len(edges)):
        order = edges[k:] + edges[:k]
        for o in (order, order[::-1]):
            sc = Scenario.parse("\n".join(head + o + tail))
            assert sc == reference
            assert sc.paths == ["L", "LL", "LR", "R", "RL", "RR"]
            assert sc.leaves == ["LL", "LR", "RL", "RR"]


def test_properties_of_the_report_example() -> None:
    sc = treeik.load_scenario("report-example")
    assert sc.board == (8.0, 6.0)
    assert (sc.width, sc.height) == (8.0, 6.0)
    assert sc.start == (3.0, 5.0)
    assert sc.targets == [(1.0, 1.0), (5.0, 1.0), (6.0, 1.0), (7.0, 5.0)]
    assert sc.paths == ["L", "LL", "LR", "R", "RL", "RR"]
    assert sc.leaves == ["LL", "LR", "RL", "RR"]
    assert [(e.path, e.length, e.min, e.max, e.free, e.depth, e.leaf) for e in sc.edges] == [
        ("L", 4.0, 0.0, 360.0, True, 1, False),
        ("LL", 2.0, 0.0, 360.0, True, 2, True),
        ("LR", 2.0, 0.0, 360.0, True, 2, True),
        ("R", 3.0, 0.0, 360.0, True, 1, False),
        ("RL", 4.0, 0.0, 360.0, True, 2, True),
        ("RR", 1.0, 0.0, 360.0, True, 2, True),
    ]
    assert (sc.depth, sc.dof) == (2, 6)
    assert len(sc.obstacles) == 11
    assert sc.obstacles[0] == (1.0, 2.0, 2.0, 2.0)
    assert sc.walls == [
        (0.0, 0.0, 8.0, 0.0),
        (8.0, 0.0, 8.0, 6.0),
        (8.0, 6.0, 0.0, 6.0),
        (0.0, 6.0, 0.0, 0.0),
    ]
    assert sc.reach == [6.0, 6.0, 7.0, 4.0]
    assert sc.unreachable_leaves == []
    # Read-only.
    with pytest.raises(AttributeError):
        sc.width = 9.0  # type: ignore[misc]


def test_unreachable_leaves_of_the_bundled_scenario() -> None:
    sc = treeik.load_scenario("unreachable")
    assert sc.unreachable_leaves == ["LL"]


@pytest.mark.parametrize("name", treeik.bundled_scenarios())
def test_bundled_scenarios_parse_and_round_trip(name: str) -> None:
    sc = treeik.load_scenario(name)
    assert treeik.bundled_path(name).read_text(encoding="ascii").startswith("#")  # a header comment
    back = Scenario.parse(sc.to_text())
    assert back == sc
    assert back.to_text().splitlines()[1:] == sc.to_text().splitlines()[1:]


def test_bundled_names() -> None:
    assert treeik.bundled_scenarios() == [
        "chain-and-unbalanced",
        "deep-tree",
        "joint-limits",
        "narrow-passage",
        "report-example",
        "unreachable",
    ]
    with pytest.raises(ScenarioError, match="choose one of: chain-and-unbalanced"):
        treeik.bundled_path("nope")


# --- round trip over random valid scenarios ------------------------------------------------

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@st.composite
def scenarios(draw: st.DrawFn) -> str:
    """Text of a random valid scenario (edge lines in a random order)."""
    paths: list[str] = [draw(st.sampled_from(["L", "R"]))]
    for _ in range(draw(st.integers(0, 20))):
        parent = draw(st.sampled_from(["", *paths]))
        child = parent + draw(st.sampled_from("LR"))
        if child not in paths:
            paths.append(child)
    leaves = [p for p in paths if p + "L" not in paths and p + "R" not in paths]
    w = draw(st.floats(min_value=1e-3, max_value=1e6))
    h = draw(st.floats(min_value=1e-3, max_value=1e6))
    sx = draw(st.floats(min_value=0, max_value=w))
    sy = draw(st.floats(min_value=0, max_value=h))
    lines = [repr(w), repr(h), f"{sx!r} {sy!r}"]
    lines += [f"{draw(finite)!r} {draw(finite)!r}" for _ in leaves]
    order = draw(st.permutations(paths))
    for p in order:
        length = draw(st.floats(min_value=1e-6, max_value=1e3))
        lo = draw(st.floats(min_value=-720, max_value=720))
        hi = lo + draw(st.floats(min_value=0, max_value=720))
        lines.append(f"{p} {length!r} {lo!r} {hi!r}")
    for _ in range(draw(st.integers(0, 8))):
        lines.append(" ".join(repr(draw(finite)) for _ in range(4)))
    return "\n".join(lines) + "\n"


@settings(max_examples=150, deadline=None)
@given(scenarios())
def test_round_trip_property(text: str) -> None:
    sc = Scenario.parse(text)
    back = Scenario.parse(sc.to_text())
    assert back == sc
    assert back.edges and [e.path for e in back.edges] == sorted(e.path for e in sc.edges)
    for a, b in zip(sc.edges, back.edges, strict=True):
        assert (a.length, a.min, a.max) == (b.length, b.min, b.max)
    assert all(math.isfinite(v) for o in back.obstacles for v in o)

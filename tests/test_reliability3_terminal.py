"""Round three, terminal safety (issue 25): every printed name is escaped (no raw ESC, BEL, CR
or C1 code from a user's file name reaches the terminal), every number in a message is printed in
bounded form, and ``validate`` caps repeated warnings."""

from __future__ import annotations

import json
from pathlib import Path

from conftest import BASE

EVIL = "a\x1b]0;pwned\x07\x1b[2J\x9b31m\rb"
RAW = ("\x1b", "\x07", "\x9b", "\r")


def _clean(text: str) -> bool:
    return not any(c in text for c in RAW)


def test_wrote_names_are_escaped(cli, tmp_path: Path) -> None:
    out = tmp_path / f"{EVIL}.svg"
    r = cli("render", "report-example", "-o", out)
    assert r.returncode == 0, r.stderr
    assert _clean(r.stderr) and r"a\x1b]0;pwned\x07\x1b[2J\x9b31m\x0db.svg" in r.stderr, repr(r.stderr)
    assert out.exists()
    r = cli("solve", "--seed", "1", "-o", tmp_path / f"{EVIL}.json")
    assert r.returncode == 0 and _clean(r.stderr + r.stdout), repr(r.stderr)
    r = cli("generate", "--depth", "2", "--seed", "1", "-o", tmp_path / f"{EVIL}.txt")
    assert r.returncode == 0 and _clean(r.stderr) and "wrote" in r.stderr, repr(r.stderr)


def test_frames_and_resume_messages_escape_names(cli, tmp_path: Path) -> None:
    frames = tmp_path / f"{EVIL}.jsonl"
    frames.write_text(json.dumps({"angles": [180, 90, 270, 90, 90, 1e308]}) + "\n")
    r = cli("render", "report-example", "--animation", frames, "-o", "a.svg")
    assert r.returncode == 2 and _clean(r.stderr), repr(r.stderr)
    r = cli("run", "report-example", "--preset", "report", "--population", "8", "--tournament", "2", "--seed", "1",
            "--generations", "1", "--checkpoint", f"{EVIL}.json", "--stats", f"{EVIL}.csv")  # fmt: skip
    assert r.returncode == 0, r.stderr
    r = cli("run", "--resume", f"{EVIL}.json", "--generations", "1")
    assert r.returncode == 0 and _clean(r.stderr + r.stdout) and "as the run did" in r.stderr, repr(r.stderr)


def test_validate_caps_repeated_warnings(cli, tmp_path: Path) -> None:
    """A tree whose 64 leaves all have a target out of reach: 20 warnings and one line for the rest,
    not one line per leaf."""
    lines = ["100", "100", "50 50"] + ["99 99"] * 64
    paths = [""]
    for _ in range(6):
        paths = [p + c for p in paths for c in "LR"]
    every = [p[:k] for p in paths for k in range(1, 7)]
    lines += [f"{p} 1 0 360" for p in dict.fromkeys(every)]
    (tmp_path / "far.txt").write_text("\n".join(lines) + "\n")
    r = cli("validate", "far.txt")
    assert r.returncode == 0, r.stderr
    warnings = r.stderr.splitlines()
    assert len(warnings) == 21, r.stderr
    assert warnings[-1] == "far.txt: warning: and 44 more targets out of reach (64 of 64 in all)"
    (tmp_path / "near.txt").write_text(BASE)  # the control: no warning at all
    r = cli("validate", "near.txt")
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_numbers_in_argument_errors_are_bounded(cli) -> None:
    for args in (["track", "report-example", "circle", "--fps", "1e308"], ["run", "report-example", "--generations", "1",
                 "--infeasible-share", "1e308"]):  # fmt: skip
        r = cli(*args)
        assert r.returncode == 2 and ("1e308" in r.stderr or "1e+308" in r.stderr), r.stderr[:300]
        assert "0" * 40 not in r.stderr and len(r.stderr.splitlines()[0]) < 120, r.stderr[:300]

"""The command line as a user expects it (issue 22): bundled scenario names everywhere, ``run`` never
silently replacing an earlier run, one meaning per flag, conflicting options refused, the reason of an
argument error first with the subcommand's own usage, and interrupt messages that say the next step."""

from __future__ import annotations

import json
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import treeik
from treeik import cli, driver

Cli = Callable[..., subprocess.CompletedProcess[str]]
ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "args",
    [
        ["solve", "report-example", "--max-generations", "2"],
        ["run", "report-example", "--generations", "2"],
        ["validate", "report-example", "deep-tree"],
    ],
)
def test_bundled_scenario_names_are_accepted_by_every_command_that_reads_a_scenario(cli: Cli, args: list[str]) -> None:
    r = cli(*args)
    assert r.returncode == 0, r.stderr
    assert "report-example" in r.stdout and "No such file" not in r.stderr


def test_an_unknown_bundled_name_lists_the_names(cli: Cli) -> None:
    r = cli("validate", "no-such-scenario")
    assert r.returncode == 2
    assert "no bundled scenario named 'no-such-scenario'" in r.stderr and "report-example" in r.stderr


def test_run_refuses_to_overwrite_an_earlier_run_and_says_how_to_resume(cli: Cli, tmp_path: Path) -> None:
    first = ["run", "report-example", "--seed", "1", "--generations", "3", "--stats", "r.csv", "--checkpoint", "r.ckpt"]
    assert cli(*first).returncode == 0
    stats, ckpt = (tmp_path / "r.csv").read_text(), (tmp_path / "r.ckpt").read_text()
    r = cli(*first)
    assert r.returncode == 2
    assert "r.ckpt (the checkpoint of an earlier run) and r.csv (the statistics file of an earlier run) already exist" in r.stderr
    assert "treeik run --resume r.ckpt --generations 3" in r.stderr and "--force" in r.stderr
    assert (tmp_path / "r.csv").read_text() == stats and (tmp_path / "r.ckpt").read_text() == ckpt, "nothing touched"
    r = cli(*first[:-2], "--force")  # only the statistics file exists for this command line
    assert r.returncode == 0, r.stderr
    r = cli("run", "--resume", "r.ckpt", "--generations", "2")  # resuming goes on writing its own files
    assert r.returncode == 0, r.stderr


def test_solve_takes_run_s_spelling_of_the_generation_count(cli: Cli) -> None:
    a = cli("solve", "--preset", "report", "--seed", "1", "--generations", "2", "--json")
    b = cli("solve", "--preset", "report", "--seed", "1", "--max-generations", "2", "--json")
    assert json.loads(a.stdout)["generations"] == 2
    assert json.loads(a.stdout)["edges"] == json.loads(b.stdout)["edges"]


def test_run_shows_generations_as_required_in_its_usage(cli: Cli) -> None:
    r = cli("run", "report-example")
    assert r.returncode == 2
    assert r.stderr.splitlines()[0] == "treeik run: error: the following arguments are required: --generations"
    assert "usage: treeik run [-h] --generations G" in r.stderr


def test_render_refuses_frames_and_a_solution_together(cli: Cli, tmp_path: Path) -> None:
    assert cli("solve", "-o", "s.json").returncode == 0
    (tmp_path / "f.jsonl").write_text("")
    for flag in ("--animation", "--frames"):  # --frames: the older spelling
        r = cli("render", "report-example", flag, "f.jsonl", "--solution", "s.json", "-o", "b.svg")
        assert r.returncode == 2
        assert "--animation draws tracked frames and --solution one pose: give one of them" in r.stderr
        assert not (tmp_path / "b.svg").exists()


def test_argument_errors_give_the_reason_first_with_the_subcommand_s_usage(cli: Cli) -> None:
    r = cli("run", "--strategy", "x:Y", "report-example", "--generations", "2")
    assert r.returncode == 2
    lines = r.stderr.splitlines()
    assert lines[0].startswith("treeik run: error: unrecognized arguments: --strategy"), lines[0]
    assert lines[1].startswith("usage: treeik run "), "run's own usage, not the top level's"
    assert lines[-1] == "(treeik run --help describes every option)"


def test_report_refuses_a_missing_folder_like_every_other_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from test_sweep import _fake_results

    _fake_results(tmp_path)
    assert cli.main(["report", str(tmp_path), "-o", str(tmp_path / "nodir" / "r.md")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "nodir").exists()


def _interrupt_after(monkeypatch: pytest.MonkeyPatch, generation: int) -> None:
    """Ctrl+C in the generation after ``generation`` of the next ``driver.run``."""
    real = driver.run

    class CtrlC(driver.Watcher):
        def on_step(self, engine: Any, stats: Any) -> None:
            if engine.generation >= generation:
                raise KeyboardInterrupt

    def run(engine: Any, stop: Any, observers: Any = (), cancel: Any = None, **kw: Any) -> Any:
        return real(engine, stop, [*observers, CtrlC()], cancel, **kw)

    monkeypatch.setattr(driver, "run", run)


def test_ctrl_c_on_solve_prints_the_best_pose_so_far(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    _interrupt_after(monkeypatch, 2)
    rc = cli.main(["solve", "--preset", "report", "--seed", "1", "--json"])
    out, err = capsys.readouterr()
    assert rc == 130
    doc = json.loads(out)
    assert doc["generations"] == 2 and len(doc["edges"]) == 6, "the best pose is printed, not lost"
    assert err.strip().splitlines()[-1] == "treeik: interrupted; the best pose so far (generation 2) is printed above"


def test_ctrl_c_on_solve_with_an_output_says_where_the_pose_is(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    _interrupt_after(monkeypatch, 1)
    out = tmp_path / "s.json"
    assert cli.main(["solve", "--preset", "report", "--seed", "1", "-o", str(out)]) == 130
    assert f"is written to {out}" in capsys.readouterr().err
    assert json.loads(out.read_text())["generations"] == 1


def test_ctrl_c_on_run_names_the_checkpoint_and_the_resume_command(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    _interrupt_after(monkeypatch, 3)
    ckpt = tmp_path / "r.ckpt"
    argv = ["run", "report-example", "--preset", "report", "--seed", "1", "--generations", "10", "--checkpoint", str(ckpt)]
    assert cli.main(argv) == 130
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == (
        f"treeik: interrupted; checkpoint of generation 3 written to {ckpt}; "
        f"resume with: treeik run --resume {ckpt} --generations 7"
    )
    assert treeik.Engine.load(ckpt).generation == 3


def test_ctrl_c_on_run_without_a_checkpoint_says_so(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    _interrupt_after(monkeypatch, 1)
    assert cli.main(["run", "report-example", "--preset", "report", "--generations", "5"]) == 130
    assert "no checkpoint was written (--checkpoint FILE keeps one)" in capsys.readouterr().err


def test_a_busy_port_suggests_port_0(cli: Cli) -> None:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = cli("gui", "--no-browser", "--host", "127.0.0.1", "--port", str(port), timeout=60)
    assert r.returncode == 2
    assert "--port 0 picks any free port" in r.stderr


def test_gui_takes_a_bundled_name_and_lists_the_names_for_an_unknown_one(cli: Cli) -> None:
    r = cli("gui", "no-such-scenario", "--no-browser", "--port", "0", timeout=60)
    assert r.returncode == 2
    assert "no bundled scenario named 'no-such-scenario'" in r.stderr and "deep-tree" in r.stderr


def test_bench_out_is_a_folder_as_in_sweep(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from treeik._files import OutputError
    from treeik.bench.runner import default_outputs

    monkeypatch.chdir(tmp_path)
    assert default_outputs("results", None) == (str(Path("results/performance.md")), str(Path("results/bench.png")))
    assert (tmp_path / "results").is_dir(), "a new folder is made"
    assert default_outputs("docs/performance.md", "b.png") == ("docs/performance.md", "b.png"), "the older spelling: a file"
    with pytest.raises(OutputError, match="nodir/deeper: cannot make this folder"):
        default_outputs("nodir/deeper", None)
    md, plot = default_outputs(None, None)
    assert Path(md).parent.name.startswith("bench-") and Path(plot).name == "bench.png"

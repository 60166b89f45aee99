"""The one parameter table and every front end built from it: the CLI's flags and help, the
workbench's form and checks, the sweep spec's checks and the Python API all agree with the
core's ``check_config`` on every parameter's bounds, just inside and just outside.
Every case is generated from the table (``treeik.schema.parameters()``), none is pinned."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import pytest
import treeik
from treeik import schema
from treeik.cli import main
from treeik.gui import protocol as P
from treeik.sweep.spec import SpecError, parse_spec

PARAMS = schema.parameters()
PRESETS = [p["name"] for p in schema.presets()]
SCENARIO = treeik.load_scenario("report-example")


def _edges(p: schema.Parameter) -> list[tuple[Any, str]]:
    """Values just inside and just outside ``p``'s bounds, labelled."""
    out: list[tuple[Any, str]] = []
    step_up = (lambda v: v + 1) if p.type == "int" else (lambda v: math.nextafter(v, math.inf))
    step_down = (lambda v: v - 1) if p.type == "int" else (lambda v: math.nextafter(v, -math.inf))
    if p.minimum is not None:
        lo = p.minimum if p.type == "float" else int(p.minimum)
        if p.exclusive_minimum:
            out += [(lo, "at the excluded minimum"), (step_up(lo), "just above the excluded minimum")]
        else:
            out += [(lo, "at the minimum"), (step_down(lo), "just below the minimum")]
    if p.maximum is not None:
        hi = p.maximum if p.type == "float" else int(p.maximum)
        out += [(hi, "at the maximum"), (step_up(hi), "just above the maximum")]
    return out


BOUNDS = [(p, v, what) for p in PARAMS if p.type in ("int", "float") for v, what in _edges(p)]


def _companions(p: schema.Parameter, v: Any) -> dict[str, Any]:
    """Other values a cross-field rule needs so that only ``p``'s own bound decides (the tournament must not
    exceed the population)."""
    if p.name == "tournament" and isinstance(v, int):
        population = schema.parameter("population")
        return {"population": max(int(population.minimum or 2), min(v, int(population.maximum or v)))}
    if p.name == "population":
        return {"tournament": int(schema.parameter("tournament").minimum or 2)}
    return {}


def _core_accepts(params: dict[str, Any]) -> bool:
    try:
        schema.core().check_config(schema.DEFAULT_PRESET, params)
    except treeik.ConfigError:
        return False
    return True


def test_every_numeric_parameter_has_bounds_to_test() -> None:
    numeric = [p.name for p in PARAMS if p.type in ("int", "float")]
    assert numeric and all(p.minimum is not None for p in PARAMS if p.name in numeric)


@pytest.mark.parametrize(("p", "value", "what"), BOUNDS, ids=[f"{p.name}-{what}" for p, _, what in BOUNDS])
def test_bounds_agree_in_the_api_the_cli_the_workbench_and_the_core(
    p: schema.Parameter, value: Any, what: str, capsys: pytest.CaptureFixture[str]
) -> None:
    params = {p.name: value, **_companions(p, value)}
    core = _core_accepts(params)
    inside = what in ("at the minimum", "at the maximum", "just above the excluded minimum")
    assert core == inside, "the table's bounds disagree with the core's"

    # the Python API
    try:
        treeik.Engine(SCENARIO, preset=schema.DEFAULT_PRESET, seed=0, **params)
        api = True
    except treeik.ConfigError as e:
        api = False
        assert getattr(e, "field", None) == p.name, e
    assert api == core

    # the CLI (treeik config checks without building an engine)
    argv = ["config"] + [a for k, v in params.items() for a in (schema.parameter(k).flag, repr(v))]
    try:
        code = main(argv)
    except SystemExit as e:
        code = int(e.code or 0)
    err = capsys.readouterr().err
    assert code == (0 if core else 2), err
    if not core:
        assert p.flag in err or p.name in err

    # the workbench's validation (its own caps may be tighter than the core's)
    if p.name in P.HIDDEN:
        with pytest.raises(P.ProtocolError, match="unknown name"):
            P.check_params(params)
        return
    within_caps = all(v <= P.CAPS.get(k, math.inf) for k, v in params.items())
    try:
        P.check_params(params)
        workbench = True
    except P.ProtocolError as e:
        workbench = False
        assert e.field in {f"params.{k}" for k in params}, e
    assert workbench == (core and within_caps)

    # the sweep spec
    spec = f'scenarios = ["report-example"]\nseeds = [1]\n[params]\n{p.name} = [{value!r}]\n[stop]\nmax_generations = 1\n'
    try:
        parse_spec(spec)
        sweep = True
    except SpecError as e:
        sweep = False
        assert f"params.{p.name}" in str(e) and ":4:" in str(e)
    assert sweep == schema_accepts(p, value)


def schema_accepts(p: schema.Parameter, v: Any) -> bool:
    """The table's own verdict on one value (the sweep checks values one by one; cross-field rules come later)."""
    try:
        schema.check_types({p.name: v})
    except treeik.ConfigError:
        return False
    return True


def _shown(v: Any) -> str:
    if v is None:
        return "none"
    if isinstance(v, bool):
        return "on" if v else "off"
    return ",".join(v) if isinstance(v, list) else str(v)


def _subparser(command: str, preset: str) -> Any:
    from treeik._options import preset_in
    from treeik.cli import build_parser

    argv = [command] if preset == schema.DEFAULT_PRESET else [command, "--preset", preset]
    return build_parser(preset_in(argv))._subparsers._group_actions[0].choices[command]  # type: ignore[union-attr]


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("command", ["run", "solve", "config"])
def test_help_shows_the_defaults_of_the_preset_in_use(command: str, preset: str, capsys: pytest.CaptureFixture[str]) -> None:
    argv = [command, "--help"] if preset == schema.DEFAULT_PRESET else [command, "--preset", preset, "--help"]
    with pytest.raises(SystemExit):
        main(argv)
    text = re.sub(r"\s+", " ", capsys.readouterr().out)
    assert f"defaults shown: the {preset} preset's" in text
    actions = {o: a for a in _subparser(command, preset)._actions for o in a.option_strings}
    for p in PARAMS:
        assert p.flag in text
        assert f"(default {_shown(p.default(preset))}" in actions[p.flag].help, (p.name, actions[p.flag].help)
        assert p.help in actions[p.flag].help
        if p.bounds_text():
            assert p.bounds_text() in actions[p.flag].help


def test_cli_flags_are_the_tables_names() -> None:
    actions = {o: a for a in _subparser("solve", schema.DEFAULT_PRESET)._actions for o in a.option_strings}
    assert actions["--preset"].choices == schema.preset_choices()
    for p in PARAMS:
        assert p.flag in actions


@pytest.mark.parametrize("p", [p for p in PARAMS if p.type == "choice"], ids=lambda p: p.name)
def test_every_choice_is_accepted_and_an_unknown_name_lists_them(p: schema.Parameter, capsys: pytest.CaptureFixture[str]) -> None:
    for name in p.choices:
        assert schema.check(schema.DEFAULT_PRESET, {p.name: name})[p.name] == name
    with pytest.raises(treeik.ConfigError) as e:
        schema.check(schema.DEFAULT_PRESET, {p.name: "no-such-name"})
    assert all(c in str(e.value) for c in p.choices)
    with pytest.raises(P.ProtocolError) as pe:
        P.check_params({p.name: "no-such-name"})
    assert pe.value.field == f"params.{p.name}" and all(c in str(pe.value) for c in p.choices)
    with pytest.raises(SystemExit):
        main(["config", p.flag, "no-such-name"])
    err = capsys.readouterr().err
    assert "invalid choice" in err and all(c in err for c in p.choices)


def test_an_unknown_parameter_is_refused_with_the_valid_list_everywhere(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    names = schema.parameter_names()
    with pytest.raises(treeik.ConfigError) as e:
        schema.check(schema.DEFAULT_PRESET, {"populaton": 3})
    assert all(n in str(e.value) for n in names)
    with pytest.raises(treeik.ConfigError) as e:
        treeik.Engine(SCENARIO, populaton=3)
    assert "population" in str(e.value)
    with pytest.raises(P.ProtocolError) as pe:
        P.check_params({"populaton": 3})
    assert pe.value.field == "params.populaton" and all(p.name in str(pe.value) for p in P.parameters())
    with pytest.raises(SpecError) as se:
        parse_spec('scenarios = ["report-example"]\nseeds = [1]\n[params]\npopulaton = [3]\n[stop]\nmax_generations = 1\n')
    assert all(n in str(se.value) for n in names)
    with pytest.raises(SystemExit) as ex:
        main(["solve", "--populaton", "3"])
    assert ex.value.code == 2
    assert "--population" in capsys.readouterr().err


def test_config_command_prints_the_full_checked_configuration(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    for preset in PRESETS:
        assert main(["config", "--preset", preset, "--json"]) == 0
        cfg = json.loads(capsys.readouterr().out)
        assert {k: cfg[k] for k in schema.parameter_names()} == schema.preset_defaults(preset)


def test_preset_defaults_are_what_an_engine_of_that_preset_runs_with() -> None:
    for preset in PRESETS:
        cfg = treeik.Engine(SCENARIO, preset=preset, seed=0).config
        assert {k: cfg[k] for k in schema.parameter_names()} == schema.preset_defaults(preset)

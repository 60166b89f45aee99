"""The Python Engine API's presets and parameters: defaults, overrides, the operator name lists,
the parameter table and check_config, and the errors bad parameters get (stepping, runs and
checkpoints: test_engine.py)."""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any

import pytest
import treeik
from engine_cases import PINNED, every_override, same_run, small
from treeik import ConfigError, Engine, Scenario, Statistics, load_scenario, schema


@pytest.fixture(scope="module")
def report() -> Scenario:
    """The report's example scenario."""
    return load_scenario("report-example")


# --- presets and parameters ---------------------------------------------------------------


@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_preset_defaults(report: Scenario, preset: str) -> None:
    e = Engine(report, preset=preset, seed=3)
    cfg = e.config
    assert cfg == {**treeik._core.check_config(preset, {}), "seed": 3}
    pinned = PINNED.get(preset, {})
    assert {k: cfg[k] for k in pinned} == pinned
    assert e.preset == preset
    assert e.seed == 3
    if e.strategy == "report":
        assert len(e.population) == cfg["population"]
    else:
        # fast draws a few individuals before its construction, the rest only if it falls short.
        assert 1 <= len(e.population) <= cfg["population"]


def test_default_preset_is_fast_and_seed_is_drawn(report: Scenario) -> None:
    e = Engine(report)
    assert e.preset == "fast"
    assert isinstance(e.seed, int) and 0 <= e.seed < 2**64
    assert e.config["seed"] == e.seed
    # The drawn seed reproduces the run.
    again = Engine(report, **e.config)
    e.step(2)
    again.step(2)
    same_run(e, again)


@pytest.mark.parametrize("name", schema.parameter_names())
@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_every_override_is_reflected(report: Scenario, preset: str, name: str) -> None:
    value = every_override(preset)[name]
    assert value != schema.parameter(name).default(preset)
    e = Engine(report, preset=preset, seed=1, **{name: value})
    assert e.config == {**treeik._core.check_config(preset, {}), name: value, "seed": 1}


@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_all_overrides_together(report: Scenario, preset: str) -> None:
    overrides = every_override(preset)
    e = Engine(report, preset=preset, seed=2, **overrides)
    assert e.config == {"preset": preset, **overrides, "seed": 2}
    assert 1 <= len(e.population) <= overrides["population"]


@pytest.mark.parametrize("preset", treeik.PRESETS)
def test_config_rebuilds_the_run_bit_identically(report: Scenario, preset: str) -> None:
    e = Engine(report, preset=preset, seed=99, population=30, tournament=4, mutation_angle=10.0)
    e.step(6)
    again = Engine(report, **e.config)
    again.step(6)
    same_run(e, again)


@pytest.mark.parametrize(
    ("kind", "names", "section"),
    [
        ("crossover", treeik.CROSSOVERS, "## Crossover"),
        ("mutation", treeik.MUTATIONS, "## Mutation"),
        ("selection", treeik.SELECTIONS, "## Selection"),
    ],
)
def test_name_lists_are_the_registries_and_each_operator_is_documented(kind: str, names: list[str], section: str) -> None:
    registry = treeik._core.operators(kind)
    assert names == [op["name"] for op in registry]
    assert all(op["help"] for op in registry)
    # Every preset's operator is registered.
    assert {treeik._core.check_config(p, {})[kind] for p in treeik.PRESETS} <= set(names)
    text = (Path(__file__).parent.parent / "docs" / "algorithm.md").read_text(encoding="utf-8")
    part = text.split(f"\n{section}\n", 1)[1].split("\n## ", 1)[0]
    headings = [line for line in part.splitlines() if line.startswith("### ")]
    # a subsection of its own: a heading that starts with the name
    missing = [n for n in names if not any(h.startswith(f"### `{n}`") for h in headings)]
    assert missing == [], f"no subsection in docs/algorithm.md {section}"


def test_name_lists() -> None:
    assert treeik.PRESETS == [p["name"] for p in treeik._core.presets()]
    assert treeik.PRESETS[0] == treeik._core.DEFAULT_PRESET == schema.DEFAULT_PRESET
    assert treeik.OBJECTIVES == ["linear", "squared"]
    assert list(Statistics.FIELDS) == list(treeik.STATISTICS_FIELDS)
    # The binding's signature writes the default preset out; it must be the registry's.
    assert inspect.signature(treeik._core.Engine).parameters["preset"].default == treeik._core.DEFAULT_PRESET
    assert inspect.signature(Engine).parameters["preset"].default == treeik._core.DEFAULT_PRESET


@pytest.mark.parametrize("mutation", treeik.MUTATIONS)
@pytest.mark.parametrize("crossover", treeik.CROSSOVERS)
@pytest.mark.parametrize("selection", [*treeik.SELECTIONS, "seed"])
def test_every_operator_combination_steps(report: Scenario, mutation: str, crossover: str, selection: str) -> None:
    e = small(report, mutation=mutation, crossover=crossover, selection=selection, population=20, tournament=4)
    stats = e.step(3)
    assert [s.generation for s in stats] == [1, 2, 3]
    assert len(e.population) == 20
    assert e.config["selection"] == ("idea" if selection == "seed" else selection)
    # Both selections keep the best feasible individual.
    bf = [s.best_feasible_score for s in e.history if s.best_feasible_score is not None]
    assert bf == sorted(bf, reverse=True)


# --- parameter errors ------------------------------------------------------------------------


BAD_PARAMETERS: list[tuple[str, dict[str, Any]]] = [
    ("preset", {"preset": "slow"}),
    ("mutation", {"mutation": "no-such-mutation"}),
    ("crossover", {"crossover": "one-point"}),
    ("selection", {"selection": "nsga2"}),
    ("objective", {"objective": "cubic"}),
    ("tournament", {"tournament": 41}),
    ("tournament", {"tournament": 1}),
    ("population", {"population": 1}),
    ("infeasible_share", {"infeasible_share": 1.5}),
    ("infeasible_share", {"infeasible_share": -0.1}),
    ("mutation_chance", {"mutation_chance": 1.01}),
    ("mutation_chance", {"mutation_chance": float("nan")}),
    ("direct_inheritance", {"direct_inheritance": -1.0}),
    ("direct_inheritance", {"direct_inheritance": float("inf")}),
    ("mutation_angle", {"mutation_angle": -1.0}),
    ("mutation_angle", {"mutation_angle": 0.0}),
    ("mutation_angle", {"mutation_angle": float("nan")}),
    ("mutation_angle", {"mutation_angle": 361.0}),
    ("generations_per_level", {"generations_per_level": 0}),
    ("threads", {"threads": 0}),
    ("crossover_paths", {"crossover_paths": ["LX"]}),
    ("crossover_paths", {"crossover_paths": ["Q"]}),
    ("crossover_paths", {"crossover_paths": []}),
    ("crossover_paths", {"crossover_paths": ["L", "L"]}),
]


@pytest.mark.parametrize("field, kw", BAD_PARAMETERS, ids=[f"{f}-{v}" for f, v in BAD_PARAMETERS])
def test_bad_parameter_names_its_field(report: Scenario, field: str, kw: dict[str, Any]) -> None:
    params: dict[str, Any] = {"preset": "report", "population": 40, "tournament": 5, "seed": 1}
    params.update(kw)
    with pytest.raises(ConfigError) as info:
        Engine(report, **params)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}:")


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"seed": -1}, "seed"),
        ({"seed": 2**64}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"seed": "7"}, "seed"),
        ({"seed": True}, "seed"),
        ({"bogus": 1}, "bogus"),
        ({"populaton": 100}, "populaton"),
    ],
)
def test_bad_seed_and_unknown_keyword(report: Scenario, kw: dict[str, Any], field: str) -> None:
    params: dict[str, Any] = {"preset": "report", "population": 40, "tournament": 5, **kw}
    with pytest.raises(ConfigError, match=f"^{field}:"):
        Engine(report, **params)


@pytest.mark.parametrize(
    "kw",
    [
        {"population": -5},
        {"population": 2.5},
        {"tournament": 2**70},
        {"threads": -1},
        {"walls": "yes"},
        {"crossover_paths": [1]},
        {"mutation_angle": "big"},
    ],
)
def test_wrong_types_are_config_errors(report: Scenario, kw: dict[str, Any]) -> None:
    params: dict[str, Any] = {"preset": "report", "population": 40, "tournament": 5, **kw}
    with pytest.raises(ConfigError):
        Engine(report, **params)


def test_tournament_larger_than_population_message(report: Scenario) -> None:
    with pytest.raises(ConfigError, match="larger than the population"):
        Engine(report, preset="report", population=10, tournament=11)
    # Equal is fine.
    assert len(Engine(report, preset="report", population=10, tournament=10, seed=0).population) == 10


def test_config_errors_are_value_errors(report: Scenario) -> None:
    with pytest.raises(ValueError):
        Engine(report, mutation="nope")


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"population": -5}, "population"),
        ({"threads": -1}, "threads"),
        ({"tournament": 2**70}, "tournament"),
        ({"generations_per_level": 2**33}, "generations_per_level"),
        ({"walls": "yes"}, "walls"),
        ({"crossover_paths": "L"}, "crossover_paths"),
        ({"seed": -1}, "seed"),
        ({"bogus": 1}, "bogus"),
    ],
)
def test_wrong_type_names_the_field(kw: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        Engine(load_scenario("report-example"), preset="report", **kw)
    assert str(info.value).startswith(f"{field}:")
    assert getattr(info.value, "field", None) == field


@pytest.mark.parametrize("kw", [{"generations_per_level": True}, {"mutation_chance": True}, {"direct_inheritance": True}])
def test_booleans_are_not_numbers(kw: dict) -> None:
    with pytest.raises(ConfigError):
        Engine(load_scenario("report-example"), **{"preset": "report", "population": 40, "tournament": 5, **kw})


# --- the parameter table, presets, check_config ------------------------------------------------

TABLE = treeik._core.parameters()


def test_parameter_table_shape_and_defaults() -> None:
    presets = [p["name"] for p in treeik._core.presets()]
    assert presets == treeik.PRESETS
    assert [p["name"] for p in TABLE] == list(treeik.engine.PARAMETERS)
    for p in TABLE:
        assert set(p) == {"name", "type", "optional", "minimum", "maximum", "exclusive_minimum", "choices", "defaults", "help"}
        assert p["type"] in {"int", "float", "bool", "choice", "paths"}
        assert set(p["defaults"]) == set(presets)
        assert p["help"] and "\n" not in p["help"]
        assert (p["choices"] is not None) == (p["type"] == "choice")
    for name in presets:
        cfg = treeik._core.check_config(name, {})
        assert cfg == {"preset": name, **{p["name"]: p["defaults"][name] for p in TABLE}}
        assert Engine(load_scenario("report-example"), preset=name, seed=1).config == {**cfg, "seed": 1}


def test_help_lines_say_what_the_code_does() -> None:
    by_name = {p["name"]: p for p in TABLE}
    # The default crossover subtrees are the first branching level.
    assert by_name["crossover_paths"]["defaults"] == {"fast": None, "report": None}
    assert "L and R" in by_name["crossover_paths"]["help"]
    # random-child copies a crossed subtree from the sample's best on it with this probability.
    assert "copied whole from the sample's best" in by_name["direct_inheritance"]["help"]


def test_preset_and_selection_aliases_are_accepted_and_replaced(report: Scenario) -> None:
    presets = {p["name"]: p for p in treeik._core.presets()}
    assert presets["report"]["aliases"] == ["seed"]
    assert {p["strategy"] for p in presets.values()} == set(treeik._core.STRATEGIES)
    e = Engine(report, preset="seed", seed=1, population=20, tournament=3, selection="seed")
    assert (e.preset, e.config["selection"], e.strategy) == ("report", "idea", "report")
    assert treeik._core.check_config("seed", {"selection": "seed"})["selection"] == "idea"


def _probes(p: dict[str, Any]) -> list[tuple[Any, bool]]:
    """Values just inside and just outside each bound of a numeric parameter."""
    if p["minimum"] is None:
        return []
    lo, hi = p["minimum"], p["maximum"]
    if p["type"] == "int":
        out = [(lo, True), (lo + 1, True), (hi, True), (hi - 1, True), (hi + 1, False)]
        return out + ([(lo - 1, False)] if lo > 0 else [])
    eps = 1e-9
    out = [(lo + eps, True), (hi, True), (hi - eps, True), (hi + eps, False), (lo - eps, False)]
    out.append((lo, not p["exclusive_minimum"]))
    return out


def _outcome(f: Any) -> str | None:
    try:
        f()
    except ConfigError as e:
        return e.field  # type: ignore[attr-defined]
    return None


@pytest.mark.parametrize("p", TABLE, ids=[p["name"] for p in TABLE])
def test_bounds_agree_between_check_config_and_engine(report: Scenario, p: dict[str, Any]) -> None:
    base: dict[str, Any] = {"population": 20, "tournament": 2}
    if p["name"] == "tournament":
        base["population"] = p["maximum"]
    cases = _probes(p) + [("not a value", False) if p["type"] != "choice" else ("nope", False), ({"a": 1}, False)]
    if p["type"] == "choice":
        cases += [(c, True) for c in p["choices"]]
    if p["optional"]:
        cases.append((None, True))
    for value, ok in cases:
        params = {**base, p["name"]: value}
        if p["name"] == "population" and ok:
            params["tournament"] = 2
        by_check = _outcome(lambda params=params: treeik._core.check_config("report", params))
        expected = None if ok else p["name"]
        assert by_check == expected, (p["name"], value)
        if ok and p["name"] in {"population", "tournament"} and value > 1000:
            continue  # a valid huge population is accepted by both; building it is not the point
        by_engine = _outcome(lambda params=params: Engine(report, preset="report", seed=1, **params))
        assert by_engine == by_check, (p["name"], value)


def test_unknown_names_are_refused_with_the_valid_list(report: Scenario) -> None:
    for f in (lambda: treeik._core.check_config("fast", {"populaton": 3}), lambda: Engine(report, populaton=3)):
        with pytest.raises(ConfigError, match="valid ones: preset, population, infeasible_share") as err:
            f()
        assert err.value.field == "populaton"  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match="choose one of: fast, report") as err:
        treeik._core.check_config("nope", {})
    assert err.value.field == "preset"  # type: ignore[attr-defined]


def test_help_lists_every_parameter_from_the_table() -> None:
    doc = Engine.__doc__ or ""
    for p in TABLE:
        assert p["name"] in doc and p["help"] in doc
    for p in treeik._core.presets():
        assert p["name"] in doc


def test_docs_parameter_table_is_generated_from_the_core() -> None:
    from treeik import paramdoc

    text = (Path(__file__).parent.parent / "docs" / "algorithm.md").read_text(encoding="utf-8")
    assert paramdoc.BEGIN + "\n" + paramdoc.table() + "\n" + paramdoc.END in text

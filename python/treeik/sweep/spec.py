"""The sweep specification: a TOML file listing scenarios, presets, operator
combinations, parameter grids, seeds and the stopping rule, parsed and checked
here into a flat list of runs. Every mistake is reported with the key and, where
it can be found, the line of the file."""

from __future__ import annotations

import hashlib
import itertools
import json
import re
import sys
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from treeik import schema
from treeik._core import Scenario, TreeikError
from treeik._seed import is_seed

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib


class SpecError(TreeikError):
    """A sweep specification that cannot be used; the message reads ``FILE:LINE: key: what``."""

    def __init__(self, message: str, *, file: str = "", line: int | None = None, key: str = "") -> None:
        where = f"{file}:{line}: " if file and line else (f"{file}: " if file else "")
        what = f"{key}: {message}" if key else message
        super().__init__(where + what)
        self.file = file
        self.line = line
        self.key = key


def presets() -> list[str]:
    """Valid preset names (and aliases)."""
    return schema.preset_choices()


def crossovers() -> list[str]:
    """Valid crossover operator names."""
    return list(schema.parameter("crossover").choices)


def mutations() -> list[str]:
    """Valid mutation operator names."""
    return list(schema.parameter("mutation").choices)


#: Most runs one spec may expand to (scenarios x presets x parameter combinations x seeds, per group),
#: counted before anything is expanded (docs/reliability.md).
MAX_RUNS = 100_000
#: Deepest nesting of arrays and inline tables in a spec file.
MAX_NESTING = 16
DEFAULT_TARGET_DISTANCE = 1e-6
_GENERATE_KEYS = {"generate"}
_GROUP_KEYS = {"name", "scenarios", "presets", "crossovers", "mutations", "seeds", "params"}


# ---------------------------------------------------------------------------------------------------------
# The shape of a spec, declared (pydantic, extra="forbid"); values that depend on the engine are
# checked against the core's parameter table below.
class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class StopModel(_Table):
    """The ``[stop]`` table."""

    max_generations: Annotated[int, Field(ge=0)] | None = None
    time_limit: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None
    target_distance: Annotated[float, Field(ge=0, allow_inf_nan=False)] = DEFAULT_TARGET_DISTANCE


class SeedRange(_Table):
    """``seeds = {start = 1, stop = 11, step = 1}`` (stop exclusive)."""

    start: Annotated[int, Field(ge=0, le=schema.MAX_SEED)] = 0
    stop: Annotated[int, Field(ge=0, le=schema.MAX_SEED + 1)]
    step: Annotated[int, Field(ge=1)] = 1


class GroupModel(_Table):
    """A ``[[group]]`` table (and the top level, which is the default group)."""

    name: str | None = None
    scenarios: Any = None
    presets: Any = None
    crossovers: Any = None
    mutations: Any = None
    seeds: Any = None
    params: dict[str, Any] | None = None


class SpecModel(GroupModel):
    """The whole file."""

    description: str = ""
    stop: StopModel | None = None
    group: list[GroupModel] = []


@dataclass(frozen=True)
class StopRule:
    """When a run ends: after ``max_generations``, after ``time_limit`` seconds, or once solved
    (every leaf of the best feasible pose within ``target_distance`` of its target), whichever comes first."""

    max_generations: int | None = None
    time_limit: float | None = None
    target_distance: float = DEFAULT_TARGET_DISTANCE

    def to_dict(self) -> dict[str, Any]:
        """The rule as a JSON-ready dict (``None`` for an unset limit)."""
        return {
            "max_generations": self.max_generations,
            "time_limit": self.time_limit,
            "target_distance": self.target_distance,
        }


@dataclass(frozen=True)
class ScenarioEntry:
    """One scenario of a sweep: a label for tables and its text (sent to the workers as is)."""

    label: str
    text: str

    @property
    def sha256(self) -> str:
        """Digest of the scenario text, part of every run id so that an edited file means new runs."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Run:
    """One run of a sweep: scenario, preset, the engine parameters the spec chose, seed, stopping rule."""

    scenario: ScenarioEntry
    preset: str
    params: dict[str, Any]
    seed: int
    stop: StopRule
    group: str = ""
    index: int = 0  # position in the spec, for ordering tables

    @property
    def combination(self) -> dict[str, Any]:
        """What the spec chose for this run apart from the seed (preset and the chosen parameters)."""
        return {"preset": self.preset, **dict(sorted(self.params.items()))}

    @property
    def run_id(self) -> str:
        """Stable id: a hash of the scenario text, the combination, the seed and the stopping rule."""
        key = {
            "scenario": self.scenario.sha256,
            "combination": self.combination,
            "seed": self.seed,
            "stop": self.stop.to_dict(),
        }
        blob = json.dumps(key, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:16]

    def task(self) -> dict[str, Any]:
        """A plain, picklable description of the run for a worker process."""
        return {
            "run_id": self.run_id,
            "scenario": self.scenario.label,
            "scenario_text": self.scenario.text,
            "scenario_sha256": self.scenario.sha256,
            "preset": self.preset,
            "params": dict(self.params),
            "seed": self.seed,
            "stop": self.stop.to_dict(),
            "group": self.group,
            "index": self.index,
        }


@dataclass
class Spec:
    """A parsed sweep specification."""

    path: Path
    text: str
    name: str
    description: str
    runs: list[Run] = field(default_factory=list)
    stop: StopRule = field(default_factory=StopRule)


# ---------------------------------------------------------------------------------------------------------
# Locating keys in the file (tomllib reports lines only for syntax errors).


class _Locator:
    """Maps key paths to the lines that set them: a light scan of the TOML text (headers, ``key =``
    lines and keys of inline tables), good enough to point at the line of a mistake."""

    _KEY = re.compile(r"^\s*([A-Za-z0-9_\-.\"' ]+?)\s*=")
    _INNER = re.compile(r"[{,]\s*([A-Za-z0-9_\-]+)\s*=")

    def __init__(self, text: str) -> None:
        self.where: dict[tuple[str | int, ...], int] = {}
        current: tuple[str | int, ...] = ()
        arrays: dict[tuple[str, ...], int] = {}
        for no, line in enumerate(text.splitlines(), start=1):
            bare = line.strip()
            if bare.startswith("[[") and "]]" in bare:
                name = tuple(n.strip() for n in bare[2 : bare.index("]]")].split("."))
                arrays[name] = arrays.get(name, -1) + 1
                current = (*name, arrays[name])
                self.where.setdefault(current, no)
                self.where.setdefault(name, no)
                continue
            if bare.startswith("[") and "]" in bare and not self._KEY.match(line):
                current = tuple(n.strip() for n in bare[1 : bare.index("]")].split("."))
                self.where.setdefault(current, no)
                continue
            m = self._KEY.match(line)
            if m:
                key = (*current, *(k.strip().strip("\"'") for k in m.group(1).split(".")))
                self.where.setdefault(key, no)
                for inner in self._INNER.finditer(line[m.end() :]):
                    self.where.setdefault((*key, inner.group(1)), no)

    def line_of(self, path: Sequence[str | int]) -> int | None:
        """Line of the key ``path``, else of the nearest enclosing key or table that the file names."""
        for cut in range(len(path), 0, -1):
            line = self.where.get(tuple(path[:cut]))
            if line is not None:
                return line
        return None


class _Checker:
    def __init__(self, file: str, text: str) -> None:
        self.file = file
        self.locator = _Locator(text)

    def fail(self, path: Sequence[str | int], message: str) -> SpecError:
        key = _dotted(path)
        return SpecError(message, file=self.file, line=self.locator.line_of(path), key=key)

    def keys(self, table: dict[str, Any], allowed: Iterable[str], path: Sequence[str | int]) -> None:
        allowed = sorted(allowed)
        for k in table:
            if k not in allowed:
                raise self.fail([*path, k], f"unknown key {k!r}; valid keys here: {', '.join(allowed)}")

    def from_pydantic(self, e: ValidationError, prefix: Sequence[str | int] = ()) -> SpecError:
        """The first error of a pydantic validation, at the key (and line) it names."""
        err = e.errors(include_url=False)[0]
        loc = [*prefix, *err["loc"]]
        if err["type"] == "extra_forbidden":
            parent = loc[:-1]
            valid = _fields_at(parent)
            return self.fail(loc, f"unknown key {loc[-1]!r}; valid keys here: {', '.join(valid)}")
        what = err["msg"].removeprefix("Value error, ")
        return self.fail(loc, f"{what[0].lower()}{what[1:]}, not {_short(err.get('input'))}")


def _fields_at(path: Sequence[str | int]) -> list[str]:
    """Keys allowed in the table at ``path`` of a spec."""
    last = [p for p in path if isinstance(p, str)][-1:] or [""]
    model: type[BaseModel] = {"stop": StopModel, "seeds": SeedRange, "group": GroupModel}.get(last[0], SpecModel)
    return sorted(model.model_fields)


def _dotted(path: Sequence[str | int]) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def _as_list(value: Any) -> list[Any]:
    return value if isinstance(value, list) else [value]


# ---------------------------------------------------------------------------------------------------------


def load_spec(path: str | Path) -> Spec:
    """Read and check a sweep specification; raises ``SpecError`` naming the key (and line) at fault."""
    from treeik._files import MAX_SPEC_BYTES, InputError, read_input

    p = Path(path)
    try:
        text = read_input(p, MAX_SPEC_BYTES, what="sweep specification").decode("utf-8")
    except InputError as e:  # missing, a folder, a FIFO, a device, too large
        raise SpecError(e.reason, file=e.file) from None
    except UnicodeDecodeError as e:
        raise SpecError(f"not UTF-8 text ({e.reason})", file=str(p)) from None
    return parse_spec(text, path=p)


def parse_spec(text: str, *, path: str | Path = "<string>") -> Spec:
    """Parse and check the TOML ``text`` of a sweep spec (scenario files resolve against ``path``)."""
    p = Path(path)
    file = str(path)
    _check_nesting(text, file)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        m = re.search(r"\(at line (\d+), column \d+\)", msg)
        line = int(m.group(1)) if m else None
        what = re.sub(r" *\(at .*\)$", "", msg)
        raise SpecError(f"not valid TOML: {what}", file=file, line=line) from None
    except RecursionError:  # _check_nesting should have caught it
        raise SpecError(f"nested more than {MAX_NESTING} levels deep", file=file) from None
    ck = _Checker(file, text)
    try:
        model = SpecModel.model_validate(doc)
    except ValidationError as e:
        raise ck.from_pydantic(e) from None
    name = model.name if model.name is not None else p.stem
    stop = _stop(ck, model.stop)
    base = model.model_dump(include=_GROUP_KEYS - {"name"}, exclude_unset=True)
    groups = [(None, GroupModel())] if not model.group else list(enumerate(model.group))
    plans = []
    for gi, g in groups:
        gpath: list[str | int] = [] if gi is None else ["group", gi]
        own = g.model_dump(exclude_unset=True)
        gname = g.name if g.name is not None else ("" if gi is None else f"group {gi + 1}")

        def pick(key: str, own: dict[str, Any] = own, gpath: list[str | int] = gpath) -> tuple[Any, list[str | int]]:
            if key in own:
                return own[key], [*gpath, key]
            return base.get(key), [key]

        scen_raw, scen_path = pick("scenarios")
        if scen_raw is None:
            raise ck.fail(
                [*gpath, "scenarios"], "missing: list the scenarios to run (bundled names, files or {generate = {...}})"
            )
        preset_raw, preset_path = pick("presets")
        preset_list = _names_list(ck, [schema.DEFAULT_PRESET] if preset_raw is None else preset_raw, preset_path, presets())
        params = _params(ck, *pick("params"))
        for key, names, pname in (("crossovers", crossovers(), "crossover"), ("mutations", mutations(), "mutation")):
            raw, rpath = pick(key)
            if raw is None:
                continue
            if pname in params:
                raise ck.fail(rpath, f"given twice: as {key!r} and as params.{pname}; keep one")
            params[pname] = _names_list(ck, raw, rpath, names)
        seeds_raw, seeds_path = pick("seeds")
        seeds = _seeds(ck, seeds_raw, seeds_path)
        plans.append((gname, gpath, scen_raw, scen_path, preset_list, params, seeds))
    _check_count(ck, plans)
    cache: dict[str, ScenarioEntry] = {}
    runs: list[Run] = []
    seen: set[str] = set()
    for gname, _gpath, scen_raw, scen_path, preset_list, params, seeds in plans:
        scenarios = _scenarios(ck, scen_raw, scen_path, p.parent, cache)
        keys = sorted(params)
        for scenario, preset, values, seed in itertools.product(
            scenarios, preset_list, itertools.product(*(params[k] for k in keys)), seeds
        ):
            run = Run(scenario, preset, dict(zip(keys, values, strict=True)), seed, stop, gname, len(runs))
            if run.run_id not in seen:  # groups may overlap: each combination runs once
                seen.add(run.run_id)
                runs.append(run)
    return Spec(path=p, text=text, name=name, description=model.description, runs=runs, stop=stop)


def _check_count(ck: _Checker, plans: list[Any]) -> None:
    """Refuse a spec that expands to more than ``MAX_RUNS`` runs, counting before expanding anything."""
    total = 0
    for _gname, gpath, scen_raw, _sp, preset_list, params, seeds in plans:
        grid = 1
        for values in params.values():
            grid *= len(values)
        total += len(_as_list(scen_raw)) * len(preset_list) * len(seeds) * grid
        if total > MAX_RUNS:
            where = [*gpath, "params" if grid > len(seeds) else "seeds"]
            raise ck.fail(
                where,
                f"expands to {total if total < 10**15 else 'more than 10**15'} runs (scenarios x presets x parameter "
                f"values x seeds), over the limit of {MAX_RUNS} per spec; split it into several specs",
            )


def _check_nesting(text: str, file: str) -> None:
    """Refuse arrays or inline tables nested more than ``MAX_NESTING`` deep, at their line, before the
    TOML parser (which recurses) sees them. Strings and comments are skipped."""
    depth = 0
    line = 1
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
        elif c == "#":
            j = text.find("\n", i)
            i = n if j == -1 else j
            continue
        elif c in "\"'":
            quote = text[i : i + 3] if text[i : i + 3] in ('"""', "'''") else c
            j = i + len(quote)
            while j < n and text[j : j + len(quote)] != quote:
                if c == '"' and text[j] == "\\":
                    j += 1
                if j < n and text[j] == "\n":
                    if len(quote) == 1:
                        break
                    line += 1
                j += 1
            i = j + len(quote)
            continue
        elif c in "[{":
            depth += 1
            if depth > MAX_NESTING:
                raise SpecError(f"arrays or tables nested more than {MAX_NESTING} levels deep", file=file, line=line)
        elif c in "]}":
            depth = max(0, depth - 1)
        i += 1


def _stop(ck: _Checker, raw: StopModel | None) -> StopRule:
    if raw is None:
        raise ck.fail(["stop"], "missing: give a [stop] table with max_generations and/or time_limit")
    if raw.max_generations is None and raw.time_limit is None:
        raise ck.fail(["stop"], "needs max_generations or time_limit (or both), else a run that never solves never ends")
    return StopRule(raw.max_generations, raw.time_limit, raw.target_distance)


def _names_list(ck: _Checker, raw: Any, path: list[str | int], valid: list[str]) -> list[str]:
    values = _as_list(raw)
    if not values:
        raise ck.fail(path, "is empty: give at least one name")
    for v in values:
        if v not in valid:
            raise ck.fail(path, f"unknown name {v!r}; choose from: {', '.join(valid)}")
    return list(dict.fromkeys(values))


def _seeds(ck: _Checker, raw: Any, path: list[str | int]) -> Sequence[int]:
    """The seeds: a list, one seed, or a range (kept as a range: counted, not expanded)."""
    if raw is None:
        raise ck.fail(path, "missing: give seeds = [1, 2, 3] or seeds = {start = 1, stop = 11}")
    if isinstance(raw, dict):
        try:
            r = SeedRange.model_validate(raw)
        except ValidationError as e:
            raise ck.from_pydantic(e, path) from None
        seeds: Sequence[int] = range(r.start, r.stop, r.step)
    else:
        seeds = _as_list(raw)
        for s in seeds:
            if not is_seed(s):
                raise ck.fail(path, f"a seed must be a whole number in 0..2**64-1, not {_short(s)}")
        seeds = list(dict.fromkeys(seeds))
    if not seeds:
        raise ck.fail(path, "gives no seeds")
    return seeds


def _short(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _params(ck: _Checker, raw: Any, path: list[str | int]) -> dict[str, list[Any]]:
    if raw is None:
        return {}
    out: dict[str, list[Any]] = {}
    table = {p.name: p for p in schema.parameters()}
    for key, value in raw.items():
        kpath = [*path, key]
        if key in schema.RUN_KEYS:
            raise ck.fail(kpath, f"is not a parameter here: use the top-level {key}s list")
        p = table.get(key)
        if p is None:
            raise ck.fail(kpath, f"unknown engine parameter {key!r}; valid: {', '.join(schema.parameter_names())}")
        if p.type == "paths" and isinstance(value, list) and all(isinstance(v, str) for v in value):
            value = [value]  # a flat list of paths is one value, not a grid of single paths
        values = _as_list(value)
        if not values:
            raise ck.fail(kpath, "is empty: give at least one value")
        out[key] = [_param_value(ck, kpath, p, v) for v in values]
        out[key] = list({json.dumps(v): v for v in out[key]}.values())
    return out


def _param_value(ck: _Checker, path: list[str | int], p: schema.Parameter, v: Any) -> Any:
    """One value of a parameter, checked against the core's table (and, for a name, by the core)."""
    try:
        v = schema.check_types({p.name: v})[p.name]
        if p.type == "choice":
            schema.core().check_config(schema.DEFAULT_PRESET, {p.name: v})
    except TreeikError as e:
        raise ck.fail(path, str(e).split(": ", 1)[-1]) from None
    return float(v) if p.type == "float" else v


def _scenarios(ck: _Checker, raw: Any, path: list[str | int], base: Path, cache: dict[str, ScenarioEntry]) -> list[ScenarioEntry]:
    from treeik.bundled import bundled_path, bundled_scenarios

    entries = _as_list(raw)
    if not entries:
        raise ck.fail(path, "is empty: list at least one scenario")
    out: list[ScenarioEntry] = []
    for item in entries:
        ident = json.dumps(item, sort_keys=True)
        if ident in cache:
            out.append(cache[ident])
            continue
        if isinstance(item, str):
            if item in bundled_scenarios() and not (base / item).exists():
                file, label = bundled_path(item), item
            else:
                file = base / item
                label = Path(item).stem
                if not file.exists():
                    raise ck.fail(
                        path,
                        f"no such scenario file or bundled scenario {item!r} (files are relative "
                        f"to the spec; bundled: {', '.join(bundled_scenarios())})",
                    )
            try:
                scenario = Scenario.load(file)
            except TreeikError as e:
                raise ck.fail(path, f"scenario {item!r} does not load: {e}") from None
            entry = ScenarioEntry(label, scenario.to_text())
        elif isinstance(item, dict):
            ck.keys(item, _GENERATE_KEYS, path)
            if "generate" not in item or not isinstance(item["generate"], dict):
                raise ck.fail(path, "a scenario table must be {generate = {depth = ..., obstacles = ..., seed = ...}}")
            entry = _generated(ck, [*path, "generate"], item["generate"])
        else:
            raise ck.fail(path, f"a scenario is a bundled name, a file or {{generate = {{...}}}}, not {item!r}")
        cache[ident] = entry
        out.append(entry)
    return list({e.sha256 + e.label: e for e in out}.values())


def _generated(ck: _Checker, path: list[str | int], settings: dict[str, Any]) -> ScenarioEntry:
    """A scenario from ``treeik.generate.generate``; ``{depth = 3, ...}`` is short for
    ``{mode = "depth", size = 3, ...}`` (likewise ``leaves`` and ``chain``)."""
    try:
        from treeik import generate as gen
    except ImportError:
        raise ck.fail(path, "needs the scenario generator (treeik.generate), which is not installed") from None
    kwargs = dict(settings)
    modes = [m for m in getattr(gen, "MODES", ("depth", "leaves", "chain")) if m in kwargs]
    if "mode" not in kwargs and len(modes) == 1:
        kwargs["mode"], kwargs["size"] = modes[0], kwargs.pop(modes[0])
    elif len(modes) > 1:
        raise ck.fail(path, f"give one of {', '.join(modes)}, not several")
    try:
        made = gen.generate(**kwargs)
    except TypeError as e:
        raise ck.fail(path, f"bad generator settings: {e}") from None
    except TreeikError as e:
        raise ck.fail(path, f"the generator refused these settings: {e}") from None
    if isinstance(made, tuple):  # (text, reference solution)
        made = made[0]
    text = made.to_text() if isinstance(made, Scenario) else str(made)
    try:
        Scenario.parse(text)
    except TreeikError as e:
        raise ck.fail(path, f"the generator made a scenario that does not parse: {e}") from None
    label = "generated-" + "-".join(f"{k}{v}" for k, v in settings.items())
    return ScenarioEntry(label, text)


def iter_tasks(runs: Iterable[Run], skip: set[str] | None = None) -> Iterator[dict[str, Any]]:
    """Tasks of ``runs`` whose run id is not in ``skip``."""
    skip = skip or set()
    for r in runs:
        if r.run_id not in skip:
            yield r.task()

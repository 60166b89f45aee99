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
from typing import Any

from treeik._core import Scenario, TreeikError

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


# Names the engine accepts (the same strings as treeik.PRESETS etc.); taken from the
# engine module when it is there so that a new operator needs no change here.
def _names(attr: str, fallback: Sequence[str]) -> list[str]:
    import treeik

    return list(getattr(treeik, attr, fallback))


def presets() -> list[str]:
    """Valid preset names."""
    return _names("PRESETS", ["fast", "seed"])


def crossovers() -> list[str]:
    """Valid crossover operator names."""
    return _names("CROSSOVERS", ["random-child", "best-child"])


def mutations() -> list[str]:
    """Valid mutation operator names."""
    return _names("MUTATIONS", ["uniform", "one-depth", "random-subtree"])


def _selections() -> list[str]:
    return _names("SELECTIONS", ["seed", "idea-ranked"])


def _objectives() -> list[str]:
    return _names("OBJECTIVES", ["linear", "squared"])


#: Engine keyword parameters a grid may vary, with the kind of value each takes.
PARAMETERS: dict[str, str] = {
    "population": "int",
    "infeasible_share": "float",
    "mutation": "mutation",
    "mutation_chance": "float",
    "mutation_angle": "float",
    "generations_per_level": "int",
    "crossover": "crossover",
    "crossover_paths": "paths",
    "tournament": "int",
    "direct_inheritance": "float",
    "objective": "objective",
    "selection": "selection",
    "walls": "bool",
    "threads": "int",
}

_TOP_KEYS = {
    "name",
    "description",
    "scenarios",
    "presets",
    "crossovers",
    "mutations",
    "seeds",
    "params",
    "stop",
    "group",
}
_GROUP_KEYS = {"name", "scenarios", "presets", "crossovers", "mutations", "seeds", "params"}
_STOP_KEYS = {"max_generations", "time_limit", "target_distance"}
_GENERATE_KEYS = {"generate"}
DEFAULT_TARGET_DISTANCE = 1e-6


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
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise SpecError(f"cannot read the sweep specification: {e.strerror or e}", file=str(p)) from None
    except UnicodeDecodeError as e:
        raise SpecError(f"not UTF-8 text ({e.reason})", file=str(p)) from None
    return parse_spec(text, path=p)


def parse_spec(text: str, *, path: str | Path = "<string>") -> Spec:
    """Parse and check the TOML ``text`` of a sweep spec (scenario files resolve against ``path``)."""
    p = Path(path)
    file = str(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        m = re.search(r"\(at line (\d+), column \d+\)", msg)
        line = int(m.group(1)) if m else None
        what = re.sub(r" *\(at .*\)$", "", msg)
        raise SpecError(f"not valid TOML: {what}", file=file, line=line) from None
    ck = _Checker(file, text)
    ck.keys(doc, _TOP_KEYS, [])
    name = doc.get("name", p.stem)
    description = doc.get("description", "")
    for key, val in (("name", name), ("description", description)):
        if not isinstance(val, str):
            raise ck.fail([key], "must be a string")

    stop = _stop(ck, doc.get("stop"))
    base = {k: doc[k] for k in _GROUP_KEYS - {"name"} if k in doc}
    groups_raw = doc.get("group", [])
    if not isinstance(groups_raw, list) or not all(isinstance(g, dict) for g in groups_raw):
        raise ck.fail(["group"], "must be an array of tables: write [[group]] headers")
    cache: dict[str, ScenarioEntry] = {}
    runs: list[Run] = []
    seen: set[str] = set()
    groups = [(None, {})] if not groups_raw else list(enumerate(groups_raw))
    for gi, g in groups:
        gpath: list[str | int] = [] if gi is None else ["group", gi]
        ck.keys(g, _GROUP_KEYS, gpath)
        gname = g.get("name", "" if gi is None else f"group {gi + 1}")
        if not isinstance(gname, str):
            raise ck.fail([*gpath, "name"], "must be a string")

        def pick(key: str, g: dict[str, Any] = g, gpath: list[str | int] = gpath) -> tuple[Any, list[str | int]]:
            if key in g:
                return g[key], [*gpath, key]
            return base.get(key), [key]

        scen_raw, scen_path = pick("scenarios")
        if scen_raw is None:
            raise ck.fail(
                gpath + ["scenarios"] if gi is not None else ["scenarios"],
                "missing: list the scenarios to run (bundled names, files or {generate = {...}})",
            )
        scenarios = _scenarios(ck, scen_raw, scen_path, p.parent, cache)
        preset_raw, preset_path = pick("presets")
        preset_list = _names_list(ck, ["fast"] if preset_raw is None else preset_raw, preset_path, presets())
        params = _params(ck, *pick("params"))
        for key, names, pname in (
            ("crossovers", crossovers(), "crossover"),
            ("mutations", mutations(), "mutation"),
        ):
            raw, rpath = pick(key)
            if raw is None:
                continue
            if pname in params:
                raise ck.fail(rpath, f"given twice: as {key!r} and as params.{pname}; keep one")
            params[pname] = _names_list(ck, raw, rpath, names)
        seeds = _seeds(ck, *pick("seeds"))
        keys = sorted(params)
        for scenario, preset, values, seed in itertools.product(
            scenarios, preset_list, itertools.product(*(params[k] for k in keys)), seeds
        ):
            run = Run(scenario, preset, dict(zip(keys, values, strict=True)), seed, stop, gname, len(runs))
            if run.run_id not in seen:  # groups may overlap: each combination runs once
                seen.add(run.run_id)
                runs.append(run)
    return Spec(path=p, text=text, name=name, description=description, runs=runs, stop=stop)


def _stop(ck: _Checker, raw: Any) -> StopRule:
    if raw is None:
        raise ck.fail(["stop"], "missing: give a [stop] table with max_generations and/or time_limit")
    if not isinstance(raw, dict):
        raise ck.fail(["stop"], "must be a table: [stop] max_generations = ..., time_limit = ...")
    ck.keys(raw, _STOP_KEYS, ["stop"])
    gens = raw.get("max_generations")
    if gens is not None and (isinstance(gens, bool) or not isinstance(gens, int) or gens < 0):
        raise ck.fail(["stop", "max_generations"], f"must be a whole number >= 0, not {gens!r}")
    limit = raw.get("time_limit")
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit > 0):
        raise ck.fail(["stop", "time_limit"], f"must be a number of seconds > 0, not {limit!r}")
    target = raw.get("target_distance", DEFAULT_TARGET_DISTANCE)
    if isinstance(target, bool) or not isinstance(target, (int, float)) or not target >= 0:
        raise ck.fail(["stop", "target_distance"], f"must be a distance >= 0, not {target!r}")
    if gens is None and limit is None:
        raise ck.fail(["stop"], "needs max_generations or time_limit (or both), else a run that never solves never ends")
    return StopRule(gens, None if limit is None else float(limit), float(target))


def _names_list(ck: _Checker, raw: Any, path: list[str | int], valid: list[str]) -> list[str]:
    values = _as_list(raw)
    if not values:
        raise ck.fail(path, "is empty: give at least one name")
    for v in values:
        if v not in valid:
            raise ck.fail(path, f"unknown name {v!r}; choose from: {', '.join(valid)}")
    return list(dict.fromkeys(values))


def _seeds(ck: _Checker, raw: Any, path: list[str | int]) -> list[int]:
    if raw is None:
        raise ck.fail(path, "missing: give seeds = [1, 2, 3] or seeds = {start = 1, stop = 11}")
    if isinstance(raw, dict):
        ck.keys(raw, {"start", "stop", "step"}, path)
        if "stop" not in raw:
            raise ck.fail([*path, "stop"], "missing: a range of seeds needs stop (exclusive)")
        for k in ("start", "stop", "step"):
            v = raw.get(k, 0 if k == "start" else 1)
            if isinstance(v, bool) or not isinstance(v, int) or v < (1 if k == "step" else 0):
                raise ck.fail([*path, k], f"must be a whole number >= {1 if k == 'step' else 0}, not {v!r}")
        seeds = list(range(raw.get("start", 0), raw["stop"], raw.get("step", 1)))
    else:
        seeds = _as_list(raw)
        for s in seeds:
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**64:
                raise ck.fail(path, f"a seed must be a whole number in 0..2**64-1, not {s!r}")
    if not seeds:
        raise ck.fail(path, "gives no seeds")
    return list(dict.fromkeys(seeds))


def _params(ck: _Checker, raw: Any, path: list[str | int]) -> dict[str, list[Any]]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ck.fail(path, "must be a table of parameter = [values]")
    out: dict[str, list[Any]] = {}
    for key, value in raw.items():
        kpath = [*path, key]
        if key in ("preset", "seed"):
            raise ck.fail(kpath, f"is not a parameter here: use the top-level {key}s list")
        kind = PARAMETERS.get(key)
        if kind is None:
            raise ck.fail(kpath, f"unknown engine parameter {key!r}; valid: {', '.join(sorted(PARAMETERS))}")
        if kind == "paths" and isinstance(value, list) and all(isinstance(v, str) for v in value):
            value = [value]  # a flat list of paths is one value, not a grid of single paths
        values = _as_list(value)
        if not values:
            raise ck.fail(kpath, "is empty: give at least one value")
        out[key] = [_param_value(ck, kpath, kind, v) for v in values]
        out[key] = list({json.dumps(v): v for v in out[key]}.values())
    return out


def _param_value(ck: _Checker, path: list[str | int], kind: str, v: Any) -> Any:
    bad = None
    if kind == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            bad = "a whole number"
    elif kind == "float":
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            bad = "a number"
        else:
            v = float(v)
    elif kind == "bool":
        if not isinstance(v, bool):
            bad = "true or false"
    elif kind == "paths":
        if not isinstance(v, list) or not all(isinstance(s, str) and s and set(s) <= {"L", "R"} for s in v):
            bad = 'a list of edge paths made of L and R, e.g. ["L", "R"]'
    else:
        valid = {
            "crossover": crossovers,
            "mutation": mutations,
            "selection": _selections,
            "objective": _objectives,
        }[kind]()
        if v not in valid:
            raise ck.fail(path, f"unknown name {v!r}; choose from: {', '.join(valid)}")
    if bad:
        raise ck.fail(path, f"must be {bad}, not {v!r}")
    return v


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

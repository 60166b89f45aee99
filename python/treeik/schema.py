"""The run parameters as every front end sees them: the core's one parameter table
(``_core.parameters()``: name, type, bounds, a default per preset, one help line) and
the presets, with the declarative check (pydantic, built from the table) that the CLI,
the workbench and the sweep spec all use before the core's own ``check_config``."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from types import ModuleType
from typing import Annotated, Any, Literal, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, ValidationError, create_model

from treeik._core import DEFAULT_PRESET, ConfigError

# DEFAULT_PRESET, the preset used when none is named, comes from the core's preset registry.
#: Parameters every run takes besides the table's: the preset and the random seed.
RUN_KEYS = ("preset", "seed")
#: Largest seed (seeds are unsigned 64-bit integers).
MAX_SEED = 2**64 - 1


def core() -> ModuleType:
    """Where the parameter table, presets, ``check_config``, ``CancelToken`` and ``Scenario.statistics`` come from."""
    from treeik import _core

    return _core


@dataclass(frozen=True)
class Parameter:
    """One row of the core's parameter table."""

    name: str
    type: str  # "int" | "float" | "bool" | "choice" | "paths"
    optional: bool
    minimum: float | None
    maximum: float | None
    exclusive_minimum: bool
    choices: tuple[str, ...]
    defaults: Mapping[str, Any]
    help: str

    @property
    def flag(self) -> str:
        """The command-line flag: ``--name-with-dashes``."""
        return "--" + self.name.replace("_", "-")

    def default(self, preset: str = DEFAULT_PRESET) -> Any:
        """The value ``preset`` (a name or an alias) gives this parameter."""
        return self.defaults[preset_name(preset)]

    def bounds_text(self) -> str:
        """The accepted range as text, e.g. ``[2, 1000000]`` or ``(0, 360]``; empty when unbounded."""
        if self.minimum is None and self.maximum is None:
            return ""
        lo = "-inf" if self.minimum is None else _number(self.minimum)
        hi = "inf" if self.maximum is None else _number(self.maximum)
        return f"{'(' if self.exclusive_minimum else '['}{lo}, {hi}{')' if self.maximum is None else ']'}"

    def to_dict(self) -> dict[str, Any]:
        """The row as JSON (what the workbench's form is built from)."""
        return {
            "name": self.name,
            "type": self.type,
            "optional": self.optional,
            "minimum": self.minimum,
            "maximum": self.maximum,
            "exclusive_minimum": self.exclusive_minimum,
            "choices": list(self.choices) or None,
            "defaults": dict(self.defaults),
            "help": self.help,
        }


def _row(p: Mapping[str, Any]) -> Parameter:
    return Parameter(
        name=p["name"],
        type=p["type"],
        optional=bool(p["optional"]),
        minimum=p.get("minimum"),
        maximum=p.get("maximum"),
        exclusive_minimum=bool(p.get("exclusive_minimum", False)),
        choices=tuple(p.get("choices") or ()),
        defaults=dict(p["defaults"]),
        help=p["help"],
    )


@lru_cache(maxsize=1)
def parameters() -> tuple[Parameter, ...]:
    """The parameter table, in the core's order."""
    return tuple(_row(p) for p in core().parameters())


@lru_cache(maxsize=1)
def track_parameters() -> tuple[Parameter, ...]:
    """The tracking parameter table (``_core.track_parameters()``), in the core's order; each row's
    defaults are under the key ``"track"``. The CLI's ``track`` flags, the API's ``Tracker`` keywords
    and the workbench's Track form all take their bounds from it."""
    return tuple(_row(p) for p in core().track_parameters())


def check_track(params: Mapping[str, Any]) -> dict[str, Any]:
    """The tracking parameters with ``params`` applied, checked by the core (``check_track_config``);
    ConfigError naming the field otherwise."""
    return dict(core().check_track_config(dict(params)))


def parameter(name: str) -> Parameter:
    """The table's row ``name``; ConfigError listing the valid names otherwise."""
    for p in parameters():
        if p.name == name:
            return p
    raise config_error(name, f"unknown parameter; valid ones: {', '.join(parameter_names())}")


def parameter_names() -> list[str]:
    """Names of the table's parameters, in order."""
    return [p.name for p in parameters()]


@lru_cache(maxsize=1)
def presets() -> tuple[dict[str, Any], ...]:
    """The presets: ``{"name", "aliases", "strategy", "help"}`` each."""
    return tuple(dict(p) for p in core().presets())


def preset_choices() -> list[str]:
    """Every name a preset may be given by (names, then aliases)."""
    names = [p["name"] for p in presets()]
    return names + [a for p in presets() for a in p["aliases"] if a not in names]


def preset_name(name: str) -> str:
    """The preset's own name for ``name`` (a name or an alias); ConfigError listing the choices otherwise."""
    for p in presets():
        if name == p["name"] or name in p["aliases"]:
            return str(p["name"])
    raise config_error("preset", f"unknown preset {_show(name)}; choose one of: {', '.join(preset_choices())}")


def preset_defaults(preset: str = DEFAULT_PRESET) -> dict[str, Any]:
    """Every parameter's value under ``preset``."""
    return {p.name: p.default(preset) for p in parameters()}


def config_error(field: str, message: str) -> ConfigError:
    """A ConfigError whose text reads ``field: message`` and whose ``field`` names the parameter
    (``crossover_paths`` for ``crossover_paths[2]``)."""
    err = ConfigError(f"{field}: {message}")
    err.field = field.split("[")[0].split(".")[0]  # type: ignore[attr-defined]
    return err


def _number(v: float) -> str:
    return str(v) if isinstance(v, int) else f"{v:g}"


def _show(v: Any) -> str:
    """A value for an error message, cut short (a 10-million-digit number must not fill the screen)."""
    s = (
        repr(v)
        if not isinstance(v, int) or isinstance(v, bool) or abs(v) < 10**30
        else f"an integer of {len(str(abs(v)))} digits"
    )
    return s if len(s) <= 60 else s[:57] + "..."


# ---------------------------------------------------------------- the declarative check
_PATH = Annotated[str, StringConstraints(strict=True, pattern=r"^[LR]{1,64}$")]


def _annotation(p: Parameter) -> Any:
    bounds: dict[str, Any] = {}
    if p.minimum is not None:
        bounds["gt" if p.exclusive_minimum else "ge"] = p.minimum
    if p.maximum is not None:
        bounds["le"] = p.maximum
    kind: Any
    if p.type == "int":
        kind = Annotated[int, Field(strict=True, **bounds)]
    elif p.type == "float":
        kind = Annotated[float, Field(strict=True, allow_inf_nan=False, **bounds)]
    elif p.type == "bool":
        kind = Annotated[bool, Field(strict=True)]
    elif p.type == "choice":  # the names themselves are the core's to check (it also knows the aliases)
        kind = Annotated[str, Field(strict=True, max_length=100)]
    elif p.type == "paths":
        kind = Annotated[list[_PATH], Field(max_length=100_000)]
    else:  # pragma: no cover - a table type this module does not know yet
        raise TypeError(f"parameter {p.name}: unknown type {p.type!r}")
    return kind | None if p.optional else kind


def build_model(name: str, params: Sequence[Parameter], **extra: Any) -> type[BaseModel]:
    """A pydantic model (``extra="forbid"``) with one optional field per parameter, typed and bounded
    from the table, plus ``extra`` fields (``name=(annotation, default)``)."""
    fields: dict[str, Any] = {p.name: (_annotation(p) | None, None) for p in params}
    return create_model(name, __config__=ConfigDict(extra="forbid"), **extra, **fields)


@lru_cache(maxsize=1)
def params_model() -> type[BaseModel]:
    """The table as a pydantic model (every field optional: an absent one keeps the preset's value)."""
    return build_model("Parameters", parameters())


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation may hold (through Optional, Union and Annotated)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in get_args(annotation) for m in _models_in(arg)]


def _tag_of(model: type[BaseModel]) -> set[Any]:
    """The Literal values of ``model``'s fields (a tagged union's member is recognised by its tag)."""
    return {a for f in model.model_fields.values() if get_origin(f.annotation) is Literal for a in get_args(f.annotation)}


def _valid_names(model: type[BaseModel], loc: Sequence[Any]) -> list[str]:
    """Field names of the (sub)model at ``loc`` (a pydantic error location, tags of tagged unions included)."""
    models = [model]
    for part in loc:
        inner = [sub for m in models if part in m.model_fields for sub in _models_in(m.model_fields[part].annotation)]
        models = inner or [m for m in models if part in _tag_of(m)]
    return sorted({n for m in models for n in m.model_fields})


def located(e: ValidationError, prefix: str = "", model: type[BaseModel] | None = None) -> tuple[str, str]:
    """The first error of a pydantic ValidationError as (field path, message). The path leaves out the
    tags of tagged unions; an unknown key is answered with the valid names (of ``model``'s field there)."""
    err = e.errors(include_url=False)[0]
    tags = _tags(model) if model is not None else set()
    loc = prefix
    for part in err["loc"]:
        if part in tags:
            continue
        loc += f"[{part}]" if isinstance(part, int) else (f".{part}" if loc else str(part))
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        valid = parameter_names() if model is None else _valid_names(model, err["loc"][:-1])
        return loc, f"unknown name; valid ones: {', '.join(valid)}"
    if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
        return f"{loc}.{err['ctx']['discriminator'].strip(chr(39))}", msg
    if err["type"] == "value_error":
        return loc, msg
    if err["type"] == "missing":
        return loc, "missing"
    return loc, f"{msg[0].lower()}{msg[1:]}, got {_show(err.get('input'))}"


def _tags(model: type[BaseModel]) -> set[Any]:
    """Tag values of the tagged unions inside ``model`` (they appear in error locations)."""
    out: set[Any] = set()
    todo, seen = [model], set()
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        for f in m.model_fields.values():
            inner = _models_in(f.annotation)
            if len(inner) > 1:
                out |= {t for sub in inner for t in _tag_of(sub)}
            todo += inner
    return out


def check_types(params: Mapping[str, Any]) -> dict[str, Any]:
    """Types and bounds of ``params`` from the table; ConfigError naming the field. Only the given keys come back."""
    try:
        model = params_model().model_validate(dict(params))
    except ValidationError as e:
        raise config_error(*located(e)) from None
    return {k: getattr(model, k) for k in params}


def check(preset: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """The full check every front end uses: the table's types and bounds, then the core's
    ``check_config`` (names, cross-field rules). Returns the full config (defaults + ``params``)."""
    clean = check_types(params)
    return dict(core().check_config(preset_name(preset), clean))


def check_seed(v: Any) -> int | None:
    """A seed: None (random) or an integer in ``[0, 2**64 - 1]``; ConfigError naming ``seed`` otherwise."""
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= MAX_SEED:
        raise config_error("seed", f"must be an integer in [0, 2**64 - 1], got {_show(v)}")
    return v


def is_finite_number(v: Any) -> bool:
    """A real number that is not NaN or infinite (booleans are not numbers)."""
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)

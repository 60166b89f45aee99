"""The workbench's WebSocket protocol: limits, the parameter form (from the core's
parameter table) and the pydantic models of every message a browser sends
(docs/gui.md describes it).

Validation is pure: :func:`decode` takes the text and returns a validated message
or raises :class:`ProtocolError` naming the field, which the session turns into an
``{"type": "error"}`` answer without closing the socket.
"""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Container, Iterable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Annotated, Any, Literal, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, PlainValidator, ValidationError

from treeik import schema
from treeik._files import json_int
from treeik._seed import is_seed

# ---------------------------------------------------------------- limits
#: Longest text message accepted on the WebSocket (an upload travels in one message).
MAX_MESSAGE_CHARS = 2 * 1024 * 1024
#: Largest scenario file accepted from the browser (HTTP parse and WebSocket load).
MAX_UPLOAD_BYTES = 1024 * 1024
#: Longest label of an uploaded file (the label is only shown, never used as a path).
MAX_NAME_CHARS = 200
#: Population bounds.
MAX_POPULATION = 20_000
#: Population size x edges: the joint angles one run may hold.
MAX_ANGLES = 4_000_000
#: Edges of a scenario run in the workbench.
MAX_EDGES = 4096
#: Visible individuals (drawn and streamed per frame).
MAX_VISIBLE = 200
#: Visible individuals x edges: segments in one frame.
MAX_FRAME_SEGMENTS = 50_000
#: Generations per "Evolve" request.
MAX_GENERATIONS = 1_000_000
#: Generations per frame (the speed control).
MAX_GENERATIONS_PER_FRAME = 1000
#: Replay memory: at most this many generations are kept ...
MAX_REPLAY_GENERATIONS = 1000
#: ... and at most this many stored numbers (float32 segment coordinates) per run.
MAX_REPLAY_FLOATS = 4_000_000
#: Generations one run may evolve in all (the engine keeps every generation's statistics).
MAX_RUN_GENERATIONS = 1_000_000
#: Statistics kept per run for export: generation 0 and the latest generations, this many rows in all.
MAX_EXPORT_GENERATIONS = 100_000
#: Longest ``export`` message text; a longer file is sent in parts (``part``, ``parts``).
MAX_EXPORT_CHARS = 1024 * 1024
#: Messages of one tab waiting while its run works; more are answered with an error and dropped.
MAX_WAITING = 64
#: Largest seed (seeds are unsigned 64-bit integers).
MAX_SEED = schema.MAX_SEED
#: Export kinds.
EXPORTS = ("statistics-csv", "statistics-json", "board-svg", "solution", "config")


class ProtocolError(ValueError):
    """A message that breaks the protocol; ``field`` names the offending field when there is one."""

    def __init__(self, message: str, field: str | None = None, request: str | None = None) -> None:
        super().__init__(message)
        self.field = field
        #: The type of the message refused, when it was known (answered as the error's ``request``).
        self.request = request


# ---------------------------------------------------------------- parameters (from the core's table)
#: Table parameters the workbench does not offer: the server chooses the threads.
HIDDEN = ("threads",)
#: The workbench's own caps, tighter than the core's (one tab must not hold the whole machine).
CAPS: dict[str, int] = {"population": MAX_POPULATION, "tournament": MAX_POPULATION}


def offered(rows: Iterable[schema.Parameter], hidden: Container[str], caps: Mapping[str, float]) -> list[schema.Parameter]:
    """The rows of a parameter table the workbench offers: ``hidden`` ones left out, ``caps``
    applied to the maxima (only ever lower)."""
    out = []
    for p in rows:
        if p.name in hidden:
            continue
        cap = caps.get(p.name)
        if cap is not None and (p.maximum is None or p.maximum > cap):
            p = dataclasses.replace(p, maximum=cap)
        out.append(p)
    return out


def parameters() -> list[schema.Parameter]:
    """The table's parameters the workbench offers, with its caps applied."""
    return offered(schema.parameters(), HIDDEN, CAPS)


def _label(name: str) -> str:
    return name.replace("_", " ").capitalize()


def _percent(p: schema.Parameter) -> bool:
    return p.type == "float" and p.minimum == 0 and p.maximum == 1


def form() -> list[dict[str, Any]]:
    """The form's fields for ``GET /api/defaults``: the preset, then the table's rows (type, bounds,
    choices, a default per preset, help) with a label and whether to show a share as a percentage."""
    names = [p["name"] for p in schema.presets()]
    preset = {
        "name": "preset",
        "type": "choice",
        "optional": False,
        "minimum": None,
        "maximum": None,
        "exclusive_minimum": False,
        "choices": names,
        "defaults": {n: n for n in names},
        "default": schema.DEFAULT_PRESET,
        "help": "; ".join(f"{p['name']}: {p['help']}" for p in schema.presets()),
        "label": "Preset",
        "percent": False,
    }
    rows = [preset]
    for p in parameters():
        row = p.to_dict()
        row.update(default=p.default(schema.DEFAULT_PRESET), label=_label(p.name), percent=_percent(p))
        rows.append(row)
    return rows


def preset_values() -> dict[str, dict[str, Any]]:
    """Each preset's value of every offered parameter (what the form shows when the preset is chosen)."""
    offered = [p.name for p in parameters()]
    return {
        n: {k: v for k, v in schema.preset_defaults(n).items() if k in offered} for n in (p["name"] for p in schema.presets())
    }


def _preset(v: Any) -> str:
    if not isinstance(v, str) or v not in schema.preset_choices():
        raise ValueError(f"unknown preset {_show(v)}; choose one of: {', '.join(schema.preset_choices())}")
    return v


Preset = Annotated[str, PlainValidator(_preset)]


@lru_cache(maxsize=1)
def params_model() -> type[BaseModel]:
    """The ``params`` object of ``load`` and ``configure``: the preset and the offered table parameters."""
    return schema.build_model("WorkbenchParams", parameters(), preset=(Preset | None, None))


def check_params(raw: Any) -> dict[str, Any]:
    """Validate a ``params`` object: the table's names, types and bounds (with the workbench's caps),
    then the core's own check (names, cross-field rules). Returns the given values, cleaned."""
    try:
        model = params_model().model_validate(raw)
    except ValidationError as e:
        raise ProtocolError(*_message(e, "params", params_model())) from None
    given = {k: getattr(model, k) for k in model.model_fields_set}
    preset = given.get("preset") or schema.DEFAULT_PRESET
    try:
        schema.core().check_config(schema.preset_name(preset), {k: v for k, v in given.items() if k != "preset"})
    except schema.ConfigError as e:
        field = getattr(e, "field", None) or "params"
        raise ProtocolError(f"params.{e}", f"params.{field}" if field != "params" else field) from None
    return given


#: Workbench settings that are not engine parameters.
VIEW_DEFAULTS: dict[str, Any] = {"visible": 50, "generations": 100, "generations_per_frame": 1}


# ---------------------------------------------------------------- messages
def _show(v: Any) -> str:
    s = json.dumps(v) if isinstance(v, (str, int, float, bool, type(None))) else type(v).__name__
    return s if len(s) <= 40 else s[:37] + "..."


def _seed(v: Any) -> int | None:
    """A seed: null (random), or an integer in [0, 2**64 - 1] given as a JSON number or as a decimal
    string (JavaScript numbers cannot carry every 64-bit integer exactly)."""
    if v is None:
        return None
    if isinstance(v, str):
        if not re.fullmatch(r"[0-9]{1,20}", v):
            raise ValueError(f"must be a whole number from 0 to {MAX_SEED}, got {_show(v)}")
        v = int(v)
    if not is_seed(v):
        if isinstance(v, int) and not isinstance(v, bool):
            raise ValueError(f"must be between 0 and {MAX_SEED}, got {_show(v)}")
        raise ValueError(f"must be an integer (or a decimal string), got {_show(v)}")
    return v


def _ident(v: Any) -> int | str | None:
    if v is None or (isinstance(v, (int, str)) and not isinstance(v, bool) and len(str(v)) <= 64):
        return v
    raise ValueError("must be a short string or integer")


def _text(v: Any) -> str:
    if not isinstance(v, str):
        raise ValueError("must be the uploaded file's content")
    if len(v.encode("utf-8", "surrogatepass")) > MAX_UPLOAD_BYTES:
        raise ValueError(f"the uploaded file is over the {MAX_UPLOAD_BYTES} byte limit")
    return v


def _params(v: Any) -> dict[str, Any]:
    return check_params(v)


Seed = Annotated[Any, PlainValidator(_seed)]
Count = Annotated[int, Field(strict=True, ge=0)]


class _Message(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class Bundled(_Message):
    """A bundled scenario, by name."""

    source: Literal["bundled"]
    name: Annotated[str, Field(max_length=MAX_NAME_CHARS)]


class Cli(_Message):
    """The scenario file given on the command line."""

    source: Literal["cli"]


class Upload(_Message):
    """An uploaded file's text; ``name`` is only a label."""

    source: Literal["upload"]
    name: Any = None
    text: Annotated[Any, PlainValidator(_text)]


class Load(_Message):
    """Load a scenario and start a run on it (``params``, ``seed`` and ``visible`` as in ``configure``)."""

    type: Literal["load"]
    scenario: Annotated[Bundled | Cli | Upload, Field(discriminator="source")]
    params: Annotated[Any, PlainValidator(_params)] = None
    seed: Seed = None
    visible: Annotated[int, Field(strict=True, ge=1, le=MAX_VISIBLE)] | None = None


class Configure(_Message):
    """Start a new run on the loaded scenario with these parameters (absent ones: unchanged)."""

    type: Literal["configure"]
    params: Annotated[Any, PlainValidator(_params)] = None
    seed: Seed = None
    visible: Annotated[int, Field(strict=True, ge=1, le=MAX_VISIBLE)] | None = None


class Evolve(_Message):
    """Evolve this many generations, streaming frames."""

    type: Literal["evolve"]
    generations: Annotated[int, Field(strict=True, ge=1, le=MAX_GENERATIONS)]
    #: Go on evolving after an exact pose is found (by default the evolution stops there).
    continue_after_exact: Annotated[bool, Field(strict=True)] = False


class Step(_Message):
    """Evolve one generation."""

    type: Literal["step"]


class Pause(_Message):
    """Pause a streaming evolution."""

    type: Literal["pause"]


class Resume(_Message):
    """Resume a paused evolution."""

    type: Literal["resume"]


class Stop(_Message):
    """Stop a streaming evolution (at the next generation)."""

    type: Literal["stop"]


class Speed(_Message):
    """Generations per frame."""

    type: Literal["speed"]
    generations_per_frame: Annotated[int, Field(strict=True, ge=1, le=MAX_GENERATIONS_PER_FRAME)]


class Replay(_Message):
    """Send the kept individuals of an earlier generation."""

    type: Literal["replay"]
    generation: Count


class Export(_Message):
    """Send a file: statistics, the board, the solution or the configuration."""

    type: Literal["export"]
    what: Literal[EXPORTS]  # type: ignore[valid-type]
    generation: Count | None = None


class Ping(_Message):
    """Answered by a pong carrying the same id."""

    type: Literal["ping"]
    id: Annotated[Any, PlainValidator(_ident)] = None


#: The one registry of the messages a client may send: each type and the model that checks it.
#: The run view's types are registered below, the Edit mode's by gui/editor.py and Track mode's
#: by gui/track.py; :data:`CLIENT_TYPES` and ``decode`` read it, and so does the protocol fuzz test.
MESSAGES: dict[str, type[BaseModel]] = {}
#: Message types a client may send, in registration order (rebuilt by :func:`register`).
CLIENT_TYPES: tuple[str, ...] = ()


def message_type(model: type[BaseModel]) -> str:
    """The type a message model accepts: the one value of its ``type: Literal[...]`` field."""
    field = model.model_fields.get("type")
    values = get_args(field.annotation) if field is not None and get_origin(field.annotation) is Literal else ()
    if len(values) != 1 or not isinstance(values[0], str):
        raise TypeError(f'{model.__name__}: a message model needs a field type: Literal["its_type"]')
    return values[0]


def register(models: Iterable[type[BaseModel]] | Mapping[str, type[BaseModel]]) -> None:
    """Accept more message types, each validated by its own model and named by the model's
    ``type`` literal (a mapping's keys must be those names). A type registered twice with another
    model is refused: two modes must not claim one message."""
    global CLIENT_TYPES
    pairs = list(models.items()) if isinstance(models, Mapping) else [(message_type(m), m) for m in models]
    for kind, model in pairs:
        if kind != message_type(model):
            raise TypeError(f"message {kind!r}: its model {model.__name__} accepts type {message_type(model)!r}")
        if MESSAGES.get(kind, model) is not model:
            raise TypeError(f"message {kind!r}: already registered by {MESSAGES[kind].__name__}")
        MESSAGES[kind] = model
    CLIENT_TYPES = tuple(MESSAGES)


register([Load, Configure, Evolve, Step, Pause, Resume, Stop, Speed, Replay, Export, Ping])


def _message(e: ValidationError, prefix: str = "", model: type[BaseModel] | None = None) -> tuple[str, str]:
    """(message, field) of a pydantic error, the field path first in the message."""
    field, text = schema.located(e, prefix, model)
    return (f"{field}: {text}" if field else text), (re.sub(r"(\[\d+\])+$", "", field) or None)  # type: ignore[return-value]


def decode(text: str) -> _Message:
    """Decode and validate one client message: a JSON object whose ``type`` names a known message."""
    if len(text) > MAX_MESSAGE_CHARS:
        raise ProtocolError(f"message is over the {MAX_MESSAGE_CHARS} character limit")
    try:
        msg = json.loads(text, parse_int=json_int)  # a 5,000-digit number: inf, refused at its field
    except json.JSONDecodeError as e:
        raise ProtocolError(f"malformed JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    except RecursionError:
        raise ProtocolError("malformed JSON: nested too deeply") from None
    except ValueError as e:  # an integer of more digits than Python converts
        raise ProtocolError(f"malformed JSON: {str(e)[:100]}") from None
    if not isinstance(msg, dict):
        raise ProtocolError('a message must be a JSON object with a "type" field')
    kind = msg.get("type")
    if not isinstance(kind, str):
        raise ProtocolError('a message needs a "type" field (a string)', "type")
    model = MESSAGES.get(kind)
    if model is None:
        raise ProtocolError(f"unknown message type {_show(kind)}; known: {', '.join(CLIENT_TYPES)}", "type")
    try:
        return model.model_validate(msg)
    except ProtocolError as e:
        e.request = kind
        raise
    except ValidationError as e:
        inner = _inner_protocol_error(e)
        if inner is not None:
            inner.request = kind
            raise inner from None
        message, field = _message(e, "", model)
        raise ProtocolError(message, field, kind) from None


def _inner_protocol_error(e: ValidationError) -> ProtocolError | None:
    """A ProtocolError raised by a nested check (``params``) comes back wrapped; unwrap it."""
    for err in e.errors(include_url=False):
        cause = (err.get("ctx") or {}).get("error")
        if isinstance(cause, ProtocolError):
            return cause
    return None


def peek_type(text: str) -> str | None:
    """The ``type`` of a short message, without validating it (None when it has none or is long)."""
    if len(text) > 200:
        return None
    try:
        msg = json.loads(text)
    except ValueError:  # JSONDecodeError, or an integer of too many digits
        return None
    except RecursionError:
        return None
    kind = msg.get("type") if isinstance(msg, dict) else None
    return kind if isinstance(kind, str) and len(kind) <= 40 else None


def int_in(v: int, name: str, lo: int, hi: int) -> int:
    """``v`` (an already validated integer) within ``[lo, hi]``, else ProtocolError naming ``name``."""
    if not lo <= v <= hi:
        raise ProtocolError(f"{name} must be between {lo} and {hi}, got {v}", name)
    return v


@dataclass
class ScenarioRef:
    """Where a scenario comes from: a bundled name, the command line's file, or uploaded text."""

    source: str  # "bundled" | "cli" | "upload"
    name: str
    text: str | None = None


def scenario_ref(raw: Bundled | Cli | Upload, bundled: list[str], cli_name: str | None) -> ScenarioRef:
    """The scenario a validated ``scenario`` field names (a bundled name must exist; ``cli`` needs a file)."""
    if isinstance(raw, Bundled):
        if raw.name not in bundled:
            raise ProtocolError(
                f"no bundled scenario named {_show(raw.name)}; choose one of: {', '.join(bundled)}", "scenario.name"
            )
        return ScenarioRef("bundled", raw.name)
    if isinstance(raw, Cli):
        if cli_name is None:
            raise ProtocolError("the server was started without a scenario file", "scenario.source")
        return ScenarioRef("cli", cli_name)
    return ScenarioRef("upload", upload_label(raw.name), raw.text)


def upload_label(raw: Any) -> str:
    """A safe display label for an uploaded file: its last path component, printable, bounded."""
    if not isinstance(raw, str) or not raw.strip():
        return "upload.txt"
    base = re.split(r"[\\/]", raw)[-1]
    base = "".join(ch for ch in base if ch.isprintable())[:MAX_NAME_CHARS].strip()
    return base or "upload.txt"


def scenario_summary(sc: Any, ref: ScenarioRef) -> dict[str, Any]:
    """What the page needs to draw a scenario (``sc`` a ``treeik.Scenario``): the ``scenario`` of ``loaded``."""
    return {
        "label": ref.name,
        "source": ref.source,
        "width": sc.width,
        "height": sc.height,
        "start": list(sc.start),
        "targets": [list(t) for t in sc.targets],
        "obstacles": [list(o) for o in sc.obstacles],
        "paths": list(sc.paths),
        "leaves": list(sc.leaves),
        "dof": sc.dof,
        "depth": sc.depth,
    }

"""The workbench's WebSocket protocol: limits, parameter specifications and the
validation of every message a browser sends (docs/gui.md describes it).

Validation is pure: a function takes the decoded JSON and returns clean Python
values or raises :class:`ProtocolError` naming the field, which the server turns
into an ``{"type": "error"}`` answer without closing the socket.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

import treeik

# ---------------------------------------------------------------- limits
#: Longest text message accepted on the WebSocket (an upload travels in one message).
MAX_MESSAGE_CHARS = 2 * 1024 * 1024
#: Largest scenario file accepted from the browser (HTTP parse and WebSocket load).
MAX_UPLOAD_BYTES = 1024 * 1024
#: Longest label of an uploaded file (the label is only shown, never used as a path).
MAX_NAME_CHARS = 200
#: Population bounds.
MAX_POPULATION = 20_000
#: Population size x edges: the genes one run may hold.
MAX_GENES = 4_000_000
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
#: Largest seed (seeds are unsigned 64-bit integers).
MAX_SEED = 2**64 - 1
#: Export kinds.
EXPORTS = ("statistics-csv", "statistics-json", "board-svg", "solution", "config")
#: Message types a client may send.
CLIENT_TYPES = (
    "load",
    "configure",
    "evolve",
    "step",
    "pause",
    "resume",
    "stop",
    "speed",
    "replay",
    "export",
    "ping",
)


class ProtocolError(ValueError):
    """A message that breaks the protocol; ``field`` names the offending field when there is one."""

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


# ---------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Param:
    """One engine parameter as the form shows it and the protocol accepts it."""

    name: str
    kind: str  # "int" | "float" | "choice" | "bool" | "paths"
    default: Any
    label: str
    help: str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = field(default_factory=tuple)
    percent: bool = False  # shown as a percentage, carried as a fraction

    def to_dict(self) -> dict[str, Any]:
        """The specification as JSON for ``GET /api/defaults``."""
        d: dict[str, Any] = {
            "name": self.name,
            "kind": self.kind,
            "default": self.default,
            "label": self.label,
            "help": self.help,
        }
        if self.minimum is not None:
            d["min"] = self.minimum
        if self.maximum is not None:
            d["max"] = self.maximum
        if self.choices:
            d["choices"] = list(self.choices)
        if self.percent:
            d["percent"] = True
        return d


def params() -> list[Param]:
    """The engine parameters in form order, with the original program's defaults."""
    return [
        Param(
            "preset",
            "choice",
            "report",
            "Preset",
            "report: the 2012 report's algorithm (original defaults); fast: exact construction + refinement",
            choices=tuple(treeik.PRESETS),
        ),
        Param("population", "int", 500, "Population size", "individuals per generation", 2, MAX_POPULATION),
        Param(
            "infeasible_share",
            "float",
            0.1,
            "Infeasible share",
            "share of the population kept for infeasible individuals",
            0.0,
            1.0,
            percent=True,
        ),
        Param(
            "mutation",
            "choice",
            "one-depth",
            "Mutation",
            "mutation operator",
            choices=tuple(treeik.MUTATIONS),
        ),
        Param(
            "mutation_chance",
            "float",
            0.5,
            "Mutation chance",
            "probability that a child is mutated",
            0.0,
            1.0,
            percent=True,
        ),
        Param(
            "mutation_angle",
            "float",
            36.0,
            "Mutation angle",
            "largest joint angle change, degrees",
            0.0,
            360.0,
        ),
        Param(
            "generations_per_level",
            "int",
            100,
            "Generations per level",
            "generations spent on each depth of the tree (one-depth mutation)",
            1,
            1_000_000,
        ),
        Param(
            "crossover",
            "choice",
            "random-child",
            "Crossover",
            "crossover operator",
            choices=tuple(treeik.CROSSOVERS),
        ),
        Param(
            "crossover_paths",
            "paths",
            None,
            "Crossover paths",
            "edges where crossover may cut, comma separated (empty: every edge)",
        ),
        Param(
            "tournament",
            "int",
            20,
            "Tournament size",
            "individuals per selection tournament",
            1,
            MAX_POPULATION,
        ),
        Param(
            "direct_inheritance",
            "float",
            0.4,
            "Direct inheritance",
            "share of the next generation copied from the best individuals",
            0.0,
            1.0,
            percent=True,
        ),
        Param(
            "objective",
            "choice",
            "linear",
            "Evaluation",
            "sum of leaf distances (linear) or of their squares",
            choices=tuple(treeik.OBJECTIVES),
        ),
        Param("selection", "choice", "idea", "Selection", "selection scheme", choices=tuple(treeik.SELECTIONS)),
        Param("walls", "bool", True, "Walls", "the board's borders count as obstacles"),
    ]


#: Workbench settings that are not engine parameters.
VIEW_DEFAULTS: dict[str, Any] = {"visible": 50, "generations": 100, "generations_per_frame": 1}

_PATH_RE = re.compile(r"^[LR]{1,64}$")


# ---------------------------------------------------------------- value checks
def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def int_in(v: Any, name: str, lo: int, hi: int) -> int:
    """``v`` as an integer in ``[lo, hi]``, else ProtocolError naming ``name``."""
    if isinstance(v, float) and math.isfinite(v) and v.is_integer():
        v = int(v)
    if not _is_int(v):
        raise ProtocolError(f"{name} must be an integer, got {_show(v)}", name)
    if not lo <= v <= hi:
        raise ProtocolError(f"{name} must be between {lo} and {hi}, got {v}", name)
    return int(v)


def float_in(v: Any, name: str, lo: float, hi: float) -> float:
    """``v`` as a finite number in ``[lo, hi]``, else ProtocolError naming ``name``."""
    if not (_is_int(v) or isinstance(v, float)) or not math.isfinite(v):
        raise ProtocolError(f"{name} must be a finite number, got {_show(v)}", name)
    if not lo <= v <= hi:
        raise ProtocolError(f"{name} must be between {lo:g} and {hi:g}, got {v:g}", name)
    return float(v)


def _show(v: Any) -> str:
    s = json.dumps(v) if isinstance(v, (str, int, float, bool, type(None))) else type(v).__name__
    return s if len(s) <= 40 else s[:37] + "..."


def check_params(raw: Any) -> dict[str, Any]:
    """Validate a ``params`` object: known names, types and bounds. Returns engine keyword arguments."""
    if not isinstance(raw, dict):
        raise ProtocolError("params must be an object of parameter values", "params")
    specs = {p.name: p for p in params()}
    out: dict[str, Any] = {}
    for key, v in raw.items():
        p = specs.get(key)
        if p is None:
            raise ProtocolError(f"unknown parameter {key!r}; known: {', '.join(specs)}", f"params.{key}")
        name = f"params.{key}"
        if p.kind == "int":
            out[key] = int_in(v, name, int(p.minimum or 0), int(p.maximum or 0))
        elif p.kind == "float":
            out[key] = float_in(v, name, float(p.minimum or 0.0), float(p.maximum or 0.0))
        elif p.kind == "choice":
            if v not in p.choices:
                raise ProtocolError(f"{name} must be one of {', '.join(p.choices)}, got {_show(v)}", name)
            out[key] = v
        elif p.kind == "bool":
            if not isinstance(v, bool):
                raise ProtocolError(f"{name} must be true or false, got {_show(v)}", name)
            out[key] = v
        elif p.kind == "paths":
            if v is None or v == []:
                out[key] = None
                continue
            if not isinstance(v, list) or len(v) > MAX_EDGES:
                raise ProtocolError(f"{name} must be null or a list of at most {MAX_EDGES} edge paths", name)
            for i, s in enumerate(v):
                if not isinstance(s, str) or not _PATH_RE.match(s):
                    raise ProtocolError(f"{name}[{i}] must be an edge path of L and R, got {_show(s)}", name)
            out[key] = list(v)
    return out


def check_seed(v: Any) -> int | None:
    """A seed: ``null`` (random), or an integer in ``[0, 2**64 - 1]`` given as a JSON number or as a
    decimal string (JavaScript numbers cannot carry every 64-bit integer exactly)."""
    if v is None:
        return None
    if isinstance(v, str):
        if not re.fullmatch(r"[0-9]{1,20}", v):
            raise ProtocolError(f"seed must be a whole number from 0 to {MAX_SEED}, got {_show(v)}", "seed")
        v = int(v)
    elif isinstance(v, float):
        raise ProtocolError("seed must be an integer (or a decimal string), not a fraction", "seed")
    return int_in(v, "seed", 0, MAX_SEED)


@dataclass
class ScenarioRef:
    """Where a scenario comes from: a bundled name, the command line's file, or uploaded text."""

    source: str  # "bundled" | "cli" | "upload"
    name: str
    text: str | None = None


def check_scenario_ref(raw: Any, bundled: list[str], cli_name: str | None) -> ScenarioRef:
    """Validate the ``scenario`` field of a ``load`` message."""
    if not isinstance(raw, dict):
        raise ProtocolError('scenario must be an object such as {"source": "bundled", "name": "report-example"}', "scenario")
    source = raw.get("source")
    if source == "bundled":
        name = raw.get("name")
        if name not in bundled:
            raise ProtocolError(
                f"no bundled scenario named {_show(name)}; choose one of: {', '.join(bundled)}",
                "scenario.name",
            )
        return ScenarioRef("bundled", str(name))
    if source == "cli":
        if cli_name is None:
            raise ProtocolError("the server was started without a scenario file", "scenario.source")
        return ScenarioRef("cli", cli_name)
    if source == "upload":
        text = raw.get("text")
        if not isinstance(text, str):
            raise ProtocolError("scenario.text must be the uploaded file's content", "scenario.text")
        if len(text.encode("utf-8", "surrogatepass")) > MAX_UPLOAD_BYTES:
            raise ProtocolError(f"the uploaded file is over the {MAX_UPLOAD_BYTES} byte limit", "scenario.text")
        return ScenarioRef("upload", upload_label(raw.get("name")), text)
    raise ProtocolError(f"scenario.source must be bundled, cli or upload, got {_show(source)}", "scenario.source")


def upload_label(raw: Any) -> str:
    """A safe display label for an uploaded file: its last path component, printable, bounded."""
    if not isinstance(raw, str) or not raw.strip():
        return "upload.txt"
    base = re.split(r"[\\/]", raw)[-1]
    base = "".join(ch for ch in base if ch.isprintable())[:MAX_NAME_CHARS].strip()
    return base or "upload.txt"


def decode(text: str) -> dict[str, Any]:
    """Decode one client message: JSON object with a known ``type``."""
    if len(text) > MAX_MESSAGE_CHARS:
        raise ProtocolError(f"message is over the {MAX_MESSAGE_CHARS} character limit")
    try:
        msg = json.loads(text)
    except json.JSONDecodeError as e:
        raise ProtocolError(f"malformed JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    except RecursionError:
        raise ProtocolError("malformed JSON: nested too deeply") from None
    if not isinstance(msg, dict):
        raise ProtocolError('a message must be a JSON object with a "type" field')
    kind = msg.get("type")
    if not isinstance(kind, str):
        raise ProtocolError('a message needs a "type" field (a string)', "type")
    if kind not in CLIENT_TYPES:
        raise ProtocolError(f"unknown message type {_show(kind)}; known: {', '.join(CLIENT_TYPES)}", "type")
    return msg


def require(msg: dict[str, Any], key: str) -> Any:
    """The field ``key`` of ``msg``, or ProtocolError when it is missing."""
    if key not in msg:
        raise ProtocolError(f"{msg['type']} needs the field {key!r}", key)
    return msg[key]

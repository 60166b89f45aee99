"""The workbench's Track mode messages: its limits, the pydantic models of the messages a page may
send (built from the tracking parameter table), and a ``track_load``'s tracking parameters checked
by the core (docs/gui.md, "Track mode"). The handlers are in gui/track.py."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, PlainValidator, create_model

from treeik import schema
from treeik._core import ConfigError
from treeik.gui import protocol as P
from treeik.gui.protocol import ProtocolError

# ---------------------------------------------------------------- limits
#: Message types of Track mode a client may send.
TRACK_TYPES = ("track_motions", "track_load", "track_play", "track_pause", "track_drag", "track_release", "track_export")
#: Tracking parameters the workbench does not offer: the server chooses the threads (TRACK_THREADS).
HIDDEN = ("threads",)
#: The workbench's own caps, lower than the core's: a frame must end in a fraction of a second for
#: the page to stay live (the core allows 10^9 evaluations or an hour per frame, for batch runs).
CAPS: dict[str, float] = {"budget_evals": 100_000, "budget_ms": 1000.0}
#: The motion the page opens on: the simplest bundled one, on the report example.
DEFAULT_MOTION = "circle"
#: Frames one ``track_play`` may ask for.
MAX_PLAY_FRAMES = 100_000
#: Frames kept for the exports and the page's time slider: at most this many ...
MAX_KEPT_FRAMES = 10_000
#: ... and at most this many numbers (angles, targets, start) in all.
MAX_KEPT_NUMBERS = 2_000_000
#: The animation export draws at most the last this many frames (60 s at 30 fps).
MAX_ANIMATION_FRAMES = 1800
#: Points of the motion's path sent with ``track_loaded`` (per moving point: one loop, sampled).
MAX_PATH_POINTS = 1000
#: Largest board coordinate a message may carry (the board's own size is checked too).
MAX_COORD = 1e6
#: Track exports.
TRACK_EXPORTS = ("frames-jsonl", "animation-svg")
#: Worker threads of one tracker: one, so that two tabs tracking share the machine's 2 cores.
TRACK_THREADS = 1
#: After a drag the limb goes on stepping towards the dropped point for at most this many seconds
#: of frames, until it reaches every target (within tracking.EXACT) or turns no joint by more than
#: SETTLE_STEP degrees in a frame (it cannot get closer).
SETTLE_SECONDS = 5.0
SETTLE_STEP = 1e-3
#: ... for this many seconds of frames in a row (a limb planning a change of configuration holds
#: still for a few frames before it moves off).
STILL_SECONDS = 1.0
#: Drag frames are paced at the fps, but never further apart than this (seconds): a tracker at
#: 0.5 fps must still follow the mouse.
MAX_DRAG_INTERVAL = 0.1


def parameters() -> list[schema.Parameter]:
    """The tracking parameter table's rows the workbench offers, its caps applied (only ever lower)."""
    return P.offered(schema.track_parameters(), HIDDEN, CAPS)


def parameter_rows() -> list[dict[str, Any]]:
    """The offered rows as JSON (the page builds its Track fields from them): the table's row, its
    ``default`` (the table's ``defaults["track"]``) and, where the workbench caps it, ``core_maximum``."""
    core = {p.name: p for p in schema.track_parameters()}
    rows = []
    for p in parameters():
        row = p.to_dict()
        row["default"] = p.defaults.get("track")
        if p.maximum != core[p.name].maximum:
            row["core_maximum"] = core[p.name].maximum
        rows.append(row)
    return rows


def limits() -> dict[str, Any]:
    """Track mode's bounds, as the page and docs/gui.md show them: the tracking parameter table's
    rows (``params``, with the workbench's caps) and the workbench's own limits."""
    planner = next(p for p in schema.track_parameters() if p.name == "planner")
    return {
        "params": parameter_rows(),
        "caps": {
            name: {"workbench": cap, "core": next(p.maximum for p in schema.track_parameters() if p.name == name)}
            for name, cap in CAPS.items()
        },
        "planners": list(planner.choices),
        "default_motion": DEFAULT_MOTION,
        "max_angles": P.MAX_ANGLES,
        "max_play_frames": MAX_PLAY_FRAMES,
        "max_kept_frames": MAX_KEPT_FRAMES,
        "max_kept_numbers": MAX_KEPT_NUMBERS,
        "max_animation_frames": MAX_ANIMATION_FRAMES,
        "settle_seconds": SETTLE_SECONDS,
    }


# ---------------------------------------------------------------- message models
Coord = Annotated[float, Field(ge=-MAX_COORD, le=MAX_COORD, allow_inf_nan=False)]


def _target(v: Any) -> int | str:
    """A dragged point: ``"start"`` or a target's index (0 based, the scenario's target order)."""
    if v == "start" or (isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= P.MAX_EDGES):
        return v  # type: ignore[no-any-return]
    raise ValueError(f'must be "start" or a target index from 0 to {P.MAX_EDGES}, got {P._show(v)}')


class TrackMotions(P._Message):
    """``track_motions``: the bundled motions (and scenarios) the page may choose from."""

    type: Literal["track_motions"]


def _load_model() -> type[P._Message]:
    """``track_load``'s model: the motion and scenario, the seed, and one field per offered tracking
    parameter, typed and bounded from the table (``schema.build_model``), plus ``strategy``, the
    older name of ``planner``."""
    table = schema.build_model("TrackParameters", parameters())
    fields: dict[str, Any] = {name: (f.annotation, f) for name, f in table.model_fields.items()}
    return create_model(  # type: ignore[call-overload, no-any-return]
        "TrackLoad",
        __base__=P._Message,
        __doc__="``track_load``: a new tracker on a bundled motion (and the scenario it goes with, unless "
        "``scenario`` names another), or on a still scenario whose targets the page drags (``motion`` null).",
        type=(Literal["track_load"], ...),
        motion=(Annotated[str, Field(max_length=P.MAX_NAME_CHARS)] | None, None),
        scenario=(Annotated[P.Bundled | P.Cli | P.Upload, Field(discriminator="source")] | None, None),
        seed=(P.Seed, None),
        strategy=(table.model_fields["planner"].annotation, None),
        **fields,
    )


TrackLoad = _load_model()


def tracking_params(msg: Any) -> dict[str, Any]:
    """A ``track_load``'s tracking parameters, checked by the core (``schema.check_track``, the
    core's ``check_track_config``): every offered parameter, the table's defaults where the message
    gives none. ProtocolError naming the field otherwise."""
    given = {p.name: getattr(msg, p.name) for p in parameters() if getattr(msg, p.name) is not None}
    if msg.strategy is not None:
        if "planner" in given and given["planner"] != msg.strategy:
            raise ProtocolError("give planner or its older name strategy, not both", "strategy")
        given["planner"] = msg.strategy
    if given.get("budget_evals") is not None and given.get("budget_ms") is not None:
        raise ProtocolError("give budget_evals or budget_ms, not both", "budget_ms")
    if given.get("budget_ms") is not None:
        given["budget_evals"] = None  # a milliseconds budget replaces the default evaluations
    try:
        checked = schema.check_track(given)
    except ConfigError as e:
        field = getattr(e, "field", None)
        raise ProtocolError(str(e), "budget_ms" if field == "budget" else field) from None
    checked.pop("threads", None)
    return checked


class TrackPlay(P._Message):
    """``track_play``: track this many frames (default: the motion's duration), paced at the fps."""

    type: Literal["track_play"]
    frames: Annotated[int, Field(strict=True, ge=1, le=MAX_PLAY_FRAMES)] | None = None


class TrackPause(P._Message):
    """``track_pause``: stop playing (fires the playback's cancel token: the frame under way ends at its next slice)."""

    type: Literal["track_pause"]


class TrackDrag(P._Message):
    """``track_drag``: move a target (by index) or the start point to (x, y); the limb follows."""

    type: Literal["track_drag"]
    target: Annotated[int | str, PlainValidator(_target)]
    x: Coord
    y: Coord


class TrackRelease(P._Message):
    """``track_release``: give the dragged targets and start point back to the motion (or the scenario)."""

    type: Literal["track_release"]


class TrackExport(P._Message):
    """``track_export``: the frames JSONL or the animation (animated SVG); answered by ``export``."""

    type: Literal["track_export"]
    what: Literal[TRACK_EXPORTS]  # type: ignore[valid-type]


MESSAGES: dict[str, type[P._Message]] = {
    "track_motions": TrackMotions,
    "track_load": TrackLoad,
    "track_play": TrackPlay,
    "track_pause": TrackPause,
    "track_drag": TrackDrag,
    "track_release": TrackRelease,
    "track_export": TrackExport,
}
if tuple(MESSAGES) != TRACK_TYPES:  # a message added to one list and not the other
    raise RuntimeError(f"Track mode's message types {tuple(MESSAGES)} differ from TRACK_TYPES {TRACK_TYPES}")
P.register(MESSAGES)

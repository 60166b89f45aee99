"""The workbench's scenario editor, server side: the editor's messages (pydantic models) and their
handlers (docs/gui.md, "Edit mode").

The page sends the scenario's structured parts; the server writes them as scenario text, parses that
text with the core's parser (the same rules as files) and maps a refusal back to the element it
concerns. A valid scenario is then solved live with the fast preset under a bounded budget, and its
canonical text (the core's writer, with comments) is what the page saves or runs.
"""

from __future__ import annotations

import asyncio
import logging
import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field
from starlette.websockets import WebSocketState

import treeik
from treeik import driver
from treeik._core import CancelToken, PoseError, Scenario, ScenarioError, TreeikError
from treeik.driver import OnStep, Stop
from treeik.gui import protocol as P

if TYPE_CHECKING:
    from treeik.gui.tab import Tab

log = logging.getLogger("treeik.gui.editor")

# ---------------------------------------------------------------- limits
#: Message types of the editor a client may send.
#: Largest absolute coordinate, board size or edge length the editor accepts.
MAX_COORD = 1e6
#: Largest absolute joint limit, degrees.
MAX_LIMIT = 1e4
#: Longest edge path (tree depth) in the editor.
MAX_PATH = 64
#: Obstacles of an edited scenario.
MAX_OBSTACLES = 10_000
#: Targets of an edited scenario (one per leaf; a tree of MAX_EDGES edges has fewer leaves).
MAX_TARGETS = P.MAX_EDGES
#: Largest message sequence number (JavaScript integers are exact up to 2**53).
MAX_SEQ = 2**53
#: The live solve: trees with more edges are not solved interactively (a generation of a deeper
#: tree can take seconds, see the scale issue); the page says so instead.
LIVE_MAX_EDGES = 126
#: The live solve (the fast preset through treeik.driver) stops after this many seconds ...
LIVE_SECONDS = 2.0
#: ... or this many pose evaluations, whichever comes first (the evaluations cap usually ends an
#: unsolvable scenario's solve first, so its result does not depend on the machine's speed).
LIVE_EVALUATIONS = 200_000
#: The live solve's seed: the same edit gives the same pose.
LIVE_SEED = 1
#: Leaf distance under which a pose counts as exact.
EXACT_DISTANCE = 1e-6


def limits() -> dict[str, Any]:
    """The editor's bounds, as the page and docs/gui.md show them."""
    return {
        "max_coord": MAX_COORD,
        "max_limit": MAX_LIMIT,
        "max_path": MAX_PATH,
        "max_edges": P.MAX_EDGES,
        "max_targets": MAX_TARGETS,
        "max_obstacles": MAX_OBSTACLES,
        "live_max_edges": LIVE_MAX_EDGES,
        "live_seconds": LIVE_SECONDS,
        "live_evaluations": LIVE_EVALUATIONS,
    }


# ---------------------------------------------------------------- message models
Coord = Annotated[float, Field(ge=-MAX_COORD, le=MAX_COORD, allow_inf_nan=False)]
Limit = Annotated[float, Field(ge=-MAX_LIMIT, le=MAX_LIMIT, allow_inf_nan=False)]
Point = Annotated[list[Coord], Field(min_length=2, max_length=2)]
Segment = Annotated[list[Coord], Field(min_length=4, max_length=4)]


class _Model(BaseModel):
    # strict: no "3" for 3, no true for 1; unknown fields are refused (as protocol.py's messages)
    model_config = ConfigDict(extra="forbid", strict=True)


class EdgeSpec(_Model):
    """One edge as the editor sends it; whether the path is made of L and R and has a parent, and
    whether the length and limits make sense, is the core parser's to say (shown at the edge)."""

    path: Annotated[str, Field(min_length=1, max_length=MAX_PATH, pattern=r"^[A-Za-z]+$")]
    length: Coord
    min: Limit
    max: Limit


class ScenarioParts(_Model):
    """A scenario as structured parts: the lines of a scenario file, without the text."""

    width: Coord
    height: Coord
    start: Point
    targets: Annotated[list[Point], Field(max_length=MAX_TARGETS)]
    edges: Annotated[list[EdgeSpec], Field(max_length=P.MAX_EDGES)]
    obstacles: Annotated[list[Segment], Field(max_length=MAX_OBSTACLES)]


class EditorOpen(_Model):
    """``editor_open``: the parts of a bundled, command-line or uploaded scenario, to edit."""

    type: Literal["editor_open"]
    scenario: Annotated[P.Bundled | P.Cli | P.Upload, Field(discriminator="source")]


class EditorCheck(_Model):
    """``editor_check``: validate the edited scenario; with ``solve``, solve it live."""

    type: Literal["editor_check"]
    seq: Annotated[int, Field(ge=0, le=MAX_SEQ)]
    scenario: ScenarioParts
    label: Annotated[str, Field(max_length=P.MAX_NAME_CHARS)] = "edited.txt"
    solve: bool = True
    walls: bool = True
    objective: Literal["linear", "squared"] = "linear"


#: The editor's messages, checked by protocol.decode like every other message (named by their models).
MESSAGES: dict[str, type[BaseModel]] = {P.message_type(m): m for m in (EditorOpen, EditorCheck)}
P.register(MESSAGES)


# ---------------------------------------------------------------- parts <-> text
def number(v: float) -> str:
    """A number as scenario text that reads back as exactly the same float (as the core writes it)."""
    if v == 0:
        return "0"
    if float(v).is_integer() and abs(v) < 2**53:
        return str(int(v))
    return repr(float(v))


@dataclass(frozen=True)
class Draft:
    """Scenario text written from parts, with the element each line comes from."""

    text: str
    elements: dict[int, dict[str, Any]]  # 1-based line number -> element


def write_draft(parts: ScenarioParts) -> Draft:
    """The parts as scenario-file text, remembering which line holds which element."""
    lines: list[str] = ["# treeik editor draft"]
    elements: dict[int, dict[str, Any]] = {}

    def add(text: str, element: dict[str, Any]) -> None:
        lines.append(text)
        elements[len(lines)] = element

    add(number(parts.width), {"kind": "board", "field": "width"})
    add(number(parts.height), {"kind": "board", "field": "height"})
    add(f"{number(parts.start[0])} {number(parts.start[1])}", {"kind": "start"})
    for i, (x, y) in enumerate(parts.targets):
        add(f"{number(x)} {number(y)}", {"kind": "target", "index": i})
    for e in parts.edges:
        add(f"{e.path} {number(e.length)} {number(e.min)} {number(e.max)}", {"kind": "edge", "path": e.path})
    # without an edge line, obstacle lines would read as targets; the parser's first word is then "no edge lines"
    for i, o in enumerate(parts.obstacles if parts.edges else []):
        add(" ".join(number(v) for v in o), {"kind": "obstacle", "index": i})
    return Draft("\n".join(lines) + "\n", elements)


def parts_of(sc: Scenario) -> dict[str, Any]:
    """A parsed scenario as the editor's parts (edges depth-first)."""
    return {
        "width": sc.width,
        "height": sc.height,
        "start": list(sc.start),
        "targets": [list(t) for t in sc.targets],
        "edges": [{"path": e.path, "length": e.length, "min": e.min, "max": e.max} for e in sc.edges],
        "obstacles": [list(o) for o in sc.obstacles],
    }


_PREFIX = re.compile(r"^.*?:\d+: ")
_COUNT = re.compile(r"target\(s\) but the tree has")
_NO_EDGES = re.compile(r"no edge lines")


def problem_of(err: ScenarioError, draft: Draft) -> dict[str, Any]:
    """A parser refusal of the draft as a problem at the element it concerns."""
    full = str(err)
    message = _PREFIX.sub("", full, count=1)
    line = getattr(err, "line", None)
    if _COUNT.search(message):
        element: dict[str, Any] = {"kind": "targets"}
    elif _NO_EDGES.search(message):
        element = {"kind": "tree"}
    else:
        element = draft.elements.get(line, {"kind": "scenario"}) if isinstance(line, int) else {"kind": "scenario"}
    return {"element": element, "message": message}


def warnings_of(sc: Scenario, walls: bool) -> list[dict[str, Any]]:
    """What is legal but probably unintended: unreachable targets, targets off the board, a start point on a wall."""
    out: list[dict[str, Any]] = []
    leaves = list(sc.leaves)
    for path in sc.unreachable_leaves:
        i = leaves.index(path)
        out.append(
            {
                "element": {"kind": "target", "index": i},
                "message": f"target {i + 1} lies beyond the reach of leaf {path} (the edges from the start add up to less)",
            }
        )
    for i, (x, y) in enumerate(sc.targets):
        if not (0 <= x <= sc.width and 0 <= y <= sc.height):
            out.append({"element": {"kind": "target", "index": i}, "message": f"target {i + 1} lies outside the board"})
    x, y = sc.start
    if walls and (x in (0, sc.width) or y in (0, sc.height)):
        out.append(
            {"element": {"kind": "start"}, "message": "the start point lies on a wall: every root edge touches it (a violation)"}
        )
    return out


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


def pose_report(sc: Scenario, angles: list[float], objective: str, walls: bool) -> dict[str, Any]:
    """A pose evaluated on a scenario: score, violations and the drawing (edges depth-first)."""
    ev = sc.evaluate(angles, objective=objective, walls=walls)
    return {
        "paths": list(sc.paths),
        "angles": [float(a) for a in angles],
        "segments": [[round(float(v), 9) for v in s] for s in ev.segments.tolist()],
        "edge_violations": [int(v) for v in ev.edge_violations.tolist()],
        "score": _finite(float(ev.score)),
        "violations": int(ev.violations),
        "feasible": bool(ev.feasible),
        "max_distance": _finite(float(ev.max_distance)),
        "exact": bool(ev.feasible and ev.max_distance <= EXACT_DISTANCE),
    }


# ---------------------------------------------------------------- the session
class EditorSession:
    """One socket's editor: the pose kept from the last live solve and the live solve in flight."""

    def __init__(self, run: Tab) -> None:
        self.run = run
        self.latest = -1  # seq of the newest check; an older solve stops at its next generation
        self.pose: tuple[tuple[str, ...], list[float]] | None = None  # paths, angles of the last solve
        self.solve_lock = asyncio.Lock()
        self.cancel: CancelToken | None = None  # the live solve's, fired by a newer check
        self.tasks: set[asyncio.Task[None]] = set()

    def handlers(self) -> dict[str, Any]:
        """The editor's message handlers, by type."""
        return {"editor_open": self.on_open, "editor_check": self.on_check}

    async def on_open(self, req: EditorOpen) -> None:
        bench = self.run.bench
        ref = P.scenario_ref(req.scenario, bench.bundled(), bench.cli_name)
        sc = await self.run.loop.run_in_executor(bench.executor, bench.load, ref)
        self.pose = None
        label = ref.name if ref.name.lower().endswith(".txt") else f"{ref.name}.txt"
        await self.run.send({"type": "editor_opened", "label": label, "scenario": parts_of(sc), "limits": limits()})

    async def on_check(self, req: EditorCheck) -> None:
        self.latest = req.seq
        if self.cancel is not None:
            self.cancel.cancel()  # the solve of an older edit stops at its next slice
        label = P.upload_label(req.label)
        result = await self.run.loop.run_in_executor(self.run.bench.executor, self._check, req, label)
        answer, sc = result
        await self.run.send(answer)
        if sc is None or not req.solve:
            return
        if sc.dof > LIVE_MAX_EDGES:
            await self.run.send(
                {
                    "type": "editor_solved",
                    "seq": req.seq,
                    "status": "too-large",
                    "message": f"{sc.dof} edges: the live solve handles at most {LIVE_MAX_EDGES}; use Run to evolve this tree",
                }
            )
            return
        task = asyncio.create_task(self._solve(req, sc))
        self.tasks.add(task)
        task.add_done_callback(self.tasks.discard)

    def _check(self, req: EditorCheck, label: str) -> tuple[dict[str, Any], Scenario | None]:
        """Write, parse and (when valid) evaluate the kept pose; runs in a worker thread."""
        draft = write_draft(req.scenario)
        answer: dict[str, Any] = {"type": "editor_checked", "seq": req.seq}
        try:
            sc = Scenario.parse(draft.text, name=label)
        except ScenarioError as e:
            answer.update(ok=False, problems=[problem_of(e, draft)], warnings=[])
            return answer, None
        text = sc.to_text()
        answer.update(
            ok=True,
            problems=[],
            warnings=warnings_of(sc, req.walls),
            text=text,
            label=label,
            summary={"edges": sc.dof, "leaves": list(sc.leaves), "depth": sc.depth, "obstacles": len(sc.obstacles)},
        )
        if self.pose is not None and self.pose[0] == tuple(sc.paths):
            try:
                answer["pose"] = pose_report(sc, self.pose[1], req.objective, req.walls)
            except PoseError as e:  # the kept pose breaks an edited joint limit: say so, do not clamp
                answer["pose_problem"] = str(e)
        return answer, sc

    async def _solve(self, req: EditorCheck, sc: Scenario) -> None:
        try:
            await self._solve_and_send(req, sc)
        except Exception:  # the socket closed under a solve: nothing to answer
            log.debug("treeik gui: live solve answer not sent", exc_info=True)

    def _gone(self) -> bool:
        return self.run.ws.client_state != WebSocketState.CONNECTED

    async def _solve_and_send(self, req: EditorCheck, sc: Scenario) -> None:
        async with self.solve_lock:
            if req.seq != self.latest:
                return  # a newer edit came in while an older solve ran
            try:
                report = await self.run.loop.run_in_executor(self.run.bench.executor, self._solve_now, req, sc)
            except TreeikError as e:
                await self.run.send({"type": "editor_solved", "seq": req.seq, "status": "failed", "message": str(e)})
                return
            except Exception as e:  # a bug must not end the socket
                log.exception("treeik gui: live solve failed")
                await self.run.send(
                    {"type": "editor_solved", "seq": req.seq, "status": "failed", "message": f"internal error: {e}"}
                )
                return
            if report is None or req.seq != self.latest:
                return  # superseded: the newer edit's answer is the one that counts
            self.pose = (tuple(report["paths"]), report["angles"])
            await self.run.send({"type": "editor_solved", "seq": req.seq, **report})

    def _solve_now(self, req: EditorCheck, sc: Scenario) -> dict[str, Any] | None:
        """The fast preset on ``sc`` through the one driver, within the live budget; None when a newer
        edit (or the socket's closing) cancelled it, at its next slice even inside a generation."""
        cancel = CancelToken()
        self.cancel = cancel
        if req.seq != self.latest:  # a newer check came while this one waited for the worker
            return None
        engine = treeik.Engine(sc, preset="fast", seed=LIVE_SEED, objective=req.objective, walls=req.walls, cancel=cancel)

        def watch(engine: Any, stats: Any) -> None:
            if self._gone() or self.run.cancel.cancelled:
                cancel.cancel()

        stop = Stop(target_distance=EXACT_DISTANCE, max_evaluations=LIVE_EVALUATIONS, time_limit=LIVE_SECONDS)
        outcome = driver.run(engine, stop, [OnStep(watch)], cancel)
        if outcome.reason == "cancelled":
            return None
        best = engine.best_feasible or engine.best
        report = pose_report(sc, best.angles.tolist(), req.objective, req.walls)
        report.update(
            status="exact" if report["exact"] else "best",
            reason=outcome.reason,
            generations=outcome.generation,
            evaluations=outcome.evaluations,
            seconds=round(outcome.seconds, 4),
            seed=LIVE_SEED,
        )
        return report


def attach(run: Tab) -> None:
    """Give a run's socket the editor's message handlers."""
    run.handlers.update(EditorSession(run).handlers())

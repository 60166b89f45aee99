"""Drawing a board as SVG the way the original program did: red obstacles, a
green start point, orange targets, y growing downward; limbs blue where
infeasible and green where feasible."""

from __future__ import annotations

import io
import json
import math
import tempfile
from array import array
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import Any, BinaryIO
from xml.sax.saxutils import escape

import numpy as np

from treeik._core import Scenario

OBSTACLE = "#d62728"
START = "#2ca02c"
TARGET = "#ff7f0e"
FEASIBLE = "#2ca02c"
INFEASIBLE = "#1f77b4"


class _Board:
    """The board's place in the picture: ``scale`` pixels per unit inside a 10-pixel margin, y
    growing downward as in the original; the line width and marker radius that go with the scale."""

    PAD = 10.0

    def __init__(self, scenario: Scenario, scale: float | None) -> None:
        self.w, self.h = scenario.board
        self.scale = 600.0 / max(self.w, self.h) if scale is None else scale
        self.width = self.w * self.scale + 2 * self.PAD
        self.height = self.h * self.scale + 2 * self.PAD
        self.line = max(1.0, self.scale * 0.03)
        self.radius = max(2.5, self.scale * 0.08)

    def at(self, v: float) -> float:
        """A board coordinate (x or y) in pixels."""
        return self.PAD + v * self.scale

    def head(self, title: str, walls: bool) -> list[str]:
        """The document's first lines: the ``<svg>`` element, its title, the white page and the border
        (red when the walls count, grey when they do not)."""
        W, H, X = self.width, self.height, self.at
        return [
            f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.1f}" height="{H:.1f}" viewBox="0 0 {W:.1f} {H:.1f}">',
            f"<title>{escape(title)}</title>",
            f'<rect x="0" y="0" width="{W:.1f}" height="{H:.1f}" fill="white"/>',
            f'<rect x="{X(0):.2f}" y="{X(0):.2f}" width="{self.w * self.scale:.2f}" height="{self.h * self.scale:.2f}" '
            f'fill="none" stroke="{OBSTACLE if walls else "#999999"}" stroke-width="{self.line:.2f}"/>',
        ]


def svg(
    scenario: Scenario,
    limbs: Iterable[tuple[Sequence[Sequence[float]], bool]] = (),
    *,
    scale: float | None = None,
    title: str | None = None,
    walls: bool = True,
) -> str:
    """The board as an SVG document.

    ``limbs`` are ``(segments, feasible)`` pairs, segments as ``x1 y1 x2 y2``;
    infeasible limbs are drawn first so feasible ones lie on top.
    """
    board = _Board(scenario, scale)
    X = Y = board.at
    lw = board.line
    out = board.head(title or scenario.name, walls)
    out.append(f'<g stroke="{OBSTACLE}" stroke-width="{lw * 1.5:.2f}" stroke-linecap="round">')
    for x1, y1, x2, y2 in scenario.obstacles:
        out.append(f'<line x1="{X(x1):.2f}" y1="{Y(y1):.2f}" x2="{X(x2):.2f}" y2="{Y(y2):.2f}"/>')
    out.append("</g>")
    ordered = sorted(limbs, key=lambda limb: limb[1])  # infeasible first, feasible on top
    for segments, feasible in ordered:
        _finite(segments)
        colour = FEASIBLE if feasible else INFEASIBLE
        out.append(f'<g stroke="{colour}" stroke-width="{lw:.2f}" stroke-linecap="round" class="limb">')
        for x1, y1, x2, y2 in segments:
            out.append(f'<line x1="{X(x1):.2f}" y1="{Y(y1):.2f}" x2="{X(x2):.2f}" y2="{Y(y2):.2f}"/>')
        out.append("</g>")
    r = board.radius
    for tx, ty in scenario.targets:
        out.append(f'<circle cx="{X(tx):.2f}" cy="{Y(ty):.2f}" r="{r:.2f}" fill="{TARGET}"/>')
    sx, sy = scenario.start
    out.append(f'<circle cx="{X(sx):.2f}" cy="{Y(sy):.2f}" r="{r * 1.2:.2f}" fill="{START}"/>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _path_d(segments: Sequence[Sequence[float]], X: Callable[[float], float], Y: Callable[[float], float]) -> str:
    return " ".join(f"M{X(x1):.2f} {Y(y1):.2f}L{X(x2):.2f} {Y(y2):.2f}" for x1, y1, x2, y2 in segments)


def animation(
    scenario: Scenario,
    frames: Iterable[Mapping[str, Any]],
    *,
    scale: float | None = None,
    title: str | None = None,
    walls: bool = True,
) -> str:
    """An animated SVG of the limb following ``frames`` (rows of a frames JSONL), as text
    (:func:`write_animation` into memory)."""
    buf = io.BytesIO()
    write_animation(buf, scenario, frames, scale=scale, title=title, walls=walls)
    return buf.getvalue().decode("utf-8")


def write_animation(
    out: BinaryIO,
    scenario: Scenario,
    frames: Iterable[Mapping[str, Any]],
    *,
    scale: float | None = None,
    title: str | None = None,
    walls: bool = True,
) -> int:
    """Write an animated SVG of the limb following ``frames`` to ``out``; returns the number of frames.

    The animation is SMIL (``<animate>`` with ``calcMode="discrete"``): one value
    per frame, shown for one frame interval, looping; it plays in browsers
    without script or CSS. Each frame's limb is drawn from its ``angles`` and its
    ``start`` (the scenario's when absent), green when the pose is feasible and
    blue when not: feasibility is recomputed with the frame's start and
    obstacles, never taken from the row's ``feasible``. Targets, the start point
    and obstacles move when the rows carry ``targets``, ``start`` and ``obstacles``.

    ``frames`` is read once, one row at a time, and the values wait in a temporary
    file, so memory does not grow with the number of frames.
    """
    board = _Board(scenario, scale)
    X = Y = board.at
    targets0 = scenario.targets
    sx0, sy0 = scenario.start
    still = _path_d(scenario.obstacles, X, Y)
    verdicts = _Verdicts(scenario, walls)
    values = _Spool(3 + 2 * len(targets0) + 2)
    steps = _Steps()
    n = 0
    previous: float | None = None
    with values, steps:
        for i, f in enumerate(frames):
            n += 1
            t = float(f.get("time", i / 30.0))
            if previous is not None and t > previous:
                steps.add(t - previous)
            previous = t
            sx, sy = f.get("start", (sx0, sy0))
            ev = scenario.evaluate(f["angles"], walls=walls)
            dx, dy = sx - sx0, sy - sy0
            segs = [(x1 + dx, y1 + dy, x2 + dx, y2 + dy) for x1, y1, x2, y2 in ev.segments.tolist()]
            _finite(segs)
            obstacles = f.get("obstacles")
            values.add(0, _path_d([(a[0], a[1], b[0], b[1]) for a, b in obstacles], X, Y) if obstacles is not None else still)
            values.add(1, _path_d(segs, X, Y))
            feasible = ev.feasible if "start" not in f and obstacles is None else verdicts.feasible(f, (sx, sy))
            values.add(2, FEASIBLE if feasible else INFEASIBLE)
            pts = f.get("targets", targets0)
            for k, p in enumerate(pts):
                values.add(3 + 2 * k, f"{X(p[0]):.2f}")
                values.add(4 + 2 * k, f"{Y(p[1]):.2f}")
            values.add(3 + 2 * len(targets0), f"{X(sx):.2f}")
            values.add(4 + 2 * len(targets0), f"{Y(sy):.2f}")
        if n == 0:
            raise ValueError("an animation needs at least one frame")
        interval = steps.median() if steps.count else 1.0 / 30.0
        dur = f"{n * interval:.6g}s"

        def write(text: str) -> None:
            out.write(text.encode("utf-8"))

        def anim(attribute: str, channel: int) -> None:
            if values.constant(channel):
                return
            write(
                f'<animate attributeName="{attribute}" dur="{dur}" repeatCount="indefinite" calcMode="discrete" values="'
            )
            values.write(channel, out)
            write('"/>')

        lw = board.line
        write("\n".join(board.head(f"{title or scenario.name}: {n} frames, {n * interval:.3g} s", walls)) + "\n")
        write(
            f'<path d="{values.first(0)}" stroke="{OBSTACLE}" stroke-width="{lw * 1.5:.2f}" stroke-linecap="round" fill="none">'
        )
        anim("d", 0)
        write("</path>\n")
        write(
            f'<path class="limb" d="{values.first(1)}" stroke="{values.first(2)}" stroke-width="{lw:.2f}" '
            'stroke-linecap="round" fill="none">'
        )
        anim("d", 1)
        anim("stroke", 2)
        write("</path>\n")
        r = board.radius
        for k in range(len(targets0)):
            cx, cy = values.first(3 + 2 * k), values.first(4 + 2 * k)
            write(f'<circle class="target" cx="{cx}" cy="{cy}" r="{r:.2f}" fill="{TARGET}">')
            anim("cx", 3 + 2 * k)
            anim("cy", 4 + 2 * k)
            write("</circle>\n")
        c = 3 + 2 * len(targets0)
        write(f'<circle class="start" cx="{values.first(c)}" cy="{values.first(c + 1)}" r="{r * 1.2:.2f}" fill="{START}">')
        anim("cx", c)
        anim("cy", c + 1)
        write("</circle>\n</svg>\n")
    return n


def _finite(segments: Sequence[Sequence[float]]) -> None:
    """Refuse (ValueError) segments with a number that is not finite: an SVG never holds ``nan`` or ``inf``."""
    if not all(math.isfinite(v) for s in segments for v in s):
        raise ValueError("a limb's segments are not finite numbers; nothing is drawn")


class _Verdicts:
    """Feasibility of a frame's pose with the frame's own start and obstacles (the scenario moved to
    them), recomputed; the moved scenario is kept while consecutive frames share them."""

    def __init__(self, scenario: Scenario, walls: bool) -> None:
        self.scenario, self.walls = scenario, walls
        self.edges = [(e.path, e.length, e.min, e.max) for e in scenario.edges]
        self.key: Any = None
        self.moved: Scenario | None = None

    def feasible(self, frame: Mapping[str, Any], start: tuple[float, float]) -> bool:
        sc = self.scenario
        obstacles = frame.get("obstacles")
        key = (tuple(start), None if obstacles is None else json.dumps(obstacles))
        if key != self.key:
            segs = sc.obstacles if obstacles is None else [(a[0], a[1], b[0], b[1]) for a, b in obstacles]
            self.moved = Scenario.from_parts(
                sc.width, sc.height, (float(start[0]), float(start[1])), sc.targets, self.edges, segs, name=sc.name
            )
            self.key = key
        assert self.moved is not None
        return self.moved.evaluate(frame["angles"], walls=self.walls).feasible


class _Spool:
    """The values of an animation's channels (one per animated attribute), in order, kept in a
    temporary file in chunks: memory holds at most a chunk per channel, whatever the frames."""

    BUDGET = 8 * 1024 * 1024

    def __init__(self, channels: int) -> None:
        self.file: Any = None
        self.flush_at = max(512, min(1 << 20, self.BUDGET // max(channels, 1)))
        self.firsts: list[str | None] = [None] * channels
        self.same = [True] * channels
        self.repeats = [0] * channels  # values equal to the first one while the channel is constant
        self.parts: list[list[str]] = [[] for _ in range(channels)]
        self.sizes = [0] * channels
        self.chunks = [array("q") for _ in range(channels)]

    def __enter__(self) -> _Spool:
        self.file = tempfile.TemporaryFile()
        return self

    def __exit__(self, *exc: object) -> None:
        self.file.close()

    def add(self, channel: int, value: str) -> None:
        if self.same[channel]:
            first = self.firsts[channel]
            if first is None or value == first:  # a constant channel is written as nothing: only counted
                self.firsts[channel] = value
                self.repeats[channel] += 1
                return
            self.same[channel] = False
            left = self.repeats[channel]
            while left:  # the values so far, all equal to the first one
                m = min(left, max(1, self.flush_at // (len(first) + 1)))
                self.parts[channel].extend([first] * m)
                self._flush(channel)
                left -= m
        self.parts[channel].append(value)
        self.sizes[channel] += len(value) + 1
        if self.sizes[channel] >= self.flush_at:
            self._flush(channel)

    def _flush(self, channel: int) -> None:
        if not self.parts[channel]:
            return
        data = ";".join(self.parts[channel]).encode("utf-8")
        at = self.file.seek(0, 2)
        self.file.write(data)
        self.chunks[channel].extend((at, len(data)))
        self.parts[channel] = []
        self.sizes[channel] = 0

    def first(self, channel: int) -> str:
        return self.firsts[channel] or ""

    def constant(self, channel: int) -> bool:
        return self.same[channel]

    def write(self, channel: int, out: BinaryIO) -> None:
        """Every value of ``channel``, ``;``-separated, to ``out``."""
        self._flush(channel)
        chunks = self.chunks[channel]
        for k in range(0, len(chunks), 2):
            if k:
                out.write(b";")
            self.file.seek(chunks[k])
            out.write(self.file.read(chunks[k + 1]))


class _Steps:
    """Positive time steps between frames, kept in a temporary file; their median (the upper one,
    ``sorted(steps)[count // 2]``) found exactly in four counting passes over 16 bits at a time
    (a positive float's bits sort as the float does), in constant memory."""

    def __init__(self) -> None:
        self.file: Any = None
        self.buffer = array("d")
        self.count = 0

    def __enter__(self) -> _Steps:
        self.file = tempfile.TemporaryFile()
        return self

    def __exit__(self, *exc: object) -> None:
        self.file.close()

    def add(self, step: float) -> None:
        self.buffer.append(step)
        self.count += 1
        if len(self.buffer) >= 65536:
            self.buffer.tofile(self.file)
            self.buffer = array("d")

    def _chunks(self) -> Iterator[np.ndarray]:
        self.file.seek(0)
        while True:
            data = self.file.read(8 << 20)
            if not data:
                break
            yield np.frombuffer(data, dtype=np.uint64)
        if len(self.buffer):
            yield np.frombuffer(self.buffer.tobytes(), dtype=np.uint64)

    def median(self) -> float:
        k = self.count // 2
        prefix = 0
        for shift in (48, 32, 16, 0):
            counts = np.zeros(65536, dtype=np.int64)
            for bits in self._chunks():
                if shift != 48:
                    bits = bits[(bits >> np.uint64(shift + 16)) == np.uint64(prefix)]
                counts += np.bincount(((bits >> np.uint64(shift)) & np.uint64(0xFFFF)).astype(np.int64), minlength=65536)
            below = np.cumsum(counts)
            digit = int(np.searchsorted(below, k, side="right"))
            k -= int(below[digit - 1]) if digit else 0
            prefix = (prefix << 16) | digit
        return float(np.array([prefix], dtype=np.uint64).view(np.float64)[0])

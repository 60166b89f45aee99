"""Drawing a board as SVG the way the original program did: red obstacles, a
green start point, orange targets, y growing downward; limbs blue where
infeasible and green where feasible."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any
from xml.sax.saxutils import escape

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
    frames: Sequence[Mapping[str, Any]],
    *,
    scale: float | None = None,
    title: str | None = None,
    walls: bool = True,
) -> str:
    """An animated SVG of the limb following ``frames`` (rows of a frames JSONL).

    The animation is SMIL (``<animate>`` with ``calcMode="discrete"``): one value
    per frame, shown for one frame interval, looping; it plays in browsers
    without script or CSS. Each frame's limb is drawn from its ``angles`` and its
    ``start`` (the scenario's when absent), green when the row is feasible and
    blue when not; targets, the start point and obstacles move when the rows
    carry ``targets``, ``start`` and ``obstacles``.
    """
    board = _Board(scenario, scale)
    X = Y = board.at
    n = len(frames)
    times = [float(f.get("time", i / 30.0)) for i, f in enumerate(frames)]
    steps = sorted(b - a for a, b in zip(times, times[1:], strict=False) if b > a)
    interval = steps[len(steps) // 2] if steps else 1.0 / 30.0
    dur = f"{n * interval:.6g}s"

    def anim(attribute: str, values: Sequence[str]) -> str:
        if len(set(values)) == 1:
            return ""
        return (
            f'<animate attributeName="{attribute}" dur="{dur}" repeatCount="indefinite" calcMode="discrete" '
            f'values="{";".join(values)}"/>'
        )

    sx0, sy0 = scenario.start
    limbs, colours, starts = [], [], []
    for f in frames:
        sx, sy = f.get("start", (sx0, sy0))
        ev = scenario.evaluate(f["angles"], walls=walls)
        dx, dy = sx - sx0, sy - sy0
        segs = [(x1 + dx, y1 + dy, x2 + dx, y2 + dy) for x1, y1, x2, y2 in ev.segments.tolist()]
        limbs.append(_path_d(segs, X, Y))
        colours.append(FEASIBLE if f.get("feasible", ev.feasible) else INFEASIBLE)
        starts.append((X(sx), Y(sy)))
    lw = board.line
    out = board.head(f"{title or scenario.name}: {n} frames, {n * interval:.3g} s", walls)
    obstacles = [
        _path_d([(a[0], a[1], b[0], b[1]) for a, b in f["obstacles"]], X, Y) if "obstacles" in f else None for f in frames
    ]
    still = _path_d(scenario.obstacles, X, Y)
    values = [o if o is not None else still for o in obstacles]
    out.append(
        f'<path d="{values[0]}" stroke="{OBSTACLE}" stroke-width="{lw * 1.5:.2f}" stroke-linecap="round" fill="none">'
        f"{anim('d', values)}</path>"
    )
    out.append(
        f'<path class="limb" d="{limbs[0]}" stroke="{colours[0]}" stroke-width="{lw:.2f}" stroke-linecap="round" fill="none">'
        f"{anim('d', limbs)}{anim('stroke', colours)}</path>"
    )
    r = board.radius
    for k, (tx0, ty0) in enumerate(scenario.targets):
        pts = [f["targets"][k] if "targets" in f else (tx0, ty0) for f in frames]
        cx = [f"{X(p[0]):.2f}" for p in pts]
        cy = [f"{Y(p[1]):.2f}" for p in pts]
        out.append(
            f'<circle class="target" cx="{cx[0]}" cy="{cy[0]}" r="{r:.2f}" fill="{TARGET}">'
            f"{anim('cx', cx)}{anim('cy', cy)}</circle>"
        )
    scx = [f"{p[0]:.2f}" for p in starts]
    scy = [f"{p[1]:.2f}" for p in starts]
    out.append(
        f'<circle class="start" cx="{scx[0]}" cy="{scy[0]}" r="{r * 1.2:.2f}" fill="{START}">'
        f"{anim('cx', scx)}{anim('cy', scy)}</circle>"
    )
    out.append("</svg>")
    return "\n".join(out) + "\n"

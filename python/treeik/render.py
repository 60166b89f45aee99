"""Drawing a board as SVG the way the original program did: red obstacles, a
green start point, orange targets, y growing downward; limbs blue where
infeasible and green where feasible."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from xml.sax.saxutils import escape

from treeik._core import Scenario

OBSTACLE = "#d62728"
START = "#2ca02c"
TARGET = "#ff7f0e"
FEASIBLE = "#2ca02c"
INFEASIBLE = "#1f77b4"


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
    w, h = scenario.board
    if scale is None:
        scale = 600.0 / max(w, h)
    pad = 10.0
    W, H = w * scale + 2 * pad, h * scale + 2 * pad

    def X(v: float) -> float:
        return pad + v * scale

    def Y(v: float) -> float:
        return pad + v * scale  # y grows downward, as in the original

    lw = max(1.0, scale * 0.03)
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.1f}" height="{H:.1f}" '
        f'viewBox="0 0 {W:.1f} {H:.1f}">',
        f"<title>{escape(title or scenario.name)}</title>",
        f'<rect x="0" y="0" width="{W:.1f}" height="{H:.1f}" fill="white"/>',
    ]
    border = "#d62728" if walls else "#999999"
    out.append(
        f'<rect x="{X(0):.2f}" y="{Y(0):.2f}" width="{w * scale:.2f}" height="{h * scale:.2f}" '
        f'fill="none" stroke="{border}" stroke-width="{lw:.2f}"/>'
    )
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
    r = max(2.5, scale * 0.08)
    for tx, ty in scenario.targets:
        out.append(f'<circle cx="{X(tx):.2f}" cy="{Y(ty):.2f}" r="{r:.2f}" fill="{TARGET}"/>')
    sx, sy = scenario.start
    out.append(f'<circle cx="{X(sx):.2f}" cy="{Y(sy):.2f}" r="{r * 1.2:.2f}" fill="{START}"/>')
    out.append("</svg>")
    return "\n".join(out) + "\n"

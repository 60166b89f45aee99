// Track mode's board (docs/gui.md): the shared board with the motion's path, the pinned points and
// the selected point drawn on top, and the arrow keys' step for a board's size. Used by track.js.

import { Board, COLOURS, dot } from "./board.js";

const PATH_COLOUR = "rgba(255, 127, 14, 0.55)";
const START_PATH_COLOUR = "rgba(44, 160, 44, 0.55)";

/** A "nice" keyboard step for a board of this size: 1, 2 or 5 times a power of ten, about a fiftieth of its smaller side. */
export function keyStep(sc) {
  const raw = Math.min(sc.width, sc.height) / 50;
  const p = 10 ** Math.floor(Math.log10(raw));
  return [1, 2, 5, 10].map((m) => m * p).find((v) => v >= raw * 0.7) ?? raw;
}

/** The Track board: the shared board, then the motion's path, the pinned points and the selection on top. */
export class TrackBoard extends Board {
  draw() {
    super.draw();
    const sc = this.scenario;
    if (!sc || !this.ctx) return;
    const v = this.view, ctx = this.ctx;
    const r = Math.max(4, Math.min(9, v.s * 0.09));
    const path = this.motionPath;
    if (path) {
      ctx.save();
      ctx.lineWidth = 1.5;
      ctx.setLineDash([5, 4]);
      const line = (points, colour) => {
        if (!points || points.length < 2) return;
        ctx.strokeStyle = colour;
        ctx.beginPath();
        ctx.moveTo(v.x(points[0][0]), v.y(points[0][1]));
        for (const [x, y] of points.slice(1)) ctx.lineTo(v.x(x), v.y(y));
        ctx.stroke();
      };
      path.targets.forEach((points) => line(points, PATH_COLOUR));
      line(path.start, START_PATH_COLOUR);
      ctx.restore();
    }
    const at = (what) => (what === "start" ? sc.start : sc.targets[what]);
    for (const what of this.pins || []) {
      const p = at(what);
      if (!p) continue;
      ctx.strokeStyle = COLOURS.highlight;
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.arc(v.x(p[0]), v.y(p[1]), r + 4, 0, 2 * Math.PI);
      ctx.stroke();
      dot(ctx, v, p[0], p[1], 2, COLOURS.highlight); // the pin's head
    }
    const sel = this.selected;
    if (sel !== null && sel !== undefined && at(sel)) {
      const p = at(sel);
      ctx.save();
      ctx.strokeStyle = COLOURS.highlight;
      ctx.lineWidth = 1.5;
      ctx.setLineDash([3, 3]);
      ctx.beginPath();
      ctx.arc(v.x(p[0]), v.y(p[1]), r + 9, 0, 2 * Math.PI);
      ctx.stroke();
      ctx.restore();
    }
  }
}

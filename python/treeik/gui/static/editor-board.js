// The scenario editor's board: the scenario drawn as the run view draws it (y grows downward), with
// handles to drag the start point, targets and obstacle endpoints, obstacles drawn by click-drag,
// the live pose, the selected edge's joint range as an arc, problems marked where they are, and
// pan (drag with the Pan tool, the middle button or Space held) and zoom (wheel, buttons).

import { COLOURS, boardView, distToSegment, dot, drawGround, fitCanvas, obstacleWidth, strokeSegments } from "./board.js";
import { isFree } from "./editor-tree.js";

const PAD = 24;
const HANDLE = 7; // CSS pixels: how near the pointer must be to grab a point
const EDITOR = {
  selected: "#18202d",
  problem: "#d62728",
  warning: "#d9822b",
  sketch: "#9aa6b8",
  arc: "rgba(47, 111, 223, 0.18)",
  arcLine: "#2f6fdf",
  violation: "#8e1b78",
};

export class EditorBoard {
  constructor(canvas, hooks) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.hooks = hooks; // {model(), state(), select(sel), preview(model), commit(model), tool(), snap(v)}
    this.zoom = 1; // relative to the fitted view
    this.panX = 0; // CSS pixels
    this.panY = 0;
    this.drag = null;
    this.spaceHeld = false;
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
    canvas.addEventListener("pointerdown", (e) => this.down(e));
    canvas.addEventListener("pointermove", (e) => this.move(e));
    canvas.addEventListener("pointerup", (e) => this.up(e));
    canvas.addEventListener("pointercancel", () => this.cancel());
    canvas.addEventListener("pointerleave", () => {
      if (this.hover !== null && this.hover !== undefined && !this.drag) {
        this.hover = null;
        this.draw();
      }
    });
    canvas.addEventListener("wheel", (e) => this.wheel(e), { passive: false });
    canvas.addEventListener("contextmenu", (e) => e.preventDefault());
    window.addEventListener("keydown", (e) => {
      if (e.key === " " && document.activeElement === canvas) {
        this.spaceHeld = true;
        e.preventDefault();
      }
    });
    window.addEventListener("keyup", (e) => {
      if (e.key === " ") this.spaceHeld = false;
    });
  }

  resize() {
    Object.assign(this, fitCanvas(this.canvas));
    this.draw();
  }

  /** Board-to-CSS-pixel transform: the fitted view, zoomed and panned. */
  get view() {
    const m = this.hooks.model();
    return boardView(this, m.width, m.height, PAD, this.zoom, this.panX, this.panY);
  }

  fit() {
    this.zoom = 1;
    this.panX = this.panY = 0;
    this.draw();
  }

  zoomBy(f, cx = this.cssW / 2, cy = this.cssH / 2) {
    const v = this.view;
    const bx = v.bx(cx), by = v.by(cy);
    this.zoom = Math.min(200, Math.max(0.05, this.zoom * f));
    const w = this.view; // keep the board point under (cx, cy) in place
    this.panX += cx - w.x(bx);
    this.panY += cy - w.y(by);
    this.draw();
  }

  /** CSS pixel position (relative to the canvas) of board point (x, y). */
  toScreen(x, y) {
    const v = this.view;
    return { x: v.x(x), y: v.y(y) };
  }

  local(e) {
    const r = this.canvas.getBoundingClientRect();
    return { px: e.clientX - r.left, py: e.clientY - r.top };
  }

  /** What lies under CSS pixel (px, py): handles first, then obstacles, then the limb's edges. */
  hit(px, py) {
    const st = this.hooks.state();
    const m = st.model;
    const v = this.view;
    const near = (x, y) => Math.hypot(v.x(x) - px, v.y(y) - py) <= HANDLE + 2;
    if (near(m.start[0], m.start[1])) return { kind: "start" };
    for (let i = m.targets.length - 1; i >= 0; i--) if (near(m.targets[i][0], m.targets[i][1])) return { kind: "target", index: i };
    for (let i = m.obstacles.length - 1; i >= 0; i--) {
      const [x1, y1, x2, y2] = m.obstacles[i];
      if (near(x1, y1)) return { kind: "obstacle", index: i, end: 0 };
      if (near(x2, y2)) return { kind: "obstacle", index: i, end: 1 };
    }
    for (let i = m.obstacles.length - 1; i >= 0; i--) {
      const [x1, y1, x2, y2] = m.obstacles[i];
      if (distToSegment(px, py, v.x(x1), v.y(y1), v.x(x2), v.y(y2)) <= HANDLE) return { kind: "obstacle", index: i };
    }
    for (const [path, s] of st.limb) {
      if (distToSegment(px, py, v.x(s.x1), v.y(s.y1), v.x(s.x2), v.y(s.y2)) <= HANDLE - 2) return { kind: "edge", path };
    }
    return null;
  }

  down(e) {
    this.canvas.focus();
    const { px, py } = this.local(e);
    const st = this.hooks.state();
    const tool = this.hooks.tool();
    const v = this.view;
    const b = { x: v.bx(px), y: v.by(py) };
    this.canvas.setPointerCapture(e.pointerId);
    if (e.button === 1 || e.button === 2 || tool === "pan" || this.spaceHeld) {
      this.drag = { kind: "pan", px, py, panX: this.panX, panY: this.panY };
      return;
    }
    if (e.button !== 0) return;
    if (tool === "target") {
      const m = st.clone();
      m.targets.push([this.hooks.snap(b.x), this.hooks.snap(b.y)]);
      this.hooks.commit(m);
      this.hooks.select({ kind: "target", index: m.targets.length - 1 });
      return;
    }
    if (tool === "obstacle") {
      const x = this.hooks.snap(b.x), y = this.hooks.snap(b.y);
      this.drag = { kind: "draw", x, y, base: st.clone(), px, py };
      return;
    }
    const h = this.hit(px, py);
    if (!h) {
      this.hooks.select(null);
      this.drag = { kind: "pan", px, py, panX: this.panX, panY: this.panY, quiet: true };
      return;
    }
    this.hooks.select(h.kind === "obstacle" ? { kind: "obstacle", index: h.index } : h);
    if (h.kind === "edge") return;
    this.drag = { kind: "move", hit: h, from: b, base: st.clone(), moved: false };
  }

  move(e) {
    const { px, py } = this.local(e);
    const d = this.drag;
    if (!d) {
      const h = this.hooks.tool() === "select" ? this.hit(px, py) : null;
      const over = h && h.kind === "target" ? h.index : null;
      if (over !== this.hover) {
        this.hover = over; // a hovered target shows its label when the labels are on hover
        this.draw();
      }
      this.canvas.style.cursor = this.hooks.tool() === "pan" ? "grab" : h ? (h.kind === "edge" ? "pointer" : "move") : "crosshair";
      return;
    }
    if (d.kind === "pan") {
      this.panX = d.panX + (px - d.px);
      this.panY = d.panY + (py - d.py);
      this.draw();
      return;
    }
    const v = this.view;
    const b = { x: v.bx(px), y: v.by(py) };
    if (d.kind === "draw") {
      d.to = [this.hooks.snap(b.x), this.hooks.snap(b.y)];
      this.draw();
      return;
    }
    // move: the grabbed point (or the whole obstacle) follows the pointer, snapped
    const m = JSON.parse(JSON.stringify(d.base));
    const h = d.hit;
    const snap = this.hooks.snap;
    if (h.kind === "start") m.start = [snap(b.x), snap(b.y)];
    else if (h.kind === "target") m.targets[h.index] = [snap(b.x), snap(b.y)];
    else if (h.kind === "obstacle" && h.end !== undefined) {
      m.obstacles[h.index][2 * h.end] = snap(b.x);
      m.obstacles[h.index][2 * h.end + 1] = snap(b.y);
    } else if (h.kind === "obstacle") {
      const o = d.base.obstacles[h.index];
      const dx = snap(o[0] + b.x - d.from.x) - o[0];
      const dy = snap(o[1] + b.y - d.from.y) - o[1];
      m.obstacles[h.index] = [o[0] + dx, o[1] + dy, o[2] + dx, o[3] + dy].map((c) => Math.round(c * 1e6) / 1e6);
    }
    d.moved = true;
    d.model = m;
    this.hooks.preview(m);
  }

  up(e) {
    const d = this.drag;
    this.drag = null;
    if (this.canvas.hasPointerCapture(e.pointerId)) this.canvas.releasePointerCapture(e.pointerId);
    if (!d) return;
    if (d.kind === "draw") {
      const { px, py } = this.local(e);
      const v = this.view;
      const to = d.to || [this.hooks.snap(v.bx(px)), this.hooks.snap(v.by(py))];
      if (Math.hypot(v.x(to[0]) - d.px, v.y(to[1]) - d.py) < 4) {
        this.draw(); // a click, not a drag: no zero-length obstacle
        return;
      }
      const m = d.base;
      m.obstacles.push([d.x, d.y, to[0], to[1]]);
      this.hooks.commit(m);
      this.hooks.select({ kind: "obstacle", index: m.obstacles.length - 1 });
      return;
    }
    if (d.kind === "move" && d.moved) this.hooks.commit(d.model);
  }

  cancel() {
    const d = this.drag;
    this.drag = null;
    if (d && d.kind === "move" && d.moved) this.hooks.preview(d.base, true);
    this.draw();
  }

  wheel(e) {
    e.preventDefault();
    const { px, py } = this.local(e);
    this.zoomBy(Math.exp(-e.deltaY * 0.0015), px, py);
  }

  draw() {
    const { ctx } = this;
    const st = this.hooks.state();
    const m = st && st.model;
    if (!m || !(m.width > 0 && m.height > 0)) {
      drawGround(ctx, this, null);
      return;
    }
    const v = this.view;
    const flags = st.flags;
    const sel = st.selection;

    const step = st.gridStep;
    drawGround(ctx, this, v, m.width, m.height, step > 0 && (m.width / step) * (m.height / step) <= 40000 && step * v.s >= 6 ? step : 0);
    const boardFlag = flags.get("board");
    ctx.strokeStyle = boardFlag ? EDITOR[boardFlag] : st.walls ? COLOURS.wall : COLOURS.noWall;
    ctx.lineWidth = boardFlag ? 4 : 2;
    ctx.setLineDash(boardFlag ? [8, 5] : []);
    ctx.strokeRect(v.x(0), v.y(0), m.width * v.s, m.height * v.s);
    ctx.setLineDash([]);

    // the limb: solved pose (coloured by the newest evaluation) or a sketch (grey, dashed)
    const width = Math.max(2, Math.min(4, v.s * 0.04));
    ctx.lineCap = "round";
    const res = st.result;
    const leaves = st.leaves;
    const index = res ? new Map(res.paths.map((p, i) => [p, i])) : null;
    const plain = { sketch: [], feasible: [], infeasible: [] };
    const crossing = [];
    const marked = [];
    for (const [path, s] of st.limb) {
      const k = index && index.has(path) ? index.get(path) : -1;
      if (k >= 0 && res.edge_violations[k] > 0) crossing.push(s);
      const f = flags.get(`edge:${path}`);
      if (f || (sel && sel.kind === "edge" && sel.path === path)) marked.push([s, f]);
      plain[k < 0 ? "sketch" : res.feasible ? "feasible" : "infeasible"].push(s);
    }
    // edges that meet an obstacle: a wide translucent band under them
    ctx.strokeStyle = EDITOR.violation;
    ctx.lineWidth = width * 3.2;
    ctx.globalAlpha = 0.35;
    lines(ctx, v, crossing);
    ctx.globalAlpha = 1;
    for (const [s, f] of marked) {
      ctx.strokeStyle = f ? EDITOR[f] : EDITOR.selected;
      ctx.lineWidth = width * 2.6;
      ctx.setLineDash(f ? [6, 4] : []);
      lines(ctx, v, [s]);
    }
    ctx.lineWidth = width;
    for (const [style, colour] of [["sketch", EDITOR.sketch], ["infeasible", COLOURS.infeasible], ["feasible", COLOURS.feasible]]) {
      ctx.strokeStyle = colour;
      ctx.setLineDash(style === "sketch" ? [5, 4] : []);
      lines(ctx, v, plain[style]);
    }
    ctx.setLineDash([]);
    // a leaf that is not on its target: a dotted line to it
    ctx.strokeStyle = COLOURS.target;
    ctx.lineWidth = 1;
    ctx.setLineDash([2, 3]);
    const gaps = [];
    leaves.forEach((path, i) => {
      const s = st.limb.get(path), t = m.targets[i];
      if (s && t && Math.hypot(s.x2 - t[0], s.y2 - t[1]) > 1e-6) gaps.push({ x1: s.x2, y1: s.y2, x2: t[0], y2: t[1] });
    });
    lines(ctx, v, gaps);
    ctx.setLineDash([]);
    // the selected edge's joint: its allowed range as an arc around the joint
    if (sel && sel.kind === "edge" && st.limb.has(sel.path)) this.drawJoint(m, st.limb.get(sel.path), sel.path, v);

    // obstacles
    ctx.lineWidth = obstacleWidth(v.s);
    m.obstacles.forEach(([x1, y1, x2, y2], i) => {
      const f = flags.get(`obstacle:${i}`);
      const chosen = sel && sel.kind === "obstacle" && sel.index === i;
      if (f || chosen) {
        ctx.strokeStyle = f ? EDITOR[f] : EDITOR.selected;
        ctx.globalAlpha = 0.35;
        ctx.lineWidth = Math.max(8, v.s * 0.12);
        strokeSegments(ctx, v, [[x1, y1, x2, y2]]);
        ctx.globalAlpha = 1;
        ctx.lineWidth = obstacleWidth(v.s);
      }
      ctx.strokeStyle = COLOURS.obstacle;
      strokeSegments(ctx, v, [[x1, y1, x2, y2]]);
      if (chosen) for (const [hx, hy] of [[x1, y1], [x2, y2]]) square(ctx, v.x(hx), v.y(hy), 5);
    });
    if (this.drag && this.drag.kind === "draw" && this.drag.to) {
      ctx.strokeStyle = COLOURS.obstacle;
      ctx.globalAlpha = 0.6;
      strokeSegments(ctx, v, [[this.drag.x, this.drag.y, ...this.drag.to]]);
      ctx.globalAlpha = 1;
    }

    // targets (numbered in leaf order) and the start point
    const r = Math.max(5, Math.min(9, v.s * 0.09));
    ctx.font = "600 11px system-ui, sans-serif";
    ctx.textBaseline = "middle";
    // labels: all, none, or only the hovered and the selected target's ("auto": all up to 12 targets,
    // beyond that they would cover each other)
    const mode = st.labels === "auto" || !st.labels ? (m.targets.length <= 12 ? "all" : "hover") : st.labels;
    this.labelMode = mode;
    const labelled = (i) => mode === "all" || (mode === "hover" && (i === this.hover || (sel && sel.kind === "target" && sel.index === i)));
    ctx.fillStyle = COLOURS.target;
    ctx.beginPath();
    m.targets.forEach(([tx, ty], i) => {
      const f = flags.get(`target:${i}`) || (i >= leaves.length ? "problem" : null);
      const chosen = sel && sel.kind === "target" && sel.index === i;
      if (f || chosen) {
        ctx.fill(); // the circles so far, before the ring starts a path of its own
        ring(ctx, v.x(tx), v.y(ty), r + 4, f ? EDITOR[f] : EDITOR.selected);
        ctx.fillStyle = COLOURS.target;
        ctx.beginPath();
      }
      ctx.moveTo(v.x(tx) + r, v.y(ty));
      ctx.arc(v.x(tx), v.y(ty), r, 0, 2 * Math.PI);
    });
    ctx.fill();
    if (mode !== "none") {
      ctx.fillStyle = COLOURS.label;
      m.targets.forEach(([tx, ty], i) => {
        if (labelled(i)) ctx.fillText(`${i + 1}${leaves[i] ? " " + leaves[i] : ""}`, v.x(tx) + r + 4, v.y(ty) - r);
      });
    }
    const sf = flags.get("start");
    if (sf || (sel && sel.kind === "start")) ring(ctx, v.x(m.start[0]), v.y(m.start[1]), r * 1.2 + 4, sf ? EDITOR[sf] : EDITOR.selected);
    dot(ctx, v, m.start[0], m.start[1], r * 1.2, COLOURS.start);
  }

  /** The joint of edge `path`: the allowed directions (parent direction + [min, max]) as a wedge. */
  drawJoint(m, s, path, v) {
    const { ctx } = this;
    const e = m.edges.find((x) => x.path === path);
    const cx = v.x(s.x1), cy = v.y(s.y1);
    const radius = Math.max(22, Math.min(90, 0.45 * e.length * v.s));
    // direction d points along (sin d, cos d): on the canvas that is the angle pi/2 - d
    const theta = (d) => Math.PI / 2 - (d * Math.PI) / 180;
    ctx.fillStyle = EDITOR.arc;
    ctx.strokeStyle = EDITOR.arcLine;
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    if (isFree(e)) {
      ctx.arc(cx, cy, radius, 0, 2 * Math.PI);
    } else {
      ctx.moveTo(cx, cy);
      ctx.arc(cx, cy, radius, theta(s.parentDir + e.min), theta(s.parentDir + e.max), true);
      ctx.closePath();
    }
    ctx.fill();
    ctx.stroke();
    // the parent's direction (angle 0) as a thin reference line
    ctx.setLineDash([3, 3]);
    ctx.beginPath();
    ctx.moveTo(cx, cy);
    ctx.lineTo(cx + radius * Math.cos(theta(s.parentDir)), cy + radius * Math.sin(theta(s.parentDir)));
    ctx.stroke();
    ctx.setLineDash([]);
  }

  toBlob() {
    return new Promise((resolve) => this.canvas.toBlob(resolve, "image/png"));
  }
}

/** Many limb segments ({x1, y1, x2, y2}) in one stroke. */
function lines(ctx, v, segments) {
  strokeSegments(ctx, v, segments.map((s) => [s.x1, s.y1, s.x2, s.y2]));
}

function ring(ctx, x, y, r, colour) {
  ctx.strokeStyle = colour;
  ctx.lineWidth = 2.5;
  ctx.beginPath();
  ctx.arc(x, y, r, 0, 2 * Math.PI);
  ctx.stroke();
}

function square(ctx, x, y, h) {
  ctx.fillStyle = "#ffffff";
  ctx.strokeStyle = EDITOR.selected;
  ctx.lineWidth = 1.5;
  ctx.fillRect(x - h, y - h, 2 * h, 2 * h);
  ctx.strokeRect(x - h, y - h, 2 * h, 2 * h);
}

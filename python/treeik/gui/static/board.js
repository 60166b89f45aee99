// The board on a canvas, drawn as the original program did: obstacles red, the
// start point green, targets orange, the best individuals blue where infeasible
// and green where feasible (feasible drawn over infeasible); y grows downward.
// The canvas sizing, the board-to-pixel transform and the drawing of the board, its
// segments and points are exported too: the editor's board (editor-board.js) draws with them.

export const COLOURS = {
  obstacle: "#d62728",
  start: "#2ca02c",
  target: "#ff7f0e",
  infeasible: "#1f77b4",
  feasible: "#2ca02c",
  wall: "#d62728",
  noWall: "#a0a8b4",
  board: "#ffffff",
  surround: "#f7f8fa",
  grid: "#eef1f5",
  highlight: "#18202d",
  label: "#3b2a12",
};

/** The board's background colours from the page's theme (style.css: light, or dark by prefers-color-scheme). */
function themeColours() {
  const css = getComputedStyle(document.documentElement);
  for (const [key, name] of [["board", "--board-bg"], ["surround", "--board-surround"], ["grid", "--board-grid"], ["label", "--board-ink"]]) {
    const v = css.getPropertyValue(name).trim();
    if (v) COLOURS[key] = v;
  }
}

const PAD = 18; // CSS pixels around the board

/** Size `canvas` to its CSS box at the device pixel ratio: {cssW, cssH, dpr}. */
export function fitCanvas(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const r = canvas.getBoundingClientRect();
  const cssW = Math.max(1, r.width);
  const cssH = Math.max(1, r.height);
  canvas.width = Math.round(cssW * dpr);
  canvas.height = Math.round(cssH * dpr);
  return { cssW, cssH, dpr };
}

/**
 * Board-to-CSS-pixel transform: a `width` x `height` board fitted into a cssW x cssH canvas with `pad`
 * pixels around it (uniform scale, centred, y downward), then zoomed and panned; bx and by map back.
 */
export function boardView({ cssW, cssH }, width, height, pad, zoom = 1, panX = 0, panY = 0) {
  const fit = Math.min((cssW - 2 * pad) / width, (cssH - 2 * pad) / height);
  const s = Math.max(fit, 1e-9) * zoom;
  const ox = (cssW - s * width) / 2 + panX;
  const oy = (cssH - s * height) / 2 + panY;
  return { s, ox, oy, x: (v) => ox + v * s, y: (v) => oy + v * s, bx: (px) => (px - ox) / s, by: (py) => (py - oy) / s };
}

/** The surround over the whole canvas, then the board in white with grid lines every `step` (none for 0). */
export function drawGround(ctx, { cssW, cssH, dpr }, v, width, height, step) {
  themeColours();
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = COLOURS.surround;
  ctx.fillRect(0, 0, cssW, cssH);
  if (!v) return;
  ctx.fillStyle = COLOURS.board;
  ctx.fillRect(v.x(0), v.y(0), width * v.s, height * v.s);
  if (step > 0) {
    ctx.strokeStyle = COLOURS.grid;
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (let i = step; i < width - 1e-9; i += step) { ctx.moveTo(v.x(i), v.y(0)); ctx.lineTo(v.x(i), v.y(height)); }
    for (let j = step; j < height - 1e-9; j += step) { ctx.moveTo(v.x(0), v.y(j)); ctx.lineTo(v.x(width), v.y(j)); }
    ctx.stroke();
  }
}

/** Segments [x1, y1, x2, y2] (board units) in one stroke, with the current style. */
export function strokeSegments(ctx, v, segments) {
  if (segments.length === 0) return;
  ctx.beginPath();
  for (const [x1, y1, x2, y2] of segments) {
    ctx.moveTo(v.x(x1), v.y(y1));
    ctx.lineTo(v.x(x2), v.y(y2));
  }
  ctx.stroke();
}

/** An obstacle's line width at scale `s`. */
export const obstacleWidth = (s) => Math.max(2.5, Math.min(5, s * 0.05));

/** A filled circle of radius `r` (CSS pixels) at board point (x, y). */
export function dot(ctx, v, x, y, r, colour) {
  ctx.fillStyle = colour;
  ctx.beginPath();
  ctx.arc(v.x(x), v.y(y), r, 0, 2 * Math.PI);
  ctx.fill();
}

/** The distance from point (px, py) to the segment (ax, ay)-(bx, by). */
export function distToSegment(px, py, ax, ay, bx, by) {
  const dx = bx - ax, dy = by - ay;
  const len2 = dx * dx + dy * dy;
  let t = len2 > 0 ? ((px - ax) * dx + (py - ay) * dy) / len2 : 0;
  t = Math.max(0, Math.min(1, t));
  return Math.hypot(px - (ax + t * dx), py - (ay + t * dy));
}

export class Board {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.scenario = null;
    this.individuals = [];
    this.walls = true;
    this.highlight = null; // rank of the hovered or picked individual
    this.pinned = null;
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  resize() {
    Object.assign(this, fitCanvas(this.canvas));
    this.draw();
  }

  setScenario(scenario, walls) {
    this.scenario = scenario;
    this.walls = walls;
    this.individuals = [];
    this.highlight = this.pinned = null;
    this.draw();
  }

  setIndividuals(individuals) {
    this.individuals = individuals;
    if (this.pinned !== null && this.pinned >= individuals.length) this.pinned = null;
    this.draw();
  }

  /** Board-to-CSS-pixel transform: uniform scale, centred, y downward. */
  get view() {
    return boardView(this, this.scenario.width, this.scenario.height, PAD);
  }

  /** Drawing order: infeasible first, feasible on top; within each, worst first so the best lies on top. */
  order() {
    const inf = [], fea = [];
    for (const ind of this.individuals) (ind.feasible ? fea : inf).push(ind);
    return [...inf.reverse(), ...fea.reverse()];
  }

  draw() {
    const { ctx } = this;
    const sc = this.scenario;
    if (!sc) {
      drawGround(ctx, this, null);
      return;
    }
    const v = this.view;
    // board and a light unit grid
    drawGround(ctx, this, v, sc.width, sc.height, sc.width <= 60 && sc.height <= 60 && v.s >= 8 ? 1 : 0);
    ctx.strokeStyle = this.walls ? COLOURS.wall : COLOURS.noWall;
    ctx.lineWidth = 2;
    ctx.strokeRect(v.x(0), v.y(0), sc.width * v.s, sc.height * v.s);

    // limbs
    ctx.lineCap = "round";
    ctx.lineJoin = "round";
    const width = Math.max(1.5, Math.min(3, v.s * 0.03));
    const top = this.pinned ?? this.highlight;
    for (const ind of this.order()) {
      ctx.strokeStyle = ind.feasible ? COLOURS.feasible : COLOURS.infeasible;
      ctx.lineWidth = ind.rank === 0 ? width * 1.6 : width;
      strokeSegments(ctx, v, ind.segments);
    }
    if (top !== null && this.individuals[top]) {
      const ind = this.individuals[top];
      ctx.strokeStyle = COLOURS.highlight;
      ctx.lineWidth = width * 3;
      strokeSegments(ctx, v, ind.segments);
      ctx.strokeStyle = ind.feasible ? COLOURS.feasible : COLOURS.infeasible;
      ctx.lineWidth = width * 1.6;
      strokeSegments(ctx, v, ind.segments);
    }

    // obstacles over the limbs so they always show; then targets and the start point
    ctx.strokeStyle = COLOURS.obstacle;
    ctx.lineWidth = obstacleWidth(v.s);
    strokeSegments(ctx, v, sc.obstacles);
    const r = Math.max(4, Math.min(9, v.s * 0.09));
    for (const [tx, ty] of sc.targets) dot(ctx, v, tx, ty, r, COLOURS.target);
    dot(ctx, v, sc.start[0], sc.start[1], r * 1.2, COLOURS.start);
  }

  /** The topmost drawn individual within a few pixels of (cssX, cssY), or null. */
  hit(cssX, cssY) {
    if (!this.scenario || this.individuals.length === 0) return null;
    const v = this.view;
    const order = this.order();
    const tol = 6;
    for (let i = order.length - 1; i >= 0; i--) {
      for (const [x1, y1, x2, y2] of order[i].segments) {
        if (distToSegment(cssX, cssY, v.x(x1), v.y(y1), v.x(x2), v.y(y2)) <= tol) return order[i];
      }
    }
    return null;
  }

  /** The board as a PNG blob. */
  toBlob() {
    return new Promise((resolve) => this.canvas.toBlob(resolve, "image/png"));
  }
}

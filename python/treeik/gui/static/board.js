// The board on a canvas, drawn as the original program did: obstacles red, the
// start point green, targets orange, the best individuals blue where infeasible
// and green where feasible (feasible drawn over infeasible); y grows downward.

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
};

const PAD = 18; // CSS pixels around the board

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
    const dpr = window.devicePixelRatio || 1;
    const r = this.canvas.getBoundingClientRect();
    this.cssW = Math.max(1, r.width);
    this.cssH = Math.max(1, r.height);
    this.canvas.width = Math.round(this.cssW * dpr);
    this.canvas.height = Math.round(this.cssH * dpr);
    this.dpr = dpr;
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
    const sc = this.scenario;
    const s = Math.min((this.cssW - 2 * PAD) / sc.width, (this.cssH - 2 * PAD) / sc.height);
    const ox = (this.cssW - s * sc.width) / 2;
    const oy = (this.cssH - s * sc.height) / 2;
    return { s, ox, oy, x: (v) => ox + v * s, y: (v) => oy + v * s };
  }

  /** Drawing order: infeasible first, feasible on top; within each, worst first so the best lies on top. */
  order() {
    const inf = [], fea = [];
    for (const ind of this.individuals) (ind.feasible ? fea : inf).push(ind);
    return [...inf.reverse(), ...fea.reverse()];
  }

  draw() {
    const { ctx } = this;
    ctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    ctx.fillStyle = COLOURS.surround;
    ctx.fillRect(0, 0, this.cssW, this.cssH);
    if (!this.scenario) return;
    const sc = this.scenario;
    const v = this.view;
    // board and a light unit grid
    ctx.fillStyle = COLOURS.board;
    ctx.fillRect(v.x(0), v.y(0), sc.width * v.s, sc.height * v.s);
    if (sc.width <= 60 && sc.height <= 60 && v.s >= 8) {
      ctx.strokeStyle = COLOURS.grid;
      ctx.lineWidth = 1;
      ctx.beginPath();
      for (let i = 1; i < sc.width; i++) { ctx.moveTo(v.x(i), v.y(0)); ctx.lineTo(v.x(i), v.y(sc.height)); }
      for (let j = 1; j < sc.height; j++) { ctx.moveTo(v.x(0), v.y(j)); ctx.lineTo(v.x(sc.width), v.y(j)); }
      ctx.stroke();
    }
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
      this.strokeLimb(ind, v);
    }
    if (top !== null && this.individuals[top]) {
      const ind = this.individuals[top];
      ctx.strokeStyle = COLOURS.highlight;
      ctx.lineWidth = width * 3;
      this.strokeLimb(ind, v);
      ctx.strokeStyle = ind.feasible ? COLOURS.feasible : COLOURS.infeasible;
      ctx.lineWidth = width * 1.6;
      this.strokeLimb(ind, v);
    }

    // obstacles over the limbs so they always show; then targets and the start point
    ctx.strokeStyle = COLOURS.obstacle;
    ctx.lineWidth = Math.max(2.5, Math.min(5, v.s * 0.05));
    ctx.beginPath();
    for (const [x1, y1, x2, y2] of sc.obstacles) {
      ctx.moveTo(v.x(x1), v.y(y1));
      ctx.lineTo(v.x(x2), v.y(y2));
    }
    ctx.stroke();
    const r = Math.max(4, Math.min(9, v.s * 0.09));
    ctx.fillStyle = COLOURS.target;
    for (const [tx, ty] of sc.targets) {
      ctx.beginPath();
      ctx.arc(v.x(tx), v.y(ty), r, 0, 2 * Math.PI);
      ctx.fill();
    }
    ctx.fillStyle = COLOURS.start;
    ctx.beginPath();
    ctx.arc(v.x(sc.start[0]), v.y(sc.start[1]), r * 1.2, 0, 2 * Math.PI);
    ctx.fill();
  }

  strokeLimb(ind, v) {
    const { ctx } = this;
    ctx.beginPath();
    for (const [x1, y1, x2, y2] of ind.segments) {
      ctx.moveTo(v.x(x1), v.y(y1));
      ctx.lineTo(v.x(x2), v.y(y2));
    }
    ctx.stroke();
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

function distToSegment(px, py, ax, ay, bx, by) {
  const dx = bx - ax, dy = by - ay;
  const len2 = dx * dx + dy * dy;
  let t = len2 > 0 ? ((px - ax) * dx + (py - ay) * dy) / len2 : 0;
  t = Math.max(0, Math.min(1, t));
  return Math.hypot(px - (ax + t * dx), py - (ay + t * dy));
}

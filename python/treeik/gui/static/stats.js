// The statistics table, coloured as in the original window: green when a figure
// improved since the previous frame, orange when unchanged, red when worse.

// +1: larger is better, -1: smaller is better, 0: not coloured.
const FIGURES = {
  generation: { better: 0, fmt: (v) => String(v) },
  best_score: { better: -1, fmt: num },
  best_violations: { better: -1, fmt: (v) => String(v) },
  best_feasible_score: { better: -1, fmt: num },
  mean_score: { better: -1, fmt: num },
  mean_violations: { better: -1, fmt: num },
  var_score: { better: -1, fmt: num },
  var_violations: { better: -1, fmt: num },
  originality: { better: +1, fmt: (v) => (100 * v).toFixed(1) + " %" },
  diversity: { better: +1, fmt: (v) => num(v) },
  evaluations: { better: 0, fmt: (v) => Number(v).toLocaleString("en-US") },
};

export function num(v) {
  if (v === null || v === undefined) return "–";
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1e5 || a < 1e-3) return v.toExponential(3);
  return v.toPrecision(5).replace(/(\.\d*?[1-9])0+$/, "$1").replace(/\.0+$/, "");
}

/** Compare a figure with its previous value: "better" | "same" | "worse" | "". */
export function trend(name, prev, next) {
  const spec = FIGURES[name];
  if (!spec || spec.better === 0 || prev === undefined) return "";
  if (prev === next) return "same";
  if (prev === null) return "better"; // e.g. a first feasible individual
  if (next === null) return "worse";
  return (next - prev) * spec.better > 0 ? "better" : "worse";
}

export class StatsTable {
  constructor(root) {
    this.cells = {};
    for (const name of Object.keys(FIGURES)) this.cells[name] = root.querySelector(`#stat-${name}`);
    this.previous = null;
  }

  reset() {
    this.previous = null;
    for (const cell of Object.values(this.cells)) {
      cell.textContent = "–";
      cell.className = "";
    }
  }

  /** Show one Statistics record (the last of a frame). */
  show(stat) {
    for (const [name, spec] of Object.entries(FIGURES)) {
      const cell = this.cells[name];
      if (!cell || !(name in stat)) continue;
      const v = stat[name];
      cell.textContent = v === null ? "–" : spec.fmt(v);
      cell.className = this.previous ? trend(name, this.previous[name], v) : "";
    }
    this.previous = stat;
  }
}

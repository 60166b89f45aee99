// The workbench's charts (plotly.js from the plotly Python package): the look every chart shares
// (layout, line traces, configuration), ChartPair for a view's two charts, and the Run view's
// score and originality/diversity charts (Track mode's are in track-charts.js).
// Data arrives with Plotly.extendTraces; layout.uirevision keeps the user's zoom.

const FONT = { family: "system-ui, -apple-system, Segoe UI, Roboto, sans-serif", size: 11, color: "#3a4453" };
const MAX_POINTS = 200000; // points kept per trace in the browser
const CONFIG = { displaylogo: false, responsive: true, modeBarButtonsToRemove: ["select2d", "lasso2d"] };
const GRID = "#eef1f5";

/** A chart's layout: x axis `xtitle`, y axis `ytitle` with the `yaxis` settings on top (a second axis: the caller's). */
export function chartLayout(revision, xtitle, ytitle, yaxis = {}) {
  return {
    uirevision: revision,
    margin: { l: 56, r: 56, t: 10, b: 36 },
    font: FONT,
    paper_bgcolor: "#ffffff",
    plot_bgcolor: "#ffffff",
    showlegend: true,
    legend: { orientation: "h", x: 0, y: 1.12, font: { size: 11 } },
    xaxis: { title: { text: xtitle }, gridcolor: GRID, zeroline: false, rangemode: "tozero" },
    yaxis: { title: { text: ytitle }, gridcolor: GRID, ...yaxis },
  };
}

/** An empty line trace; `yaxis` puts it on another axis, the rest (dash, shape) styles its line. */
export function trace(name, color, { yaxis, ...line } = {}) {
  const t = { x: [], y: [], name, type: "scatter", mode: "lines", line: { color, width: 2, ...line }, connectgaps: false };
  if (yaxis) t.yaxis = yaxis;
  return t;
}

/** Two charts that start empty together and grow by appended points. */
export class ChartPair {
  constructor(first, second) {
    this.divs = [first, second];
    this.revision = 0;
    this.ready = false;
  }

  get plotly() {
    return window.Plotly;
  }

  /** Draw both charts empty ([traces, layout] each, from `make(revision)`); nothing without plotly.js. */
  start(make) {
    if (!this.plotly) return;
    this.revision += 1;
    make(this.revision).forEach(([traces, layout], i) => this.plotly.react(this.divs[i], traces, layout, CONFIG));
    this.ready = true;
  }

  /** Append points at `x` to every trace of chart `i`: `ys[k]` to trace k. */
  append(i, x, ys) {
    this.plotly.extendTraces(this.divs[i], { x: ys.map(() => x), y: ys }, ys.map((_, k) => k), MAX_POINTS);
  }

  resize() {
    if (!this.ready) return;
    for (const div of this.divs) this.plotly.Plots.resize(div);
  }
}

export class Charts extends ChartPair {
  constructor(scoreDiv, diversityDiv) {
    super(scoreDiv, diversityDiv);
    this.log = false;
  }

  /** Start empty charts for a new run. */
  reset() {
    this.start((revision) => {
      const diversity = chartLayout(revision, "generation", "originality", { range: [0, 1.05], tickformat: ".0%" });
      diversity.yaxis2 = { title: { text: "diversity (circular spread, 0..1)" }, overlaying: "y", side: "right", rangemode: "tozero", showgrid: false };
      return [
        [
          [trace("best", "#1f77b4"), trace("best feasible", "#2ca02c"), trace("mean", "#8a94a6", { dash: "dot" })],
          chartLayout(revision, "generation", "score", { type: this.log ? "log" : "linear" }),
        ],
        [[trace("originality", "#ff7f0e"), trace("diversity", "#9467bd", { yaxis: "y2" })], diversity],
      ];
    });
  }

  /** Append a frame's statistics records. */
  extend(stats) {
    if (!this.ready || stats.length === 0) return;
    const g = stats.map((s) => s.generation);
    this.append(0, g, [stats.map((s) => s.best_score), stats.map((s) => s.best_feasible_score), stats.map((s) => s.mean_score)]);
    this.append(1, g, [stats.map((s) => s.originality), stats.map((s) => s.diversity)]);
  }

  setLog(on) {
    this.log = on;
    if (this.ready) this.plotly.relayout(this.divs[0], { "yaxis.type": on ? "log" : "linear", "yaxis.autorange": true });
  }
}

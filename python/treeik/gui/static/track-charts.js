// Track mode's charts (plotly.js, as charts.js): the tracking error per frame (largest leaf
// distance, log scale) and the feasibility per frame (violations, and the share of feasible frames).

const FONT = { family: "system-ui, -apple-system, Segoe UI, Roboto, sans-serif", size: 11, color: "#3a4453" };
const MAX_POINTS = 200000;
//: Errors below this are drawn at it (a log axis has no zero; exact frames sit around 1e-10).
export const ERROR_FLOOR = 1e-12;

function layout(revision, ytitle) {
  return {
    uirevision: revision,
    margin: { l: 56, r: 56, t: 10, b: 36 },
    font: FONT,
    paper_bgcolor: "#ffffff",
    plot_bgcolor: "#ffffff",
    showlegend: true,
    legend: { orientation: "h", x: 0, y: 1.12, font: { size: 11 } },
    xaxis: { title: { text: "frame" }, gridcolor: "#eef1f5", zeroline: false, rangemode: "tozero" },
    yaxis: { title: { text: ytitle }, gridcolor: "#eef1f5" },
  };
}

export class TrackCharts {
  constructor(errorDiv, feasibleDiv) {
    this.errorDiv = errorDiv;
    this.feasibleDiv = feasibleDiv;
    this.revision = 0;
    this.ready = false;
    this.feasible = 0;
    this.count = 0;
    this.config = { displaylogo: false, responsive: true, modeBarButtonsToRemove: ["select2d", "lasso2d"] };
  }

  get plotly() {
    return window.Plotly;
  }

  reset() {
    if (!this.plotly) return;
    this.revision += 1;
    this.feasible = 0;
    this.count = 0;
    const line = (name, color, extra = {}) => ({
      x: [], y: [], name, type: "scatter", mode: "lines", line: { color, width: 2 }, ...extra,
    });
    const el = layout(this.revision, "largest leaf distance");
    el.yaxis.type = "log";
    this.plotly.react(this.errorDiv, [line("tracking error", "#1f77b4")], el, this.config);
    const fl = layout(this.revision, "violations");
    fl.yaxis.rangemode = "tozero";
    fl.yaxis2 = { title: { text: "feasible frames so far" }, overlaying: "y", side: "right", range: [0, 1.05], tickformat: ".0%", showgrid: false };
    this.plotly.react(
      this.feasibleDiv,
      [line("violations", "#d62728", { line: { color: "#d62728", width: 2, shape: "hv" } }), line("feasible share", "#2ca02c", { yaxis: "y2" })],
      fl,
      this.config,
    );
    this.ready = true;
  }

  /** Append frames (track_frame messages). */
  extend(frames) {
    if (!this.ready || frames.length === 0) return;
    const x = frames.map((f) => f.frame);
    const share = frames.map((f) => {
      this.count += 1;
      if (f.feasible) this.feasible += 1;
      return this.feasible / this.count;
    });
    this.plotly.extendTraces(
      this.errorDiv,
      { x: [x], y: [frames.map((f) => Math.max(ERROR_FLOOR, f.max_distance ?? ERROR_FLOOR))] },
      [0],
      MAX_POINTS,
    );
    this.plotly.extendTraces(this.feasibleDiv, { x: [x, x], y: [frames.map((f) => f.violations), share] }, [0, 1], MAX_POINTS);
  }

  resize() {
    if (!this.ready) return;
    this.plotly.Plots.resize(this.errorDiv);
    this.plotly.Plots.resize(this.feasibleDiv);
  }
}

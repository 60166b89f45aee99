// Score and originality/diversity charts (plotly.js from the plotly Python package).
// Data arrives with Plotly.extendTraces; layout.uirevision keeps the user's zoom.

const FONT = { family: "system-ui, -apple-system, Segoe UI, Roboto, sans-serif", size: 11, color: "#3a4453" };
const MAX_POINTS = 200000; // points kept per trace in the browser

function baseLayout(revision) {
  return {
    uirevision: revision,
    margin: { l: 56, r: 56, t: 10, b: 36 },
    font: FONT,
    paper_bgcolor: "#ffffff",
    plot_bgcolor: "#ffffff",
    showlegend: true,
    legend: { orientation: "h", x: 0, y: 1.12, font: { size: 11 } },
    xaxis: { title: { text: "generation" }, gridcolor: "#eef1f5", zeroline: false, rangemode: "tozero" },
  };
}

export class Charts {
  constructor(scoreDiv, diversityDiv) {
    this.scoreDiv = scoreDiv;
    this.diversityDiv = diversityDiv;
    this.revision = 0;
    this.log = false;
    this.ready = false;
    this.config = { displaylogo: false, responsive: true, modeBarButtonsToRemove: ["select2d", "lasso2d"] };
  }

  get plotly() {
    return window.Plotly;
  }

  /** Start empty charts for a new run. */
  reset() {
    if (!this.plotly) return;
    this.revision += 1;
    const line = (name, color, dash) => ({
      x: [], y: [], name, type: "scatter", mode: "lines", line: { color, width: 2, dash }, connectgaps: false,
    });
    const scoreLayout = baseLayout(this.revision);
    scoreLayout.yaxis = { title: { text: "score" }, type: this.log ? "log" : "linear", gridcolor: "#eef1f5" };
    this.plotly.react(
      this.scoreDiv,
      [line("best", "#1f77b4"), line("best feasible", "#2ca02c"), line("mean", "#8a94a6", "dot")],
      scoreLayout,
      this.config,
    );
    const divLayout = baseLayout(this.revision);
    divLayout.yaxis = { title: { text: "originality" }, range: [0, 1.05], gridcolor: "#eef1f5", tickformat: ".0%" };
    divLayout.yaxis2 = { title: { text: "diversity (circular spread, 0..1)" }, overlaying: "y", side: "right", rangemode: "tozero", showgrid: false };
    const div2 = line("diversity", "#9467bd");
    div2.yaxis = "y2";
    this.plotly.react(this.diversityDiv, [line("originality", "#ff7f0e"), div2], divLayout, this.config);
    this.ready = true;
  }

  /** Append a frame's statistics records. */
  extend(stats) {
    if (!this.ready || stats.length === 0) return;
    const g = stats.map((s) => s.generation);
    this.plotly.extendTraces(
      this.scoreDiv,
      {
        x: [g, g, g],
        y: [
          stats.map((s) => s.best_score),
          stats.map((s) => s.best_feasible_score),
          stats.map((s) => s.mean_score),
        ],
      },
      [0, 1, 2],
      MAX_POINTS,
    );
    this.plotly.extendTraces(
      this.diversityDiv,
      { x: [g, g], y: [stats.map((s) => s.originality), stats.map((s) => s.diversity)] },
      [0, 1],
      MAX_POINTS,
    );
  }

  setLog(on) {
    this.log = on;
    if (this.ready) this.plotly.relayout(this.scoreDiv, { "yaxis.type": on ? "log" : "linear", "yaxis.autorange": true });
  }
}

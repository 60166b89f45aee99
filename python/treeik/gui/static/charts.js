// The workbench's charts (plotly.js from the plotly Python package): the look every chart shares
// (layout, line traces, configuration), ChartPair for a view's two charts, and the Run view's
// score and originality/diversity charts (Track mode's are in track-charts.js).
// Data arrives with Plotly.extendTraces; layout.uirevision keeps the user's zoom. A local tool: no
// cloud or share button, and the toolbars stay out of the tab order (the checkboxes beside the charts
// and the exports are the keyboard's way).

const MAX_POINTS = 200000; // points kept per trace in the browser
//: Scores below this (an exact pose scores 0) are drawn at it on a log axis, which has no zero.
export const SCORE_FLOOR = 1e-12;
const CONFIG = {
  displaylogo: false,
  responsive: true,
  showSendToCloud: false,
  showEditInChartStudio: false,
  showLink: false,
  modeBarButtonsToRemove: ["select2d", "lasso2d", "sendChartToCloud", "editInChartStudio"],
};

/** The page's colours (style.css's variables: light or dark). */
function theme() {
  const css = getComputedStyle(document.documentElement);
  const v = (name, fallback) => css.getPropertyValue(name).trim() || fallback;
  return { card: v("--card", "#ffffff"), ink: v("--ink", "#1d2430"), grid: v("--line-soft", "#eef1f5") };
}

/** Readable ticks: 1e-4 as 10⁻⁴ (not "100µ"); on a log axis one label per decade, no repeated 2 and 5. */
function ticks(yaxis) {
  return yaxis.type === "log" ? { exponentformat: "power", minorloglabels: "none", ...yaxis } : { exponentformat: "power", ...yaxis };
}

/** A chart's layout: x axis `xtitle`, y axis `ytitle` with the `yaxis` settings on top (a second axis: the caller's). */
export function chartLayout(revision, xtitle, ytitle, yaxis = {}) {
  const t = theme();
  return {
    uirevision: revision,
    margin: { l: 56, r: 56, t: 10, b: 36 },
    font: { family: "system-ui, -apple-system, Segoe UI, Roboto, sans-serif", size: 11, color: t.ink },
    paper_bgcolor: t.card,
    plot_bgcolor: t.card,
    showlegend: true,
    legend: { orientation: "h", x: 0, y: 1.12, font: { size: 11 } },
    xaxis: { title: { text: xtitle }, gridcolor: t.grid, zeroline: false, rangemode: "tozero" },
    yaxis: { title: { text: ytitle }, gridcolor: t.grid, ...ticks(yaxis) },
  };
}

/** Keep a chart's toolbar buttons out of the tab order (they are redrawn with the chart). */
function untab(div) {
  for (const b of div.querySelectorAll(".modebar-btn")) b.tabIndex = -1;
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
    make(this.revision).forEach(([traces, layout], i) => {
      const div = this.divs[i];
      this.plotly.react(div, traces, layout, CONFIG);
      untab(div);
      if (!div.dataset.untabbed) {
        div.dataset.untabbed = "1";
        new MutationObserver(() => untab(div)).observe(div, { childList: true, subtree: true });
      }
    });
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

/** The log scale's value of a score: at least SCORE_FLOOR (null, no feasible pose yet, stays a gap). */
const floored = (v) => (v === null || v === undefined ? null : Math.max(SCORE_FLOOR, v));

export class Charts extends ChartPair {
  constructor(scoreDiv, diversityDiv, floorNote = null) {
    super(scoreDiv, diversityDiv);
    this.log = false;
    this.floorNote = floorNote; // says that exact scores sit at the floor, when some do
    this.scores = { g: [], best: [], feasible: [], mean: [] }; // as received, for a switch of scale
  }

  /** Start empty charts for a new run. */
  reset() {
    this.scores = { g: [], best: [], feasible: [], mean: [] };
    this.redraw();
  }

  /** Draw both charts anew from the scores kept (the diversity chart starts empty only on reset). */
  redraw(keepDiversity = false) {
    const old = keepDiversity && this.ready ? this.divs[1].data : null;
    this.start((revision) => {
      const diversity = chartLayout(revision, "generation", "originality", { range: [0, 1.05], tickformat: ".0%" });
      diversity.yaxis2 = { title: { text: "diversity (circular spread, 0..1)" }, overlaying: "y", side: "right", rangemode: "tozero", showgrid: false };
      const sc = this.scores;
      const f = this.log ? floored : (v) => v;
      const score = [trace("best", "#1f77b4"), trace("best feasible", "#2ca02c"), trace("mean", "#8a94a6", { dash: "dot" })];
      [sc.best, sc.feasible, sc.mean].forEach((ys, k) => {
        score[k].x = sc.g.slice();
        score[k].y = ys.map(f);
      });
      const layout = chartLayout(revision, "generation", "score", { type: this.log ? "log" : "linear" });
      const div = old || [trace("originality", "#ff7f0e"), trace("diversity", "#9467bd", { yaxis: "y2" })];
      return [[score, layout], [div, diversity]];
    });
    this.markFloor();
  }

  /** On the log scale, a dashed line and a note where exact scores (0) are drawn. */
  markFloor() {
    const sc = this.scores;
    const hit = this.log && [sc.best, sc.feasible, sc.mean].some((ys) => ys.some((v) => v !== null && v <= SCORE_FLOOR));
    if (this.floorNote) {
      this.floorNote.hidden = !hit;
      this.floorNote.textContent = hit ? "Log scale: exact poses (score 0) are drawn on the dashed line at 10⁻¹²." : "";
    }
    if (!this.ready || hit === this.floorShown) return;
    this.floorShown = hit;
    const y = Math.log10(SCORE_FLOOR); // a log axis places shapes and annotations by the exponent
    this.plotly.relayout(this.divs[0], {
      shapes: hit ? [{ type: "line", xref: "paper", x0: 0, x1: 1, yref: "y", y0: y, y1: y, line: { dash: "dash", width: 1, color: "#8a94a6" } }] : [],
      annotations: hit
        ? [{ xref: "paper", x: 1, xanchor: "right", yref: "y", y, yanchor: "bottom", text: "exact (score 0)", showarrow: false, font: { size: 10 } }]
        : [],
    });
  }

  /** Append a frame's statistics records. */
  extend(stats) {
    if (!this.ready || stats.length === 0) return;
    const g = stats.map((s) => s.generation);
    const cols = [stats.map((s) => s.best_score), stats.map((s) => s.best_feasible_score), stats.map((s) => s.mean_score)];
    const sc = this.scores;
    sc.g.push(...g);
    sc.best.push(...cols[0]);
    sc.feasible.push(...cols[1]);
    sc.mean.push(...cols[2]);
    if (sc.g.length > MAX_POINTS) for (const k of Object.keys(sc)) sc[k].splice(0, sc[k].length - MAX_POINTS);
    this.append(0, g, this.log ? cols.map((ys) => ys.map(floored)) : cols);
    this.append(1, g, [stats.map((s) => s.originality), stats.map((s) => s.diversity)]);
    if (this.log && !this.floorShown) this.markFloor();
  }

  setLog(on) {
    this.log = on;
    this.floorShown = undefined;
    if (this.ready) this.redraw(true);
  }
}

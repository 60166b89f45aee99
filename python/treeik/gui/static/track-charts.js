// Track mode's charts (the look and ChartPair from charts.js): the tracking error per frame (largest
// leaf distance, log scale), the feasibility per frame (violations, and the share of feasible frames),
// and the motion's continuity per frame: the largest joint step (degrees) against the step limit, with
// swept crossings (a move from the previous frame that meets an obstacle) and forced transitions
// (frames on a planned change of configuration) marked.

import { ChartPair, chartLayout, trace } from "./charts.js";

//: Errors below this are drawn at it (a log axis has no zero; exact frames sit around 1e-10).
export const ERROR_FLOOR = 1e-12;
const MAX_POINTS = 200000; // points kept per trace, as charts.js

/** A trace of markers only. */
function markers(name, color, symbol) {
  return { x: [], y: [], name, type: "scatter", mode: "markers", marker: { color, symbol, size: 9, line: { width: 1.5, color } } };
}

export class TrackCharts extends ChartPair {
  constructor(errorDiv, feasibleDiv, stepDiv) {
    super(errorDiv, feasibleDiv);
    this.divs.push(stepDiv);
    this.feasible = 0;
    this.count = 0;
    this.maxStep = 10;
    this.marked = { swept: 0, transition: 0 };
  }

  /** Empty charts for a new tracker whose steps are limited to `maxStep` degrees a frame. */
  reset(maxStep = 10) {
    this.feasible = 0;
    this.count = 0;
    this.maxStep = maxStep;
    this.marked = { swept: 0, transition: 0 };
    this.start((revision) => {
      const feasible = chartLayout(revision, "frame", "violations", { rangemode: "tozero" });
      feasible.yaxis2 = { title: { text: "feasible frames so far" }, overlaying: "y", side: "right", range: [0, 1.05], tickformat: ".0%", showgrid: false };
      return [
        [[trace("tracking error", "#1f77b4")], chartLayout(revision, "frame", "largest leaf distance", { type: "log" })],
        [[trace("violations", "#d62728", { shape: "hv" }), trace("feasible share", "#2ca02c", { yaxis: "y2" })], feasible],
        [
          [
            trace("largest joint step", "#1f77b4"),
            trace("step limit", "#8a94a6", { dash: "dash", shape: "hv" }),
            markers("swept crossing", "#d62728", "x"),
            markers("forced transition", "#9467bd", "diamond-open"),
          ],
          chartLayout(revision, "frame", "degrees", { rangemode: "tozero" }),
        ],
      ];
    });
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
    this.append(0, x, [frames.map((f) => Math.max(ERROR_FLOOR, f.max_distance ?? ERROR_FLOOR))]);
    this.append(1, x, [frames.map((f) => f.violations), share]);
    const steps = frames.map((f) => f.step ?? 0);
    this.append(2, x, [steps, frames.map(() => this.maxStep)]);
    const swept = frames.filter((f) => f.swept === false);
    const moving = frames.filter((f) => f.transition === true);
    const marks = [[2, swept], [3, moving]].filter(([, fs]) => fs.length > 0);
    if (marks.length > 0) {
      this.plotly.extendTraces(
        this.divs[2],
        { x: marks.map(([, fs]) => fs.map((f) => f.frame)), y: marks.map(([, fs]) => fs.map((f) => f.step ?? 0)) },
        marks.map(([i]) => i),
        MAX_POINTS,
      );
    }
    this.marked.swept += swept.length;
    this.marked.transition += moving.length;
  }
}

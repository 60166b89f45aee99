// Track mode's charts (the look and ChartPair from charts.js): the tracking error per frame (largest
// leaf distance, log scale) and the feasibility per frame (violations, and the share of feasible frames).

import { ChartPair, chartLayout, trace } from "./charts.js";

//: Errors below this are drawn at it (a log axis has no zero; exact frames sit around 1e-10).
export const ERROR_FLOOR = 1e-12;

export class TrackCharts extends ChartPair {
  constructor(errorDiv, feasibleDiv) {
    super(errorDiv, feasibleDiv);
    this.feasible = 0;
    this.count = 0;
  }

  reset() {
    this.feasible = 0;
    this.count = 0;
    this.start((revision) => {
      const feasible = chartLayout(revision, "frame", "violations", { rangemode: "tozero" });
      feasible.yaxis2 = { title: { text: "feasible frames so far" }, overlaying: "y", side: "right", range: [0, 1.05], tickformat: ".0%", showgrid: false };
      return [
        [[trace("tracking error", "#1f77b4")], chartLayout(revision, "frame", "largest leaf distance", { type: "log" })],
        [[trace("violations", "#d62728", { shape: "hv" }), trace("feasible share", "#2ca02c", { yaxis: "y2" })], feasible],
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
  }
}

// Run mode's progress line: "generation N of M", the time per generation and the time left.

import { $, duration } from "./page.js";

/** "generation N of M", the time per generation and the time left, while an Evolve runs. */
export function showProgress(app) {
  const p = app.progress;
  const box = $("progress");
  if (!p || app.loading !== null) {
    box.hidden = true;
    return;
  }
  box.hidden = false;
  const total = p.end - p.g0;
  const done = Math.max(0, Math.min(total, app.generation - p.g0));
  const bar = $("progress-bar");
  bar.max = Math.max(1, total);
  bar.value = done;
  const fmt = (n) => n.toLocaleString("en-US");
  let text = `generation ${fmt(done)} of ${fmt(total)}`;
  if (p.finished !== undefined) {
    text = `Last Evolve: ${fmt(done)} of ${fmt(total)} generations in ${duration(p.finished)}` + (p.why ? ` (${p.why})` : "");
  } else if (app.runState === "paused") {
    text += " · paused";
  } else if (done > 0 && p.seen) {
    const each = (p.seen - p.t0) / 1000 / done; // the mean pace of this Evolve so far
    text += ` · ${duration(each)} per generation · about ${duration(each * Math.max(0, p.end - app.generation))} left`;
  } else {
    text += ` · ${duration((performance.now() - p.t0) / 1000)} in the first generation…`;
  }
  $("progress-text").textContent = text;
  bar.setAttribute("aria-valuetext", text);
}

/** Refresh the progress line twice a second, so a generation that takes seconds still shows that time passes. */
export function tickProgress(app) {
  setInterval(() => {
    if (app.progress && app.progress.finished === undefined && app.runState === "running") showProgress(app);
  }, 500);
}

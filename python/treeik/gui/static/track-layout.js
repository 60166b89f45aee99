// Track mode's page structure (docs/gui.md): the HTML of its left column, its side card, its charts
// and its time slider, and the helper that makes an element of it. Used by track.js.

export const LEFT = `
<section class="card" aria-labelledby="track-h-motion">
  <h2 id="track-h-motion">Track</h2>
  <label class="field wide"><span>Motion</span><select id="track-motion" aria-label="Motion"></select></label>
  <label class="field wide"><span>Scenario</span><select id="track-scenario" aria-label="Track scenario"></select></label>
  <ul id="track-motion-list" class="track-motions" aria-label="Bundled motions"></ul>
  <div class="grid">
    <label class="field"><span>Planner</span><select id="track-planner" aria-label="Planner"></select></label>
    <label class="field"><span>Seed</span><input type="text" id="track-seed" inputmode="numeric" placeholder="random" autocomplete="off"></label>
    <label class="field"><span>Budget per frame</span><input type="number" id="track-budget" min="1" step="any" value="100"></label>
    <label class="field"><span>Budget unit</span>
      <select id="track-budget-unit" aria-label="Budget unit"><option value="evals">evaluations</option><option value="ms">milliseconds</option></select>
    </label>
    <label class="field"><span>Frames per second</span><input type="number" id="track-fps" step="any" value="30"></label>
    <label class="field"><span>Joint speed (°/s)</span><input type="number" id="track-speed" step="any" placeholder="none: 10° a frame" aria-label="Max joint speed"></label>
  </div>
  <div class="row"><button id="track-load" class="primary" disabled>Load</button></div>
  <div id="track-info" class="hint"></div>
</section>
<section class="card" aria-labelledby="track-h-play">
  <h2 id="track-h-play">Play</h2>
  <div class="row">
    <label class="field compact"><span>Frames per Play</span><input type="number" id="track-frames" min="1" step="1"></label>
  </div>
  <div class="row buttons">
    <button id="track-play" class="primary" disabled>Play</button>
    <button id="track-pause" disabled>Pause</button>
  </div>
  <div class="row buttons"><button id="track-release" disabled>Release dragged points</button></div>
  <p class="hint">Drag a target (orange) or the start point (green) on the board: the limb follows, obstacles respected,
    never turning a joint faster than its limit. Keyboard: focus the board, <kbd>n</kbd>/<kbd>p</kbd> select a point,
    arrow keys move it (<kbd>Shift</kbd>: ten times as far), <kbd>Esc</kbd> deselects.
    Dragged points are ringed (pinned) until <b>Release</b> gives them back to the motion.</p>
</section>
<section class="card" aria-labelledby="track-h-export">
  <h2 id="track-h-export">Export</h2>
  <div class="row wrap">
    <button data-track-export="frames-jsonl" disabled>Frames JSONL</button>
    <button data-track-export="animation-svg" disabled>Animation SVG</button>
  </div>
</section>`;

export const SIDE = `
<h2>Frame</h2>
<table class="stats" id="track-stats"><tbody>
  <tr><th>Frame</th><td id="track-stat-frame">–</td></tr>
  <tr><th>Time (s)</th><td id="track-stat-time">–</td></tr>
  <tr><th>Tracking error</th><td id="track-stat-error">–</td></tr>
  <tr><th>Score</th><td id="track-stat-score">–</td></tr>
  <tr><th>Violations</th><td id="track-stat-violations">–</td></tr>
  <tr><th>Evaluations</th><td id="track-stat-evaluations">–</td></tr>
  <tr><th>Milliseconds</th><td id="track-stat-ms">–</td></tr>
  <tr><th>Largest joint step (°)</th><td id="track-stat-step">–</td></tr>
  <tr><th>Swept test</th><td id="track-stat-swept">–</td></tr>
  <tr><th>Transition</th><td id="track-stat-transition">–</td></tr>
</tbody></table>
<h2 class="track-sub">All frames</h2>
<table class="stats"><tbody>
  <tr><th>Frames</th><td id="track-sum-frames">–</td></tr>
  <tr><th>Mean error</th><td id="track-sum-mean">–</td></tr>
  <tr><th>Feasible</th><td id="track-sum-feasible">–</td></tr>
  <tr><th>Exact (≤ 1e-6)</th><td id="track-sum-exact">–</td></tr>
  <tr><th>Largest step (°)</th><td id="track-sum-step">–</td></tr>
  <tr><th>Swept crossings</th><td id="track-sum-swept">–</td></tr>
  <tr><th>Transition frames</th><td id="track-sum-transition">–</td></tr>
  <tr><th>Drag updates / s</th><td id="track-rate">–</td></tr>
</tbody></table>`;

export const CHARTS = `
<div class="card chart-card">
  <div class="card-head"><h2>Tracking error per frame</h2></div>
  <div id="track-chart-error" class="chart"></div>
</div>
<div class="card chart-card">
  <div class="card-head"><h2>Feasibility per frame</h2></div>
  <div id="track-chart-feasible" class="chart"></div>
</div>
<div class="card chart-card track-wide">
  <div class="card-head"><h2>Largest joint step per frame</h2></div>
  <div id="track-chart-step" class="chart"></div>
</div>`;

export const TIME = `
<span>Time</span>
<input type="range" id="track-time" min="0" max="0" value="0" disabled aria-label="Track time">
<output id="track-time-label">–</output>
<button id="track-live" class="link" disabled>live</button>`;

/** A new `tag` element of class `className` holding `html`. */
export function part(tag, className, html = "") {
  const el = document.createElement(tag);
  el.className = className;
  el.innerHTML = html;
  return el;
}

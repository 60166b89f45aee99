// The workbench's Track mode (docs/gui.md): a tracker follows a bundled motion frame by frame,
// or the target (or start point) the mouse or the arrow keys move on the board; the motion's path
// and the pinned points drawn; per-frame tracking-error, feasibility and joint-step charts; a time
// slider over the frames kept; frames JSONL and animation exports. The tracking fields' bounds are
// the tracking parameter table's rows (the server's `limits.params`).
//
// Dragging sends `track_drag` with at most one message in flight: while the server solves one
// position, newer ones only replace the pending one (the server coalesces the same way), so a
// fast mouse never queues work. After the last position the server steps on (`settle` frames)
// until the limb reaches the point, each step within the tracker's step limit.

import { TrackBoard, keyStep } from "./track-board.js";
import { CHARTS, LEFT, SIDE, TIME, part } from "./track-layout.js";
import { num } from "./stats.js";
import { TrackCharts } from "./track-charts.js";

const $ = (id) => document.getElementById(id);
const GRAB = 14; // CSS pixels: how close to a target or the start point a press grabs it
const EXACT = 1e-6;
const CHART_MS = 250; // at most four chart updates a second

export function mountTrack({ sock }) {
  // --------------------------------------------------------------- page structure
  document.querySelector(".controls").prepend(part("div", "track-only track-left", LEFT));
  document.querySelector(".top").appendChild(part("section", "card track-only track-side", SIDE));
  document.querySelector(".main").appendChild(part("div", "track-only track-charts", CHARTS));
  const canvas = part("canvas", "track-only");
  canvas.id = "track-board";
  canvas.setAttribute("aria-label", "Track board: drag a target or the start point, or select one with n and p and move it with the arrow keys");
  canvas.tabIndex = 0;
  $("board-wrap").appendChild(canvas);
  document.querySelector(".board-card").appendChild(part("div", "track-only replay track-time", TIME));

  const board = new TrackBoard(canvas);
  board.motionPath = null;
  board.pins = [];
  board.selected = null;
  const chart = new TrackCharts($("track-chart-error"), $("track-chart-feasible"), $("track-chart-step"));

  // --------------------------------------------------------------- state
  const st = {
    motions: [],
    scenarios: [],
    limits: null,
    loaded: null, // track_loaded
    frames: [], // track_frame messages kept (the server's kept_frames at most)
    shown: null, // index into frames shown by the time slider, null when live
    state: "idle",
    drag: null, // {what: index | "start", point: [x, y]} while the mouse holds a point
    inFlight: false, // a track_drag awaits its frame
    pending: null, // the newest position not sent yet
    rate: { first: 0, last: 0, n: 0 }, // drag frames of the current drag, for updates per second
    requested: false,
    opened: false,
    drawScheduled: false,
    newFrames: [],
    chartTimer: null,
    chartAt: 0,
    sum: { n: 0, err: 0, feasible: 0, exact: 0, step: 0, swept: 0, transition: 0 },
    settling: false, // the server steps the limb towards a dragged point: it has not settled every drag sent
    dragsSent: 0, // track_drag messages sent to this tracker
    lastSent: null, // {what, point}: the newest position sent or pending (the keyboard moves from it)
  };
  window.treeikTrack = { st, board, chart, keyStep }; // for tests and the console

  // --------------------------------------------------------------- mode switch
  let runTitle = null; // the top bar's title of the other modes, given back when Track mode is left
  function showTitle() {
    if (document.body.dataset.mode === "track" && st.loaded) $("scenario-title").textContent = $("track-info").textContent;
  }
  function syncTabs() {
    const mode = document.body.dataset.mode || "run";
    for (const tab of document.querySelectorAll(".mode-tabs [role=tab]")) {
      tab.setAttribute("aria-selected", String(tab.id === `mode-${mode}`));
    }
    if (mode !== "track" && runTitle !== null) {
      $("scenario-title").textContent = runTitle;
      runTitle = null;
    }
    if (mode === "track") {
      if (runTitle === null) runTitle = $("scenario-title").textContent;
      showTitle();
      if (!st.opened && st.motions.length > 0) {
        st.opened = true;
        load();
      }
      board.resize();
      chart.resize();
    }
  }
  new MutationObserver(syncTabs).observe(document.body, { attributes: true, attributeFilter: ["data-mode"] });
  $("mode-track").addEventListener("click", () => { document.body.dataset.mode = "track"; });
  $("mode-run").addEventListener("click", () => { document.body.dataset.mode = "run"; });

  // --------------------------------------------------------------- controls
  function updateControls() {
    const open = sock.open;
    const loaded = st.loaded !== null && open;
    const playing = st.state === "playing";
    $("track-load").disabled = !open || st.motions.length === 0;
    $("track-play").disabled = !loaded || playing;
    $("track-pause").disabled = !loaded || !playing;
    $("track-release").disabled = !loaded;
    for (const b of document.querySelectorAll("[data-track-export]")) b.disabled = !loaded || st.frames.length === 0;
    const slider = $("track-time");
    slider.disabled = st.frames.length < 2;
    slider.max = String(Math.max(0, st.frames.length - 1));
    if (st.shown === null) slider.value = slider.max;
    const f = shownFrame();
    $("track-time-label").textContent = f ? `${num(f.time)} s · frame ${f.frame}` : "–";
    $("track-live").disabled = st.shown === null;
  }

  function fillChoices(msg) {
    st.motions = msg.motions;
    st.scenarios = msg.scenarios;
    st.limits = msg.limits;
    const m = $("track-motion");
    m.replaceChildren();
    for (const mo of msg.motions) {
      const o = document.createElement("option");
      o.value = mo.name;
      o.textContent = `${mo.name} (${mo.scenario})`;
      m.appendChild(o);
    }
    const none = document.createElement("option");
    none.value = "";
    none.textContent = "none: drag the targets";
    m.appendChild(none);
    const s = $("track-scenario");
    s.replaceChildren();
    for (const name of msg.scenarios) {
      const o = document.createElement("option");
      o.value = name;
      o.textContent = name;
      s.appendChild(o);
    }
    const planner = $("track-planner");
    planner.replaceChildren();
    for (const name of msg.limits.planners) {
      const o = document.createElement("option");
      o.value = name;
      o.textContent = name;
      planner.appendChild(o);
    }
    planner.value = row("planner").default;
    // the numeric fields' bounds and help are the tracking parameter table's rows
    const fps = row("fps"), speed = row("max_joint_speed");
    $("track-fps").value = String(fps.default);
    $("track-fps").max = String(fps.maximum);
    $("track-fps").title = fps.help;
    $("track-speed").max = String(speed.maximum);
    $("track-speed").title = speed.help;
    $("track-budget").title = row("budget_evals").help;
    const list = $("track-motion-list");
    list.replaceChildren();
    for (const mo of msg.motions) {
      const li = document.createElement("li");
      const b = document.createElement("b");
      b.textContent = mo.name;
      li.append(b, ` · ${mo.scenario} · ${num(mo.duration)} s${mo.looping ? ", loops" : ""} — ${mo.about}`);
      list.appendChild(li);
    }
    if (msg.motions.some((mo) => mo.name === msg.limits.default_motion)) m.value = msg.limits.default_motion;
    motionChanged();
    updateControls();
    if (document.body.dataset.mode === "track") syncTabs();
  }

  function motionChanged() {
    const mo = st.motions.find((x) => x.name === $("track-motion").value);
    if (mo && st.scenarios.includes(mo.scenario)) $("track-scenario").value = mo.scenario;
  }

  /** The tracking parameter table's row `name` (from the server's limits). */
  function row(name) {
    return st.limits.params.find((r) => r.name === name);
  }

  /** A number field checked against its row's bounds; null when empty and the row is optional. */
  function readNumber(id, name, label) {
    const r = row(name), raw = $(id).value.trim();
    if (raw === "" && r.optional) return null;
    const v = Number(raw);
    const low = r.minimum === null || (r.exclusive_minimum ? v > r.minimum : v >= r.minimum);
    const high = r.maximum === null || v <= r.maximum;
    const whole = r.type !== "int" || Number.isInteger(v);
    if (raw === "" || !Number.isFinite(v) || !low || !high || !whole) {
      const lo = r.minimum === null ? "" : `${r.exclusive_minimum ? "above" : "at least"} ${r.minimum}`;
      const hi = r.maximum === null ? "" : `at most ${r.maximum}`;
      const kind = r.type === "int" ? "a whole number" : "a number";
      const none = r.optional ? " (or leave it empty)" : "";
      throw new Error(`${label}: enter ${kind} ${[lo, hi].filter(Boolean).join(" and ")}${none}`);
    }
    return v;
  }

  function readSeed() {
    const raw = $("track-seed").value.trim();
    if (raw === "") return null;
    if (!/^\d{1,20}$/.test(raw)) throw new Error("Seed: enter a whole number (or leave it empty for a random seed)");
    return raw;
  }

  function load() {
    let msg;
    try {
      msg = { planner: $("track-planner").value, seed: readSeed() };
      if ($("track-budget-unit").value === "ms") msg.budget_ms = readNumber("track-budget", "budget_ms", "Budget (milliseconds)");
      else msg.budget_evals = readNumber("track-budget", "budget_evals", "Budget (evaluations)");
      msg.fps = readNumber("track-fps", "fps", "Frames per second");
      msg.max_joint_speed = readNumber("track-speed", "max_joint_speed", "Joint speed");
    } catch (e) {
      toast(e.message);
      return;
    }
    const motion = $("track-motion").value;
    msg.motion = motion === "" ? null : motion;
    msg.scenario = { source: "bundled", name: $("track-scenario").value };
    sock.send("track_load", msg);
  }

  function toast(text) {
    const t = document.createElement("div");
    t.className = "toast error";
    t.textContent = text;
    $("toasts").appendChild(t);
    setTimeout(() => t.remove(), 9000);
  }

  // --------------------------------------------------------------- drawing
  function shownFrame() {
    if (st.frames.length === 0) return null;
    return st.shown === null ? st.frames[st.frames.length - 1] : st.frames[st.shown];
  }

  // The charts take the new frames at most every CHART_MS (plotly redraws are the page's costliest
  // work); the board is drawn at every animation frame.
  function flushCharts() {
    st.chartTimer = null;
    st.chartAt = performance.now();
    if (st.newFrames.length > 0) {
      chart.extend(st.newFrames);
      st.newFrames = [];
    }
  }

  function draw() {
    st.drawScheduled = false;
    if (st.newFrames.length > 0 && st.chartTimer === null) {
      st.chartTimer = setTimeout(flushCharts, Math.max(0, CHART_MS - (performance.now() - st.chartAt)));
    }
    const sc = st.loaded && st.loaded.scenario;
    if (!sc) return;
    const f = shownFrame();
    const targets = (f ? f.targets : sc.targets).map((p) => [p[0], p[1]]);
    let start = f ? [f.start[0], f.start[1]] : sc.start;
    if (st.drag && st.shown === null) {
      if (st.drag.what === "start") start = st.drag.point;
      else targets[st.drag.what] = st.drag.point;
    }
    const obstacles = f && f.obstacles ? f.obstacles.map(([a, b]) => [a[0], a[1], b[0], b[1]]) : sc.obstacles;
    board.scenario = { ...sc, targets, start, obstacles };
    board.individuals = f ? [{ rank: 0, score: f.score, violations: f.violations, feasible: f.feasible, segments: f.segments }] : [];
    board.pins = f ? f.pinned || [] : [];
    if (st.drag && st.shown === null && !board.pins.includes(st.drag.what)) board.pins = [...board.pins, st.drag.what];
    board.draw();
    if (f) showStats(f);
    updateControls();
  }

  function schedule() {
    if (!st.drawScheduled) {
      st.drawScheduled = true;
      requestAnimationFrame(draw);
    }
  }

  function showStats(f) {
    const set = (id, v) => { $(id).textContent = v; };
    set("track-stat-frame", String(f.frame));
    set("track-stat-time", num(f.time));
    set("track-stat-error", num(f.max_distance));
    set("track-stat-score", num(f.score));
    set("track-stat-violations", String(f.violations));
    set("track-stat-evaluations", String(f.evaluations));
    set("track-stat-ms", num(f.milliseconds));
    set("track-stat-step", num(f.step));
    set("track-stat-swept", f.swept ? "passed" : "crossing");
    set("track-stat-transition", f.transition ? "yes" : "no");
    const s = st.sum;
    set("track-sum-frames", String(s.n));
    set("track-sum-mean", s.n ? num(s.err / s.n) : "–");
    set("track-sum-feasible", s.n ? `${s.feasible}/${s.n}` : "–");
    set("track-sum-exact", s.n ? `${s.exact}/${s.n}` : "–");
    set("track-sum-step", s.n ? num(s.step) : "–");
    set("track-sum-swept", s.n ? String(s.swept) : "–");
    set("track-sum-transition", s.n ? String(s.transition) : "–");
    const r = st.rate;
    set("track-rate", r.n >= 2 && r.last > r.first ? num(((r.n - 1) * 1000) / (r.last - r.first)) : "–");
  }

  // --------------------------------------------------------------- server messages
  sock.on("hello", () => {
    if (!st.requested) {
      st.requested = true;
      sock.send("track_motions");
    }
  });
  sock.on("open", updateControls);
  sock.on("close", () => { st.state = "idle"; updateControls(); });
  sock.on("track_motions", fillChoices);

  sock.on("track_loaded", (msg) => {
    st.loaded = msg;
    st.frames = [];
    st.newFrames = [];
    if (st.chartTimer !== null) clearTimeout(st.chartTimer);
    st.chartTimer = null;
    st.shown = null;
    st.state = "idle";
    st.drag = null;
    st.inFlight = false;
    st.pending = null;
    st.rate = { first: 0, last: 0, n: 0 };
    st.sum = { n: 0, err: 0, feasible: 0, exact: 0, step: 0, swept: 0, transition: 0 };
    st.settling = false;
    st.dragsSent = 0;
    st.lastSent = null;
    if (msg.frames) $("track-frames").value = String(msg.frames);
    else if (!$("track-frames").value) $("track-frames").value = String(Math.round(5 * msg.fps));
    $("track-frames").max = String(st.limits.max_play_frames);
    const budget = msg.budget_ms !== null ? `${num(msg.budget_ms)} ms` : `${msg.budget_evals} evaluations`;
    const speed = msg.max_joint_speed !== null ? `joint speed ≤ ${num(msg.max_joint_speed)}°/s, ` : "";
    $("track-info").textContent = `${msg.motion ? msg.motion.name : "no motion"} on ${msg.scenario.label}: ` +
      `planner ${msg.planner}, ${budget} per frame, seed ${msg.seed}, ${num(msg.fps)} fps, ` +
      `${speed}step ≤ ${num(msg.max_step)}°; ${msg.scenario.dof} edges, depth ${msg.scenario.depth}`;
    showTitle();
    board.setScenario(msg.scenario, msg.params ? msg.params.walls : true);
    board.motionPath = msg.path;
    board.pins = [];
    board.selected = null;
    chart.reset(msg.max_step);
    schedule();
  });

  sock.on("track_frame", (msg) => {
    st.frames.push(msg);
    const keep = st.loaded ? st.loaded.kept_frames : 1;
    if (st.frames.length > keep) {
      st.frames.splice(0, st.frames.length - keep);
      if (st.shown !== null) st.shown = Math.max(0, st.shown - 1);
    }
    st.newFrames.push(msg);
    const s = st.sum;
    s.n += 1;
    s.err += msg.max_distance;
    if (msg.feasible) s.feasible += 1;
    if (msg.feasible && msg.max_distance <= EXACT) s.exact += 1;
    s.step = Math.max(s.step, msg.step ?? 0);
    if (msg.swept === false) s.swept += 1;
    if (msg.transition) s.transition += 1;
    if (msg.source === "drag") {
      const now = performance.now();
      if (st.rate.n === 0) st.rate.first = now;
      st.rate.last = now;
      st.rate.n += 1;
      st.inFlight = false;
      flushDrag();
    }
    schedule();
  });

  sock.on("track_state", (msg) => {
    st.state = msg.state;
    if (msg.reason === "settled") st.settling = st.dragsSent > msg.drags; // a newer drag is still on its way
    updateControls();
  });

  sock.on("error", (msg) => {
    if (msg.request === "track_drag") {
      st.inFlight = false;
      st.pending = null;
      st.dragsSent -= 1; // the server did not count it
      st.settling = false;
    }
  });

  // --------------------------------------------------------------- dragging
  function boardPoint(e) {
    const r = canvas.getBoundingClientRect();
    return [e.clientX - r.left, e.clientY - r.top];
  }

  function grab(cx, cy) {
    const sc = board.scenario;
    if (!sc || !st.loaded) return null;
    const v = board.view;
    let best = null, bestD = GRAB;
    sc.targets.forEach(([x, y], i) => {
      const d = Math.hypot(v.x(x) - cx, v.y(y) - cy);
      if (d <= bestD) { best = i; bestD = d; }
    });
    const ds = Math.hypot(v.x(sc.start[0]) - cx, v.y(sc.start[1]) - cy);
    if (ds <= bestD) best = "start";
    return best;
  }

  function toBoard(cx, cy) {
    const v = board.view, sc = st.loaded.scenario;
    const clamp = (a, lo, hi) => Math.min(hi, Math.max(lo, a));
    return [clamp(v.bx(cx), 0, sc.width), clamp(v.by(cy), 0, sc.height)];
  }

  function sendDrag(what, point) {
    st.lastSent = { what, point };
    if (st.inFlight) {
      st.pending = { what, point };
      return;
    }
    if (sock.send("track_drag", { target: what, x: point[0], y: point[1] })) {
      st.inFlight = true;
      st.dragsSent += 1;
      st.settling = true;
    }
  }

  function flushDrag() {
    if (st.pending && !st.inFlight) {
      const p = st.pending;
      st.pending = null;
      sendDrag(p.what, p.point);
    }
  }

  canvas.addEventListener("pointerdown", (e) => {
    const [cx, cy] = boardPoint(e);
    const what = grab(cx, cy);
    if (what === null) return;
    e.preventDefault();
    try {
      canvas.setPointerCapture(e.pointerId);
    } catch {
      // a synthetic event's pointer cannot be captured; the drag works without
    }
    st.shown = null; // dragging works on the live frame
    board.selected = what;
    canvas.focus();
    st.drag = { what, point: toBoard(cx, cy) };
    st.rate = { first: 0, last: 0, n: 0 };
    canvas.style.cursor = "grabbing";
    sendDrag(what, st.drag.point);
    schedule();
  });
  canvas.addEventListener("pointermove", (e) => {
    const [cx, cy] = boardPoint(e);
    if (!st.drag) {
      canvas.style.cursor = grab(cx, cy) !== null ? "grab" : "crosshair";
      return;
    }
    st.drag.point = toBoard(cx, cy);
    sendDrag(st.drag.what, st.drag.point);
    schedule();
  });
  const drop = (e) => {
    if (!st.drag) return;
    const [cx, cy] = boardPoint(e);
    const d = st.drag;
    d.point = toBoard(cx, cy);
    sendDrag(d.what, d.point); // the drop point is solved once more, so the limb settles on it
    st.drag = null;
    canvas.style.cursor = "grab";
    schedule();
  };
  canvas.addEventListener("pointerup", drop);
  canvas.addEventListener("pointercancel", drop);

  // --------------------------------------------------------------- keyboard: select a point, move it
  function points() {
    const sc = st.loaded && st.loaded.scenario;
    return sc ? [...sc.targets.map((_, i) => i), "start"] : [];
  }
  function pointNow(what) {
    if (st.lastSent && st.lastSent.what === what) return st.lastSent.point;
    const f = st.frames[st.frames.length - 1], sc = st.loaded.scenario;
    if (what === "start") return f ? f.start : sc.start;
    return f ? f.targets[what] : sc.targets[what];
  }
  const ARROWS = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] };
  canvas.addEventListener("keydown", (e) => {
    if (!st.loaded || e.ctrlKey || e.metaKey || e.altKey) return;
    const all = points();
    if (e.key === "n" || e.key === "p") {
      const i = all.indexOf(board.selected);
      const next = e.key === "n" ? (i + 1) % all.length : (i <= 0 ? all.length - 1 : i - 1);
      board.selected = all[next];
      e.preventDefault();
      schedule();
    } else if (e.key === "Escape") {
      board.selected = null;
      schedule();
    } else if (ARROWS[e.key]) {
      e.preventDefault();
      if (board.selected === null) {
        board.selected = all[0];
        schedule();
        return;
      }
      const sc = st.loaded.scenario, [dx, dy] = ARROWS[e.key], d = keyStep(sc) * (e.shiftKey ? 10 : 1);
      const [x, y] = pointNow(board.selected);
      const clamp = (a, hi) => Math.min(hi, Math.max(0, Math.round(a * 1e6) / 1e6)); // on the board, no float dust
      st.shown = null;
      st.rate = { first: 0, last: 0, n: 0 };
      sendDrag(board.selected, [clamp(x + dx * d, sc.width), clamp(y + dy * d, sc.height)]);
      schedule();
    }
  });

  // --------------------------------------------------------------- page events
  $("track-motion").addEventListener("change", motionChanged);
  $("track-load").addEventListener("click", load);
  $("track-play").addEventListener("click", () => {
    st.shown = null;
    const n = Number($("track-frames").value);
    const fields = Number.isInteger(n) && n >= 1 ? { frames: Math.min(n, st.limits.max_play_frames) } : {};
    sock.send("track_play", fields);
  });
  $("track-pause").addEventListener("click", () => sock.send("track_pause"));
  $("track-release").addEventListener("click", () => {
    st.lastSent = null;
    sock.send("track_release");
  });
  for (const b of document.querySelectorAll("[data-track-export]")) {
    b.addEventListener("click", () => sock.send("track_export", { what: b.dataset.trackExport }));
  }
  $("track-time").addEventListener("input", () => {
    if (st.state === "playing") sock.send("track_pause"); // scrubbing pauses
    const i = Number($("track-time").value);
    st.shown = i >= st.frames.length - 1 ? null : i;
    schedule();
  });
  $("track-live").addEventListener("click", () => {
    st.shown = null;
    schedule();
  });
  updateControls();
}

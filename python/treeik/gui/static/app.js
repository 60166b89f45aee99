// treeik workbench: wires the page to one run on the server (docs/gui.md).

import { Board } from "./board.js";
import { Charts } from "./charts.js";
import { mountEditor } from "./editor.js";
import { ParamForm } from "./form.js";
import { RunSocket } from "./socket.js";
import { StatsTable, num } from "./stats.js";
import { mountTrack } from "./track.js";
import { $, download, fetchJSON, toast } from "./page.js";
import { showProgress as drawProgress, tickProgress } from "./run-progress.js";
import { addChoice as addChoiceTo, buildScenarioChoice as buildChoice, clearScenarioError, scenarioError, summaryText } from "./run-scenarios.js";

const SPEEDS = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000];

const app = {
  defaults: null,
  limits: null,
  choices: new Map(), // select value -> scenario reference {source, name, text?}
  uploads: 0,
  loaded: null, // scenario summary of the current run
  config: null,
  seed: null, // seed in use, as a decimal string (64-bit: not a JS number)
  generation: 0,
  runState: "idle",
  live: [], // individuals of the newest frame
  kept: [0, 0],
  replaying: null, // generation shown by the replay slider, null when live
  replayInFlight: false,
  replayPending: null,
  pendingLoad: null, // the reference of a load in flight (its errors go to the scenario box)
  loading: null, // the label of the scenario being loaded, null when none is
  paramsChanged: false,
  loadedValues: null, // the form's raw values of the loaded run, to mark what changed since
  progress: null, // the Evolve under way: {g0, end, t0, seen} (+ finished, why once it ended)
  runTitle: "no scenario loaded", // the top bar's title in Run mode
};
window.treeikApp = app; // for debugging in the console

const sock = new RunSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
const board = new Board($("board"));
const charts = new Charts($("chart-score"), $("chart-diversity"), $("chart-floor-note"));
const stats = new StatsTable($("stats"));
app.board = board;
let form = null;
const showProgress = () => drawProgress(app);
const addChoice = (ref, label) => addChoiceTo(app, ref, label);
tickProgress(app);

function stem() {
  const label = app.loaded ? app.loaded.label : "treeik";
  return label.replace(/\.txt$/i, "").replace(/[^A-Za-z0-9._-]+/g, "_") || "treeik";
}

// ------------------------------------------------------------------ controls state
function updateControls() {
  const loading = app.loading !== null;
  const loaded = app.loaded !== null && sock.open && !loading;
  const running = app.runState === "running";
  const paused = app.runState === "paused";
  $("load-button").disabled = !sock.open || loading;
  $("upload-button").disabled = loading;
  $("config-button").disabled = loading;
  $("apply-button").disabled = !sock.open || loading;
  $("evolve-button").disabled = !loaded || running || paused;
  $("step-button").disabled = !loaded || running;
  $("pause-button").disabled = !loaded || !(running || paused);
  $("pause-button").textContent = paused ? "Resume" : "Pause";
  $("stop-button").disabled = !loaded || !(running || paused);
  for (const b of document.querySelectorAll("[data-export]")) b.disabled = !loaded;
  $("export-png").disabled = !loaded;
  const pill = $("run-state");
  const state = loading ? "loading" : app.runState;
  pill.dataset.state = state;
  pill.textContent = state;
  markChanged();
  $("seed-reuse").disabled = app.seed === null;
  showProgress();
}

// ------------------------------------------------------------------ changed parameters
/** The raw values of every field that configures a run (the scenario choice included). */
function formValues() {
  const out = { scenario: $("scenario-select").value, visible: $("visible").value.trim(), seed: $("seed").value.trim() };
  for (const el of $("params").querySelectorAll("input, select")) out[el.name] = el.value.trim();
  return out;
}

/** Mark each field that differs from the loaded run (a mark and the word "changed", not colour alone). */
function markChanged() {
  const was = app.loadedValues;
  let n = 0;
  const now = was ? formValues() : {};
  const fieldOf = (name) =>
    name === "scenario" ? $("scenario-select").closest(".field") : name === "visible" ? $("visible-field") : name === "seed" ? $("seed-field") : $(`param-${name}`)?.closest(".field");
  for (const name of Object.keys(now)) {
    // an empty seed means a random one: it changes the run only when a seed was typed before
    const differs = name === "seed" ? now.seed !== "" && now.seed !== was.seed && now.seed !== app.seed : now[name] !== was[name];
    const field = fieldOf(name);
    if (field) field.classList.toggle("changed", differs);
    if (differs) n += 1;
  }
  app.paramsChanged = n > 0;
  $("params-note").hidden = !(n > 0 && app.loaded);
  $("params-note-text").textContent =
    `${n} changed setting${n === 1 ? "" : "s"} (marked • changed) apply to a new run only: Evolve still continues the current one.`;
}

function updateEvolveLabel() {
  const n = Number($("generations").value);
  $("evolve-button").textContent = `Evolve ${Number.isInteger(n) && n > 0 ? n.toLocaleString("en-US") : "N"}`;
}

function updateReplay() {
  const slider = $("replay");
  const [first, last] = app.kept;
  slider.min = String(first);
  slider.max = String(last);
  slider.disabled = !app.loaded || last === first;
  if (app.replaying === null) slider.value = String(app.generation);
  $("replay-label").textContent = String(app.replaying ?? app.generation);
  $("live-button").disabled = app.replaying === null;
  const badge = $("board-badge");
  badge.hidden = app.replaying === null;
  badge.textContent = `replaying generation ${app.replaying} of ${app.generation}`;
}

async function upload(file) {
  clearScenarioError();
  if (file.size > app.limits.max_upload_bytes) {
    scenarioError(`${file.name}: the file is ${file.size} bytes, over the ${app.limits.max_upload_bytes} byte limit`, null);
    return;
  }
  const r = await fetch(`/api/scenarios/parse?name=${encodeURIComponent(file.name)}`, {
    method: "POST",
    headers: { "Content-Type": "text/plain" },
    body: file,
  });
  let doc;
  try {
    doc = await r.json();
  } catch {
    scenarioError(`${file.name}: the server answered HTTP ${r.status}`, null);
    return;
  }
  if (!doc.ok) {
    scenarioError(doc.error.message, doc.error.line);
    return;
  }
  const text = await file.text();
  const value = addChoice({ source: "upload", name: doc.scenario.label, text }, `${doc.scenario.label} (uploaded)`);
  $("scenario-select").value = value;
  $("scenario-info").textContent = summaryText(doc.scenario) + " — press Load scenario";
  updateControls();
}

// ------------------------------------------------------------------ requests
function readSeed() {
  const raw = $("seed").value.trim();
  if (raw === "") return null;
  if (!/^\d{1,20}$/.test(raw)) throw new Error("Seed: enter a whole number (or leave it empty for a random seed)");
  return raw; // sent as a decimal string: seeds are 64-bit
}

function readInt(id, label, lo, hi) {
  const v = Number($(id).value);
  if (!Number.isInteger(v) || v < lo || v > hi) throw new Error(`${label}: enter a whole number from ${lo} to ${hi}`);
  return v;
}

function loadScenario() {
  const ref = app.choices.get($("scenario-select").value);
  if (!ref) return;
  let msg;
  try {
    msg = {
      scenario: ref,
      params: form.get(),
      seed: readSeed(),
      visible: readInt("visible", "Visible individuals", 1, app.limits.max_visible),
    };
  } catch (e) {
    toast(e.message);
    return;
  }
  clearScenarioError();
  app.pendingLoad = ref;
  if (sock.send("load", msg)) {
    app.loading = ref.name;
    app.progress = null;
    setRunTitle(`loading ${ref.name}…`);
    updateControls();
  }
}

/** The top bar's title in Run mode (Edit and Track mode show their own). */
function setRunTitle(text) {
  app.runTitle = text;
  if ((document.body.dataset.mode || "run") === "run") $("scenario-title").textContent = text;
}

function evolve() {
  let n;
  try {
    n = readInt("generations", "Generations per Evolve", 1, app.limits.max_generations);
  } catch (e) {
    toast(e.message);
    return;
  }
  if (sock.send("evolve", { generations: n, continue_after_exact: $("continue-exact").checked })) {
    app.progress = { g0: app.generation, end: app.generation + n, t0: performance.now(), seen: null };
    showProgress();
  }
}

function requestReplay(g) {
  if (app.replayInFlight) {
    app.replayPending = g;
    return;
  }
  app.replayInFlight = true;
  sock.send("replay", { generation: g });
}

// ------------------------------------------------------------------ server messages
sock.on("open", () => {
  $("conn-state").dataset.state = "open";
  $("conn-state").textContent = "connected";
  updateControls();
});

sock.on("close", (ev) => {
  $("conn-state").dataset.state = "closed";
  $("conn-state").textContent = "disconnected";
  app.runState = "idle";
  app.loading = null;
  const banner = $("banner");
  banner.textContent = `The connection to the server closed${ev.reason ? ` (${ev.reason})` : ""}. ` +
    "Reload the page to start a new run.";
  banner.hidden = false;
  updateControls();
});

sock.on("hello", (msg) => {
  app.limits = msg.limits;
  loadScenario(); // open on the default scenario (the report example, or the command line's file)
});

sock.on("loaded", (msg) => {
  app.loaded = msg.scenario;
  app.config = msg.config;
  app.seed = msg.seed;
  app.generation = 0;
  app.replaying = null;
  app.kept = [0, 0];
  app.runState = "idle";
  app.paramsChanged = false;
  app.loadedRef = app.pendingLoad; // the Edit mode opens the loaded scenario from it
  app.pendingLoad = null;
  app.loading = null;
  app.progress = null;
  form.set(msg.config);
  $("visible").value = String(msg.visible);
  $("seed-used").textContent = msg.seed;
  app.loadedValues = formValues();
  setRunTitle(`${msg.scenario.label} · ${summaryText(msg.scenario)}`);
  $("scenario-info").textContent = summaryText(msg.scenario);
  $("picked").textContent = "Hover or click a limb to see its score and violations.";
  pendingStats = [];
  board.setScenario(msg.scenario, msg.config.walls !== false);
  stats.reset();
  showRunNote(null);
  charts.reset();
  updateReplay();
  updateControls();
});

// Frames are taken in at once but drawn at most once per animation frame, so a slow page
// never lets messages pile up (and a hidden tab only collects the statistics).
let pendingStats = [];
let drawScheduled = false;

sock.on("frame", (msg) => {
  app.generation = msg.generation;
  const p = app.progress;
  if (p && msg.state === "running") {
    // the server's count of what is left (0 once stopped: the Evolve's length stays what was asked)
    if (msg.remaining > 0) p.end = msg.generation + msg.remaining;
    if (msg.generation > p.g0) p.seen = performance.now();
  }
  app.kept = msg.kept;
  app.live = msg.individuals;
  app.runState = msg.state;
  for (const s of msg.stats) pendingStats.push(s);
  if (!drawScheduled) {
    drawScheduled = true;
    requestAnimationFrame(drawFrame);
  }
});

function drawFrame() {
  drawScheduled = false;
  const batch = pendingStats;
  pendingStats = [];
  charts.extend(batch);
  if (batch.length > 0) stats.show(batch[batch.length - 1]);
  if (app.replaying === null) board.setIndividuals(app.live);
  else if (app.replaying < app.kept[0]) goLive();
  updateReplay();
  updateControls();
}

sock.on("state", (msg) => {
  app.runState = msg.state;
  if (app.progress && msg.state === "idle" && msg.reason && app.progress.finished === undefined) {
    app.progress.finished = (performance.now() - app.progress.t0) / 1000;
    app.progress.why = { exact: "exact pose", stopped: "stopped", failed: "failed" }[msg.reason] || "";
  }
  if (msg.reason === "exact") showRunNote(msg.message); // "exact pose at generation G (T ms)"
  else if (msg.state === "running") showRunNote(null);
  updateControls();
});

function showRunNote(text) {
  const note = $("run-note");
  note.textContent = text || "";
  note.hidden = !text;
}

sock.on("replay", (msg) => {
  app.replayInFlight = false;
  if (app.replayPending !== null) {
    const g = app.replayPending;
    app.replayPending = null;
    requestReplay(g);
  }
  if (app.replaying === msg.generation) board.setIndividuals(msg.individuals);
  updateReplay();
});

// A long export arrives in parts (part 0 .. parts - 1, in order); the file is saved after the last.
let exportParts = [];
sock.on("export", (msg) => {
  if (msg.parts === undefined) {
    download(msg.filename, new Blob([msg.text], { type: msg.mime }));
    return;
  }
  if (msg.part === 0) exportParts = [];
  exportParts.push(msg.text);
  if (msg.part === msg.parts - 1) {
    download(msg.filename, new Blob(exportParts, { type: msg.mime }));
    exportParts = [];
  }
});

sock.on("error", (msg) => {
  if (msg.request === "replay") {
    app.replayInFlight = false;
    goLive();
  }
  if (msg.request === "load" || msg.request === "configure") {
    app.loading = null;
    setRunTitle(app.loaded ? `${app.loaded.label} · ${summaryText(app.loaded)}` : "no scenario loaded");
    updateControls();
  }
  if (msg.request === "load" && (String(msg.field || "").startsWith("scenario") || msg.line !== undefined)) {
    scenarioError(msg.message, msg.line);
    app.pendingLoad = null;
    return;
  }
  toast(msg.message);
});

sock.on("closed", (msg) => {
  toast(msg.reason === "idle" ? "The run was freed after a long idle time." : `The run was closed: ${msg.reason}`, "info");
});

function goLive() {
  app.replaying = null;
  app.replayPending = null;
  board.setIndividuals(app.live);
  updateReplay();
}

// ------------------------------------------------------------------ page events
function wire() {
  $("load-button").addEventListener("click", loadScenario);
  $("apply-button").addEventListener("click", loadScenario);
  // the file inputs are hidden; their buttons are the keyboard's (and the mouse's) way to them
  $("upload-button").addEventListener("click", () => $("upload-input").click());
  $("config-button").addEventListener("click", () => $("config-input").click());
  $("evolve-button").addEventListener("click", evolve);
  $("step-button").addEventListener("click", () => sock.send("step"));
  $("pause-button").addEventListener("click", () => sock.send(app.runState === "paused" ? "resume" : "pause"));
  $("stop-button").addEventListener("click", () => sock.send("stop"));
  $("generations").addEventListener("input", updateEvolveLabel);
  $("speed").addEventListener("input", () => {
    const gpf = SPEEDS[Number($("speed").value)];
    showSpeed(gpf);
    sock.send("speed", { generations_per_frame: gpf });
  });
  $("log-toggle").addEventListener("change", (e) => charts.setLog(e.target.checked));
  $("upload-input").addEventListener("change", async (e) => {
    const file = e.target.files[0];
    e.target.value = "";
    if (file) await upload(file);
  });
  $("config-input").addEventListener("change", async (e) => {
    const file = e.target.files[0];
    e.target.value = "";
    if (file) await loadConfig(file);
  });
  $("scenario-select").addEventListener("change", () => {
    clearScenarioError();
    updateControls();
  });
  $("seed-reuse").addEventListener("click", () => {
    if (app.seed !== null) $("seed").value = app.seed;
    updateControls();
  });
  $("seed-random").addEventListener("click", () => {
    $("seed").value = "";
    updateControls();
  });
  for (const id of ["seed", "visible"]) $(id).addEventListener("input", updateControls);
  for (const b of document.querySelectorAll("[data-export]")) {
    b.addEventListener("click", () => {
      const fields = { what: b.dataset.export };
      if (b.dataset.export === "board-svg" && app.replaying !== null) fields.generation = app.replaying;
      sock.send("export", fields);
    });
  }
  $("export-png").addEventListener("click", async () => {
    const g = app.replaying ?? app.generation;
    download(`${stem()}-generation-${g}.png`, await board.toBlob());
  });

  const slider = $("replay");
  slider.addEventListener("input", () => {
    const g = Number(slider.value);
    if (g === app.generation) {
      goLive();
      return;
    }
    app.replaying = g;
    updateReplay();
    requestReplay(g);
  });
  $("live-button").addEventListener("click", goLive);

  const canvas = $("board");
  const tip = $("tooltip");
  const describe = (ind) =>
    `#${ind.rank + 1} · score ${num(ind.score)} · ${ind.violations} violation${ind.violations === 1 ? "" : "s"} · ` +
    (ind.feasible ? "feasible" : "infeasible");
  canvas.addEventListener("mousemove", (e) => {
    const r = canvas.getBoundingClientRect();
    const x = e.clientX - r.left, y = e.clientY - r.top;
    const ind = board.hit(x, y);
    const rank = ind ? ind.rank : null;
    if (rank !== board.highlight) {
      board.highlight = rank;
      board.draw();
    }
    if (ind) {
      tip.textContent = describe(ind);
      tip.style.left = `${x}px`;
      tip.style.top = `${y}px`;
      tip.hidden = false;
    } else tip.hidden = true;
  });
  canvas.addEventListener("mouseleave", () => {
    tip.hidden = true;
    board.highlight = null;
    board.draw();
  });
  canvas.addEventListener("click", (e) => {
    const r = canvas.getBoundingClientRect();
    const ind = board.hit(e.clientX - r.left, e.clientY - r.top);
    board.pinned = ind ? ind.rank : null;
    $("picked").textContent = ind
      ? `Picked individual ${describe(ind)} (generation ${app.replaying ?? app.generation}); click empty board to release.`
      : "Hover or click a limb to see its score and violations.";
    board.draw();
  });
}

function showSpeed(gpf) {
  $("speed-label").textContent = String(gpf);
  $("speed").setAttribute("aria-valuetext", `${gpf} generation${gpf === 1 ? "" : "s"} per frame`);
}

// ------------------------------------------------------------------ the mode tabs
/** Run, Edit and Track are tabs of one panel (the sidebar and the main area): arrow keys, Home and End
 *  move between them; only the selected tab is in the tab order. The modes' own code switches the page. */
function wireTabs() {
  const tabs = [...document.querySelectorAll(".mode-tabs [role=tab]")];
  const sync = () => {
    const mode = document.body.dataset.mode || "run";
    for (const t of tabs) {
      const on = t.id === `mode-${mode}`;
      t.setAttribute("aria-selected", String(on));
      t.tabIndex = on ? 0 : -1;
    }
    $("workspace").setAttribute("aria-labelledby", `mode-${mode}`);
    if (mode === "run") $("scenario-title").textContent = app.runTitle;
    else if (mode === "edit" && window.treeikEditor) $("scenario-title").textContent = window.treeikEditor.title();
  };
  // created after the modes' own observers, so this one has the last word on the tabs and the title
  new MutationObserver(sync).observe(document.body, { attributes: true, attributeFilter: ["data-mode"] });
  $("mode-run").addEventListener("click", () => { document.body.dataset.mode = "run"; });
  for (const t of tabs) {
    t.addEventListener("keydown", (e) => {
      const i = tabs.indexOf(t);
      const to = { ArrowRight: i + 1, ArrowLeft: i - 1, Home: 0, End: tabs.length - 1 }[e.key];
      if (to === undefined) return;
      e.preventDefault();
      const next = tabs[(to + tabs.length) % tabs.length];
      next.focus();
      next.click();
    });
  }
  sync();
}

async function loadConfig(file) {
  let doc;
  try {
    doc = JSON.parse(await file.text());
  } catch (e) {
    toast(`${file.name}: not JSON (${e.message})`);
    return;
  }
  if (!doc || doc.treeik !== "gui-config" || typeof doc.params !== "object") {
    toast(`${file.name}: not a treeik workbench configuration (exported with "Configuration")`);
    return;
  }
  const sc = doc.scenario || {};
  let value = null;
  if (sc.source === "upload" && typeof sc.text === "string") {
    value = addChoice({ source: "upload", name: String(sc.name || "upload.txt"), text: sc.text }, `${sc.name} (from configuration)`);
  } else {
    value = `${sc.source}:${sc.name}`;
    if (!app.choices.has(value)) {
      toast(`${file.name}: scenario ${sc.name} is not available here`);
      return;
    }
  }
  $("scenario-select").value = value;
  form.set(doc.params);
  if (doc.seed !== undefined && doc.seed !== null) $("seed").value = String(doc.seed);
  if (doc.visible) $("visible").value = String(doc.visible);
  if (doc.generations_per_frame) {
    const i = SPEEDS.indexOf(doc.generations_per_frame);
    if (i >= 0) {
      $("speed").value = String(i);
      showSpeed(SPEEDS[i]);
      sock.send("speed", { generations_per_frame: SPEEDS[i] });
    }
  }
  loadScenario();
}

async function main() {
  const [defaults, list] = await Promise.all([fetchJSON("/api/defaults"), fetchJSON("/api/scenarios")]);
  app.defaults = defaults;
  app.limits = defaults.limits;
  form = new ParamForm($("params"), defaults.params, (name) => {
    if (name === "preset") {
      const preset = $("param-preset").value;
      const values = { ...(defaults.presets[preset] || {}) };
      delete values.preset;
      form.set(values);
    }
    updateControls();
  });
  // The page opens on the default preset (fast); choosing another shows its values.
  form.set(Object.fromEntries(defaults.params.map((p) => [p.name, p.default])));
  $("visible").value = String(defaults.view.visible);
  $("visible").max = String(defaults.limits.max_visible);
  $("generations").value = String(defaults.view.generations);
  $("generations").max = String(defaults.limits.max_generations);
  updateEvolveLabel();
  buildChoice(app, list);
  wire();
  // the Edit mode (editor.js); "Run this scenario" loads the edited text as an upload
  mountEditor({ sock, app, runScenario: (name, text) => {
    $("scenario-select").value = addChoice({ source: "upload", name, text }, `${name} (edited)`);
    loadScenario();
  } });
  mountTrack({ sock }); // the Track mode (track.js)
  wireTabs();
  updateControls();
  sock.connect();
}

main().catch((e) => {
  const banner = $("banner");
  banner.textContent = `The workbench could not start: ${e.message}`;
  banner.hidden = false;
});

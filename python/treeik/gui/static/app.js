// treeik workbench: wires the page to one run on the server (docs/gui.md).

import { Board } from "./board.js";
import { Charts } from "./charts.js";
import { mountEditor } from "./editor.js";
import { ParamForm } from "./form.js";
import { RunSocket } from "./socket.js";
import { StatsTable, num } from "./stats.js";
import { mountTrack } from "./track.js";

const $ = (id) => document.getElementById(id);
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
  paramsChanged: false,
};
window.treeikApp = app; // for debugging in the console

const sock = new RunSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
const board = new Board($("board"));
const charts = new Charts($("chart-score"), $("chart-diversity"));
const stats = new StatsTable($("stats"));
app.board = board;
let form = null;

// ------------------------------------------------------------------ helpers
async function fetchJSON(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return r.json();
}

function toast(text, kind = "error") {
  const t = document.createElement("div");
  t.className = `toast ${kind}`;
  t.textContent = text;
  $("toasts").appendChild(t);
  setTimeout(() => t.remove(), kind === "error" ? 9000 : 4000);
}

function download(filename, blob) {
  const url = URL.createObjectURL(blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = filename;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

function stem() {
  const label = app.loaded ? app.loaded.label : "treeik";
  return label.replace(/\.txt$/i, "").replace(/[^A-Za-z0-9._-]+/g, "_") || "treeik";
}

function scenarioError(message, line) {
  const box = $("scenario-error");
  box.replaceChildren();
  if (line !== null && line !== undefined) {
    const b = document.createElement("span");
    b.className = "line";
    b.textContent = `Line ${line}: `;
    box.appendChild(b);
  }
  box.appendChild(document.createTextNode(message));
  box.hidden = false;
}

function clearScenarioError() {
  $("scenario-error").hidden = true;
  $("scenario-error").replaceChildren();
}

// ------------------------------------------------------------------ controls state
function updateControls() {
  const loaded = app.loaded !== null && sock.open;
  const running = app.runState === "running";
  const paused = app.runState === "paused";
  $("load-button").disabled = !sock.open;
  $("evolve-button").disabled = !loaded || running || paused;
  $("step-button").disabled = !loaded || running;
  $("pause-button").disabled = !loaded || !(running || paused);
  $("pause-button").textContent = paused ? "Resume" : "Pause";
  $("stop-button").disabled = !loaded || !(running || paused);
  for (const b of document.querySelectorAll("[data-export]")) b.disabled = !loaded;
  $("export-png").disabled = !loaded;
  const pill = $("run-state");
  pill.dataset.state = app.runState;
  pill.textContent = app.runState;
  $("params-note").hidden = !(app.paramsChanged && app.loaded);
  $("seed-reuse").disabled = app.seed === null;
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

// ------------------------------------------------------------------ scenario choice
function addChoice(ref, label) {
  const value = ref.source === "upload" ? `upload:${app.uploads++}` : `${ref.source}:${ref.name}`;
  app.choices.set(value, ref);
  const o = document.createElement("option");
  o.value = value;
  o.textContent = label;
  const select = $("scenario-select");
  const group = select.querySelector(`optgroup[data-source="${ref.source}"]`) || select;
  group.appendChild(o);
  return value;
}

function buildScenarioChoice(list) {
  const select = $("scenario-select");
  select.replaceChildren();
  const groups = { cli: "Command line", bundled: "Bundled", upload: "Uploaded" };
  for (const [source, label] of Object.entries(groups)) {
    const g = document.createElement("optgroup");
    g.label = label;
    g.dataset.source = source;
    select.appendChild(g);
  }
  for (const ref of list.scenarios) addChoice(ref, ref.source === "cli" ? `${ref.name} (command line)` : ref.name);
  select.value = `${list.default.source}:${list.default.name}`;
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
}

function summaryText(sc) {
  return `${sc.dof} edges, ${sc.leaves.length} leaves, depth ${sc.depth}, ${sc.obstacles.length} obstacles, ` +
    `board ${num(sc.width)} × ${num(sc.height)}`;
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
  sock.send("load", msg);
}

function evolve() {
  let n;
  try {
    n = readInt("generations", "Generations per Evolve", 1, app.limits.max_generations);
  } catch (e) {
    toast(e.message);
    return;
  }
  sock.send("evolve", { generations: n, continue_after_exact: $("continue-exact").checked });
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
  form.set(msg.config);
  for (const el of document.querySelectorAll(".field.changed")) el.classList.remove("changed");
  $("visible").value = String(msg.visible);
  $("seed-used").textContent = msg.seed;
  $("scenario-title").textContent = `${msg.scenario.label} · ${summaryText(msg.scenario)}`;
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
  $("evolve-button").addEventListener("click", evolve);
  $("step-button").addEventListener("click", () => sock.send("step"));
  $("pause-button").addEventListener("click", () => sock.send(app.runState === "paused" ? "resume" : "pause"));
  $("stop-button").addEventListener("click", () => sock.send("stop"));
  $("generations").addEventListener("input", updateEvolveLabel);
  $("speed").addEventListener("input", () => {
    const gpf = SPEEDS[Number($("speed").value)];
    $("speed-label").textContent = String(gpf);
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
    app.paramsChanged = true;
    updateControls();
  });
  $("seed-reuse").addEventListener("click", () => {
    if (app.seed !== null) $("seed").value = app.seed;
  });
  $("seed-random").addEventListener("click", () => {
    $("seed").value = "";
  });
  for (const id of ["seed", "visible"]) {
    $(id).addEventListener("input", () => {
      app.paramsChanged = true;
      updateControls();
    });
  }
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
      $("speed-label").textContent = String(SPEEDS[i]);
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
    app.paramsChanged = true;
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
  buildScenarioChoice(list);
  wire();
  // the Edit mode (editor.js); "Run this scenario" loads the edited text as an upload
  mountEditor({ sock, app, runScenario: (name, text) => {
    $("scenario-select").value = addChoice({ source: "upload", name, text }, `${name} (edited)`);
    loadScenario();
  } });
  mountTrack({ sock }); // the Track mode (track.js)
  updateControls();
  sock.connect();
}

main().catch((e) => {
  const banner = $("banner");
  banner.textContent = `The workbench could not start: ${e.message}`;
  banner.hidden = false;
});

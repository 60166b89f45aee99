// The workbench's Edit mode (docs/gui.md): build or change a scenario on the board, with the core
// validating every edit and the fast preset solving it live; undo/redo, save, and run it.
//
// The page keeps the scenario as structured parts ({width, height, start, targets, edges,
// obstacles}); every edit sends them in an `editor_check`, and the server answers `editor_checked`
// (the core's verdict, problems at their elements, the canonical text) and, for a valid scenario,
// `editor_solved` (the live solve's best pose).

import { EditorBoard } from "./editor-board.js";
import { key, renderForm } from "./editor-form.js";
import { History } from "./editor-history.js";
import { elementName, selectionOf, statusLine } from "./editor-status.js";
import { wireKeys } from "./editor-keys.js";
import { TreeOutline, addEdge, clone, deleteSubtree, depthFirst, kinematics, leafOrder, round3 } from "./editor-tree.js";
import { $, download } from "./page.js";

const SOLVE_DELAY = 250; // ms after the last edit before the live solve is asked for
const PREVIEW_EVERY = 120; // ms between checks while dragging
const HISTORY = 300;

const LEFT = `
<section class="card editor-card" aria-labelledby="editor-h-scenario">
  <h2 id="editor-h-scenario">Edit scenario</h2>
  <div class="grid">
    <label class="field"><span>New board width</span><input type="number" id="editor-new-width" min="0.001" step="any" value="10"></label>
    <label class="field"><span>New board height</span><input type="number" id="editor-new-height" min="0.001" step="any" value="8"></label>
  </div>
  <div class="row buttons wrap">
    <button id="editor-new">New empty board</button>
    <button id="editor-open">Edit loaded scenario</button>
  </div>
  <label class="field wide"><span>File name</span><input type="text" id="editor-label" value="edited.txt" autocomplete="off" maxlength="200"></label>
  <div class="row buttons">
    <button id="editor-undo" title="Undo (Ctrl+Z)" disabled>Undo</button>
    <button id="editor-redo" title="Redo (Ctrl+Shift+Z or Ctrl+Y)" disabled>Redo</button>
  </div>
  <div class="row buttons">
    <button id="editor-save" disabled>Save scenario…</button>
    <button id="editor-run" class="primary" disabled>Run this scenario</button>
  </div>
  <div id="editor-save-note" class="hint">Save and Run need a valid scenario.</div>
</section>
<section class="card editor-card" aria-labelledby="editor-h-tools">
  <h2 id="editor-h-tools">Tools</h2>
  <div class="tools" role="radiogroup" aria-label="Board tool">
    <label><input type="radio" name="editor-tool" value="select" checked> <span>Select / move <kbd>V</kbd></span></label>
    <label><input type="radio" name="editor-tool" value="target"> <span>Add target <kbd>T</kbd></span></label>
    <label><input type="radio" name="editor-tool" value="obstacle"> <span>Draw obstacle <kbd>O</kbd></span></label>
    <label><input type="radio" name="editor-tool" value="pan"> <span>Pan <kbd>H</kbd></span></label>
  </div>
  <div class="row">
    <label class="field compact"><span>Target labels</span>
      <select id="editor-labels">
        <option value="auto" selected>auto (on hover beyond 12)</option><option value="all">all</option><option value="hover">on hover or selected</option><option value="none">none</option>
      </select>
    </label>
  </div>
  <div class="row">
    <label class="toggle"><input type="checkbox" id="editor-snap" checked> snap to grid</label>
    <label class="field compact"><span class="sr-only">Grid step</span>
      <select id="editor-step" aria-label="Grid step">
        <option value="10">10</option><option value="5">5</option><option value="1" selected>1</option><option value="0.5">0.5</option><option value="0.25">0.25</option><option value="0.1">0.1</option>
      </select>
    </label>
  </div>
  <div class="row buttons">
    <button id="editor-zoom-out" aria-label="Zoom out">−</button>
    <button id="editor-fit">Fit</button>
    <button id="editor-zoom-in" aria-label="Zoom in">+</button>
  </div>
  <p class="hint">Drag the start point, targets and obstacle ends; drag an obstacle to move it; drag empty board (or the
    middle button, or Space + drag) to pan, wheel to zoom. <kbd>N</kbd>/<kbd>P</kbd> select the next or previous point or obstacle, arrow keys move it by one grid step, Delete removes it.</p>
</section>
<section class="card editor-card" aria-labelledby="editor-h-selected">
  <h2 id="editor-h-selected">Selected: <span id="editor-selected-name">board</span></h2>
  <form id="editor-form" class="grid" autocomplete="off"></form>
  <div id="editor-form-problem" class="error-box" role="alert" hidden></div>
  <div class="row wrap" id="editor-form-actions"></div>
</section>`;

const SIDE = `
<h2 id="editor-h-tree">Tree</h2>
<ul id="editor-tree" class="editor-tree" aria-labelledby="editor-h-tree"></ul>
<div class="row wrap">
  <button id="editor-add-l" title="l">Add L child</button>
  <button id="editor-add-r" title="r">Add R child</button>
  <button id="editor-delete-subtree" title="Delete">Delete subtree</button>
</div>
<p id="editor-tree-hint" class="editor-hint" hidden></p>
<h2 class="editor-sub">Live check</h2>
<div id="editor-status" class="editor-status" role="status" aria-live="polite">–</div>
<ul id="editor-problems" class="editor-problems" aria-label="Problems and warnings"></ul>`;

export function mountEditor({ sock, app, runScenario }) {
  // --------------------------------------------------------------- page structure
  const controls = document.querySelector(".controls");
  const left = document.createElement("div");
  left.className = "editor-only editor-left";
  left.innerHTML = LEFT;
  controls.prepend(left);
  const side = document.createElement("section");
  side.className = "card editor-only editor-side";
  side.setAttribute("aria-label", "Tree and live check");
  side.innerHTML = SIDE;
  document.querySelector(".top").appendChild(side);
  const canvas = document.createElement("canvas");
  canvas.id = "editor-board";
  canvas.className = "editor-only";
  canvas.tabIndex = 0;
  canvas.setAttribute("role", "application");
  canvas.setAttribute("aria-label", "Scenario board: drag points, draw obstacles; the forms beside it edit the same elements");
  $("board-wrap").appendChild(canvas);

  // --------------------------------------------------------------- state
  const st = {
    model: emptyModel(10, 8),
    preview: null, // the model while a drag is under way
    label: "edited.txt",
    selection: null,
    seq: 0,
    checked: null, // newest editor_checked
    solved: null, // newest editor_solved
    angles: new Map(), // path -> angle of the newest solved pose (kept across edits)
    tool: "select",
    labels: "auto", // target labels: auto | all | hover | none
    snapOn: true,
    gridStep: 1,
    opened: false,
    fresh: true,
    solving: false,
    modelSeq: 0, // the seq of the newest check of the model itself (a drag's checks are of a preview)
    note: null, // a message of the page's own (a refused edit, no connection), shown in the status line
  };
  const history = new History(HISTORY);
  let solveTimer = null;
  let previewTimer = null;

  const shown = () => st.preview ?? st.model;
  const walls = () => !(app.config && app.config.walls === false);
  const objective = () => (app.config && app.config.objective) || "linear";

  // what the board and panels draw, recomputed only when the model, the pose or an answer changed
  let memo = { key: [], value: null };
  function derived() {
    const m = shown();
    const keyNow = [m, st.angles, st.checked, st.solved];
    if (memo.value && keyNow.every((k, i) => k === memo.key[i])) return memo.value;
    const paths = depthFirst(m.edges.map((e) => e.path));
    const result = [st.checked?.pose, st.solved]
      .filter((r) => r && r.paths && sameList(r.paths, paths))
      .sort((a, b) => b.seq - a.seq || (b === st.solved) - (a === st.solved))[0];
    const value = { model: m, leaves: leafOrder(m.edges), limb: kinematics(m, st.angles), flags: flags(), result: result || null };
    memo = { key: keyNow, value };
    return value;
  }

  function flags() {
    const out = new Map();
    const c = st.checked;
    if (!c) return out;
    for (const w of c.warnings || []) out.set(key(w.element), "warning");
    for (const p of c.problems || []) out.set(key(p.element), "problem");
    return out;
  }

  const board = new EditorBoard(canvas, {
    model: () => shown(),
    state: () => {
      const d = derived();
      return {
        ...d,
        selection: st.selection,
        gridStep: st.snapOn ? st.gridStep : 1,
        labels: st.labels,
        walls: walls(),
        clone: () => clone(st.model),
      };
    },
    tool: () => st.tool,
    snap: (v) => (st.snapOn ? Number((Math.round(v / st.gridStep) * st.gridStep).toFixed(6)) : round3(v)),
    select: (sel) => select(sel),
    preview: (m, cancelled) => preview(cancelled ? null : m),
    commit: (m) => commit(m),
  });

  const tree = new TreeOutline($("editor-tree"), {
    select: (node) => select(node === "" ? { kind: "start" } : { kind: "edge", path: node }),
    addChild: (node, side) => addChild(node, side),
    deleteSubtree: (path) => removeSubtree(path),
  });

  const formHooks = {
    st,
    shown,
    commit: (m, opts) => commit(m, opts),
    editEdge: (path, change) => editEdge(path, change),
    deleteSelected: () => deleteSelected(),
    removeSubtree: (path) => removeSubtree(path),
  };

  // --------------------------------------------------------------- edits and history
  function commit(m, { keepSelection = false } = {}) {
    history.push(st.model);
    st.model = m;
    st.preview = null;
    if (!keepSelection) fixSelection();
    changed();
  }

  function preview(m) {
    st.preview = m;
    if (m === null) {
      // a cancelled drag (Escape): the model is what it was, and so must be its check, the pose and
      // what Save writes; the preview's answers no longer count
      clearTimeout(previewTimer);
      previewTimer = null;
      changed();
      return;
    }
    render();
    if (previewTimer === null) {
      previewTimer = setTimeout(() => {
        previewTimer = null;
        if (st.preview) sendCheck(st.preview, false);
      }, PREVIEW_EVERY);
    }
  }

  /** Go to `m`, a model of the history (nothing when there is none that way). */
  function travel(m) {
    if (m === null) return;
    st.model = m;
    fixSelection();
    changed();
  }
  const undo = () => travel(history.undo(st.model));
  const redo = () => travel(history.redo(st.model));

  function changed() {
    st.seq += 1; // answers to earlier states no longer count (Save and Run wait for this one's)
    st.note = null;
    st.waiting = true;
    render();
    clearTimeout(solveTimer);
    solveTimer = setTimeout(() => sendCheck(st.model, true), SOLVE_DELAY);
  }

  function sendCheck(m, solve) {
    st.seq += 1;
    if (m === st.model) {
      st.modelSeq = st.seq;
      st.waiting = false;
    }
    st.solving = solve;
    const ok = sock.send("editor_check", {
      seq: st.seq,
      scenario: m,
      label: st.label,
      solve,
      walls: walls(),
      objective: objective(),
    });
    if (!ok) st.note = "Not connected to the server: edits are not checked.";
    render();
  }

  function fixSelection() {
    const m = st.model, s = st.selection;
    if (!s) return;
    if ((s.kind === "target" && s.index >= m.targets.length) || (s.kind === "obstacle" && s.index >= m.obstacles.length)) {
      st.selection = null;
    }
    if (s.kind === "edge" && !m.edges.some((e) => e.path === s.path)) st.selection = s.path.length > 1 ? { kind: "edge", path: s.path.slice(0, -1) } : { kind: "start" };
  }

  function select(sel) {
    st.selection = sel;
    render();
  }

  function open(parts, label) {
    st.angles = new Map();
    st.checked = st.solved = null;
    st.label = label;
    $("editor-label").value = label;
    st.selection = null;
    if (st.fresh) {
      st.fresh = false; // the placeholder board before the first open is not an edit to undo to
      st.model = parts;
      changed();
    } else commit(parts);
    board.fit();
  }

  function addChild(node, side) {
    try {
      const m = addEdge(st.model, node, side, (mm, path) => {
        const s = kinematics(mm, st.angles).get(path);
        return s ? [s.x2, s.y2] : mm.start;
      });
      st.selection = { kind: "edge", path: node + side };
      commit(m, { keepSelection: true });
    } catch (e) {
      st.note = e.message;
      render();
    }
  }

  function removeSubtree(path) {
    if (!path) return;
    st.selection = path.length > 1 ? { kind: "edge", path: path.slice(0, -1) } : { kind: "start" };
    commit(deleteSubtree(st.model, path), { keepSelection: true });
  }

  function deleteSelected() {
    const s = st.selection;
    if (!s) return;
    const m = clone(st.model);
    if (s.kind === "target") m.targets.splice(s.index, 1);
    else if (s.kind === "obstacle") m.obstacles.splice(s.index, 1);
    else if (s.kind === "edge") return removeSubtree(s.path);
    else return;
    st.selection = null;
    commit(m);
  }

  function nudge(dx, dy) {
    const s = st.selection;
    if (!s) return;
    const m = clone(st.model);
    const step = st.snapOn ? st.gridStep : 0.1;
    const mv = (x, y) => [round6(x + dx * step), round6(y + dy * step)];
    if (s.kind === "start") m.start = mv(...m.start);
    else if (s.kind === "target") m.targets[s.index] = mv(...m.targets[s.index]);
    else if (s.kind === "obstacle") {
      const o = m.obstacles[s.index];
      m.obstacles[s.index] = [...mv(o[0], o[1]), ...mv(o[2], o[3])];
    } else return;
    commit(m, { keepSelection: true });
  }

  // --------------------------------------------------------------- server answers
  sock.on("editor_opened", (msg) => open(msg.scenario, msg.label));

  sock.on("editor_checked", (msg) => {
    if (msg.seq !== st.seq) return; // an older edit's answer
    st.checked = msg;
    if (msg.pose) msg.pose.seq = msg.seq;
    if (!msg.ok && msg.seq === st.modelSeq) st.solving = false; // a problem stops the solve
    render();
  });

  sock.on("editor_solved", (msg) => {
    if (msg.seq !== st.seq) return;
    st.solved = msg;
    st.solving = false;
    if (msg.paths) st.angles = new Map(msg.paths.map((p, i) => [p, msg.angles[i]]));
    render();
  });

  sock.on("error", (msg) => {
    if (String(msg.request || "").startsWith("editor_")) {
      st.note = `The server refused the edit: ${msg.message}`;
      render();
    }
  });

  // --------------------------------------------------------------- drawing the panels
  function render() {
    const d = derived();
    board.draw();
    const sel = st.selection;
    const node = sel
      ? sel.kind === "edge" ? sel.path : sel.kind === "start" ? "" : sel.kind === "target" ? d.leaves[sel.index] ?? null : null
      : st.model.edges.length === 0 ? "" : null; // an empty tree grows from the start point
    // while dragging, the outline (coordinates of the start point and targets) waits for the drop
    if (st.preview === null) tree.render(shown(), node, d.flags);
    const hasNode = node !== null && node !== undefined;
    const paths = new Set(st.model.edges.map((e) => e.path));
    $("editor-add-l").disabled = !hasNode || paths.has(node + "L");
    $("editor-add-r").disabled = !hasNode || paths.has(node + "R");
    $("editor-delete-subtree").disabled = !hasNode || node === "";
    $("editor-undo").disabled = !history.canUndo;
    $("editor-redo").disabled = !history.canRedo;
    // Save and Run write what the board shows: the newest check must be of the model, not of a drag's preview
    const valid = st.checked && st.checked.ok && st.checked.seq === st.seq && st.seq === st.modelSeq && !st.preview;
    $("editor-save").disabled = !valid;
    $("editor-run").disabled = !valid;
    $("editor-save-note").hidden = !!valid;
    renderStatus(d);
    renderForm(formHooks);
  }

  /** One status line, the newest word on the scenario as the board shows it: the page's own note, a
   *  problem, a drag's re-evaluated pose, or the check and the live solve's pose together. */
  function renderStatus(d) {
    const c = st.checked && st.checked.seq === st.seq ? st.checked : null; // the newest edit's answer only
    const m = shown();
    const list = $("editor-problems");
    list.replaceChildren();
    const empty = m.edges.length === 0;
    // an empty tree is a start, not an error: a hint replaces the format's wording
    const onboarding = (p) => empty && (p.element.kind === "tree" || p.element.kind === "targets");
    const problems = c ? (c.problems || []).filter((p) => !onboarding(p)) : [];
    for (const [kind, items] of [["problem", problems], ["warning", c ? c.warnings || [] : []]]) {
      for (const p of items) {
        const li = document.createElement("li");
        li.className = kind;
        const b = document.createElement("button");
        b.className = "link";
        b.textContent = elementName(p.element);
        b.addEventListener("click", () => select(selectionOf(p.element)));
        li.append(b, `: ${p.message}`);
        list.appendChild(li);
      }
    }
    const hint = $("editor-tree-hint");
    hint.hidden = !empty;
    hint.textContent = empty
      ? "An empty tree: Add L child (or press l in the outline) gives the start point its first edge; a new leaf gets its target " +
        "where the edge ends. Drag the target where the leaf must reach."
      : "";
    const { text, level } = statusLine({ st, checked: c, result: d.result, empty, problems });
    $("editor-status").textContent = text;
    $("editor-status").dataset.level = level;
    if (document.body.dataset.mode === "edit") $("scenario-title").textContent = title();
  }

  /** The top bar's title in Edit mode: the file being edited and its size, as the board shows it. */
  function title() {
    const m = st.model;
    const c = st.checked && st.checked.seq === st.seq ? st.checked : null;
    const state = c ? (c.ok ? "valid" : "has problems") : "checking";
    return `Editing ${st.label} · ${m.edges.length} edges, ${m.targets.length} targets, ${m.obstacles.length} obstacles · ${state}`;
  }

  function editEdge(path, change) {
    const m = clone(st.model);
    Object.assign(m.edges.find((e) => e.path === path), change);
    commit(m, { keepSelection: true });
    if (document.activeElement === document.body) tree.focusSelected();
  }

  // --------------------------------------------------------------- controls
  function setMode(mode) {
    document.body.dataset.mode = mode;
    $("mode-run").setAttribute("aria-selected", String(mode === "run"));
    $("mode-edit").setAttribute("aria-selected", String(mode === "edit"));
    if (mode === "edit") {
      if (!st.opened) {
        st.opened = true;
        if (app.loadedRef) sock.send("editor_open", { scenario: app.loadedRef });
        else open(emptyModel(10, 8), "edited.txt");
      }
      board.resize();
    }
  }
  $("mode-run").addEventListener("click", () => setMode("run"));
  $("mode-edit").addEventListener("click", () => setMode("edit"));

  $("editor-new").addEventListener("click", () => {
    const w = Number($("editor-new-width").value), h = Number($("editor-new-height").value);
    if (!(w > 0 && h > 0)) {
      st.note = "New board: enter a width and a height above 0.";
      render();
      return;
    }
    open(emptyModel(w, h), "edited.txt");
  });
  $("editor-open").addEventListener("click", () => {
    if (app.loadedRef) sock.send("editor_open", { scenario: app.loadedRef });
  });
  $("editor-label").addEventListener("change", () => {
    const v = $("editor-label").value.trim() || "edited.txt";
    st.label = v.toLowerCase().endsWith(".txt") ? v : `${v}.txt`;
    $("editor-label").value = st.label;
    changed();
  });
  $("editor-undo").addEventListener("click", undo);
  $("editor-redo").addEventListener("click", redo);
  $("editor-save").addEventListener("click", () => {
    if (st.checked && st.checked.ok) download(st.checked.label, new Blob([st.checked.text], { type: "text/plain" }));
  });
  $("editor-run").addEventListener("click", () => {
    if (!st.checked || !st.checked.ok) return;
    setMode("run");
    runScenario(st.checked.label, st.checked.text);
  });
  $("editor-add-l").addEventListener("click", () => addChild(treeNode(), "L"));
  $("editor-add-r").addEventListener("click", () => addChild(treeNode(), "R"));
  $("editor-delete-subtree").addEventListener("click", () => removeSubtree(treeNode()));
  for (const r of document.querySelectorAll('input[name="editor-tool"]')) {
    r.addEventListener("change", () => {
      if (r.checked) st.tool = r.value;
    });
  }
  $("editor-snap").addEventListener("change", (e) => {
    st.snapOn = e.target.checked;
    board.draw();
  });
  $("editor-labels").addEventListener("change", (e) => {
    st.labels = e.target.value;
    board.draw();
  });
  $("editor-step").addEventListener("change", (e) => {
    st.gridStep = Number(e.target.value);
    board.draw();
  });
  $("editor-zoom-in").addEventListener("click", () => board.zoomBy(1.25));
  $("editor-zoom-out").addEventListener("click", () => board.zoomBy(0.8));
  $("editor-fit").addEventListener("click", () => board.fit());

  function treeNode() {
    const s = st.selection;
    if (!s) return st.model.edges.length === 0 ? "" : null; // an empty tree grows from the start point
    if (s.kind === "edge") return s.path;
    if (s.kind === "start") return "";
    if (s.kind === "target") return leafOrder(st.model.edges)[s.index] ?? null;
    return null;
  }

  /** Keyboard selection on the board: the start point, every target, every obstacle, in turn. */
  function cycle(dir) {
    const m = st.model;
    const all = [{ kind: "start" }, ...m.targets.map((_, i) => ({ kind: "target", index: i })), ...m.obstacles.map((_, i) => ({ kind: "obstacle", index: i }))];
    const i = all.findIndex((s) => st.selection && key(s) === key(st.selection));
    select(all[(i + dir + all.length) % all.length]);
  }

  function setTool(t) {
    st.tool = t;
    for (const r of document.querySelectorAll('input[name="editor-tool"]')) r.checked = r.value === t;
  }

  wireKeys({ canvas, board, undo, redo, setTool, nudge, cycle, deleteSelected, select });

  const api = {
    state: st,
    board,
    toScreen: (x, y) => {
      const p = board.toScreen(x, y);
      const r = canvas.getBoundingClientRect();
      return { x: r.left + p.x, y: r.top + p.y };
    },
    limb: () => Object.fromEntries(derived().limb),
    setMode,
    title,
  };
  window.treeikEditor = api;
  render();
  return api;
}

// ------------------------------------------------------------------ helpers
function emptyModel(w, h) {
  return { width: w, height: h, start: [round3(w / 2), round3(h / 2)], targets: [], edges: [], obstacles: [] };
}

function sameList(a, b) {
  return a.length === b.length && a.every((x, i) => x === b[i]);
}

function round6(v) {
  return Math.round(v * 1e6) / 1e6;
}


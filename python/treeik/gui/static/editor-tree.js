// The scenario editor's tree: edge paths, the left-to-right leaf order that matches leaves to targets
// (docs/format.md), adding and deleting edges with their targets, forward kinematics for drawing,
// and the outline panel (a keyboard-usable ARIA tree).

/** Paths in depth-first order (an edge, its L subtree, its R subtree): "L" < "LL" < "LR" < "R". */
export function depthFirst(paths) {
  return [...paths].sort((a, b) => (a < b ? -1 : a > b ? 1 : 0));
}

/** The leaves (edges without a child) in left-to-right order: the i-th leaf gets the i-th target. */
export function leafOrder(edges) {
  const paths = new Set(edges.map((e) => e.path));
  return depthFirst([...paths].filter((p) => !paths.has(p + "L") && !paths.has(p + "R")));
}

export function childrenOf(edges, node) {
  const paths = new Set(edges.map((e) => e.path));
  return ["L", "R"].map((s) => node + s).filter((p) => paths.has(p));
}

export function clone(model) {
  return JSON.parse(JSON.stringify(model));
}

function clamp(v, lo, hi) {
  return Math.min(hi, Math.max(lo, v));
}

/**
 * Add the edge `node + side`. A leaf that gets its first child hands its target to it; a new leaf
 * beside others gets a new target at its place in the leaf order, unless the scenario already has
 * targets waiting for leaves (then those pair up by order). Returns the new model.
 */
export function addEdge(model, node, side, where) {
  const path = node + side;
  if (path.length > 64) throw new Error("the tree is at most 64 edges deep");
  if (model.edges.some((e) => e.path === path)) throw new Error(`edge ${path} exists already`);
  if (node !== "" && !model.edges.some((e) => e.path === node)) throw new Error(`edge ${node} does not exist`);
  const m = clone(model);
  const length = Math.max(1, Math.round(Math.min(m.width, m.height) / 5));
  m.edges.push({ path, length, min: 0, max: 360 });
  const after = leafOrder(m.edges);
  if (m.targets.length < after.length) {
    const k = Math.min(after.indexOf(path), m.targets.length);
    const p = where ? where(m, path) : m.start;
    m.targets.splice(k, 0, [clamp(round3(p[0]), 0, m.width), clamp(round3(p[1]), 0, m.height)]);
  }
  return m;
}

/**
 * Delete the edge `path` and its subtree, with the targets of the leaves that go; when the parent
 * becomes a leaf it keeps the first of them.
 */
export function deleteSubtree(model, path) {
  const before = leafOrder(model.edges);
  const inside = (p) => p.startsWith(path);
  const gone = before.filter(inside);
  const k = before.indexOf(gone[0]);
  const m = clone(model);
  m.edges = m.edges.filter((e) => !inside(e.path));
  const after = leafOrder(m.edges);
  const parent = path.slice(0, -1);
  const keep = parent !== "" && after.includes(parent) ? 1 : 0;
  const drop = Math.max(0, Math.min(gone.length - keep, m.targets.length - k - keep));
  if (k >= 0) m.targets.splice(k + keep, drop);
  return m;
}

export function round3(v) {
  return Math.round(v * 1000) / 1000;
}

/** A free joint is one whose range covers a full turn. */
export function isFree(e) {
  return e.max - e.min >= 360;
}

/** The angle drawn for an edge that has no solved angle yet: mid-range, or a gentle fan when free. */
export function sketchAngle(e, siblings) {
  if (!isFree(e)) return (e.min + e.max) / 2;
  const side = e.path[e.path.length - 1];
  if (e.path.length === 1) return side === "L" ? 150 : 210;
  if (siblings < 2) return 0;
  return side === "L" ? 30 : -30;
}

/**
 * Forward kinematics (docs/format.md: direction d points along (sin d, cos d); d = parent's d + angle).
 * Returns Map path -> {x1, y1, x2, y2, dir, parentDir}; edges without a parent are left out.
 */
export function kinematics(model, angles) {
  const out = new Map();
  const rad = Math.PI / 180;
  const byPath = new Map(model.edges.map((e) => [e.path, e]));
  for (const path of depthFirst(byPath.keys())) {
    const e = byPath.get(path);
    const parent = path.slice(0, -1);
    let x, y, parentDir;
    if (parent === "") {
      [x, y] = model.start;
      parentDir = 0;
    } else {
      const p = out.get(parent);
      if (!p) continue;
      x = p.x2;
      y = p.y2;
      parentDir = p.dir;
    }
    const siblings = (byPath.has(parent + "L") ? 1 : 0) + (byPath.has(parent + "R") ? 1 : 0);
    const a = angles.has(path) ? angles.get(path) : sketchAngle(e, siblings);
    const dir = parentDir + a;
    out.set(path, {
      x1: x,
      y1: y,
      x2: x + e.length * Math.sin(dir * rad),
      y2: y + e.length * Math.cos(dir * rad),
      dir,
      parentDir,
      angle: a,
    });
  }
  return out;
}

function fmt(v) {
  return Number.isFinite(v) ? String(Math.round(v * 1000) / 1000) : "?";
}

/**
 * The outline: the start point, then every edge depth-first, indented by depth; a leaf shows the
 * target it must reach. Arrow keys move the selection (Left: parent, Right: first child), Home/End,
 * Delete removes the selected subtree, "l" and "r" add a child.
 */
export class TreeOutline {
  constructor(root, hooks) {
    this.root = root;
    this.hooks = hooks; // {select(node), addChild(node, side), deleteSubtree(path)}
    this.nodes = [];
    this.selected = null;
    root.setAttribute("role", "tree");
    root.setAttribute("aria-label", "Tree of edges (select a node to add children or edit the edge)");
    root.addEventListener("keydown", (e) => this.key(e));
    root.addEventListener("click", (e) => {
      const li = e.target.closest("[data-node]");
      if (li) this.hooks.select(li.dataset.node);
    });
  }

  /** Redraw for `model`; `selected` is an edge path, "" for the start point, or null; `flags` maps
   * element keys ("edge:LR", "target:2", "targets", "tree") to "problem" or "warning". */
  render(model, selected, flags) {
    if (model === this.model && flags === this.flags) return this.reselect(selected);
    this.model = model;
    this.flags = flags;
    const leaves = leafOrder(model.edges);
    const leafIndex = new Map(leaves.map((p, i) => [p, i]));
    const byPath = new Map(model.edges.map((e) => [e.path, e]));
    const nodes = ["", ...depthFirst(byPath.keys())];
    this.nodes = nodes;
    this.selected = selected;
    const hadFocus = this.root.contains(document.activeElement);
    this.root.replaceChildren();
    for (const node of nodes) {
      const li = document.createElement("li");
      li.dataset.node = node;
      li.setAttribute("role", "treeitem");
      li.setAttribute("aria-level", String(node.length + 1));
      li.setAttribute("aria-selected", String(node === selected));
      li.tabIndex = node === (selected ?? "") ? 0 : -1;
      li.style.paddingLeft = `${6 + node.length * 16}px`;
      const name = document.createElement("span");
      name.className = "node-name";
      const info = document.createElement("span");
      info.className = "node-info";
      if (node === "") {
        name.textContent = "start";
        info.textContent = `(${fmt(model.start[0])}, ${fmt(model.start[1])}) · ${leaves.length} leaves, ${model.targets.length} targets`;
        if (flags.get("targets") || flags.get("tree")) li.classList.add(flags.get("targets") || flags.get("tree"));
      } else {
        const e = byPath.get(node);
        name.textContent = node;
        info.textContent = `length ${fmt(e.length)} · ${isFree(e) ? "free" : `${fmt(e.min)}…${fmt(e.max)}°`}`;
        const k = leafIndex.has(node) ? leafIndex.get(node) : -1;
        if (k >= 0) {
          const reach = document.createElement("span");
          reach.className = "node-target";
          const t = model.targets[k];
          reach.textContent = t ? `→ target ${k + 1} (${fmt(t[0])}, ${fmt(t[1])})` : "→ no target";
          if (!t) reach.classList.add("missing");
          info.append(" ", reach);
          const tf = flags.get(`target:${k}`);
          if (tf) li.classList.add(tf);
        }
        const f = flags.get(`edge:${node}`);
        if (f) li.classList.add(f);
      }
      if (li.classList.contains("problem")) li.setAttribute("aria-invalid", "true");
      li.append(name, " ", info);
      li.setAttribute("aria-label", `${node === "" ? "start point" : `edge ${node}`}: ${info.textContent}`);
      this.root.appendChild(li);
    }
    if (hadFocus) this.focusSelected();
  }

  /** Only the selection changed: move aria-selected and the roving tabindex. */
  reselect(selected) {
    if (selected === this.selected) return;
    const hadFocus = this.root.contains(document.activeElement);
    for (const node of [this.selected ?? "", selected ?? ""]) {
      const li = this.root.querySelector(`[data-node="${node}"]`);
      if (!li) continue;
      const on = node === (selected ?? "");
      li.setAttribute("aria-selected", String(node === selected));
      li.tabIndex = on ? 0 : -1;
    }
    this.selected = selected;
    if (hadFocus) this.focusSelected();
  }

  focusSelected() {
    const li = this.root.querySelector(`[data-node="${this.selected ?? ""}"]`);
    if (li) li.focus();
  }

  key(e) {
    const cur = this.selected ?? "";
    const i = this.nodes.indexOf(cur);
    let next = null;
    switch (e.key) {
      case "ArrowDown":
        next = this.nodes[Math.min(this.nodes.length - 1, i + 1)];
        break;
      case "ArrowUp":
        next = this.nodes[Math.max(0, i - 1)];
        break;
      case "ArrowLeft":
        if (cur !== "") next = cur.slice(0, -1);
        break;
      case "ArrowRight":
        next = this.nodes.find((n) => n.length === cur.length + 1 && n.startsWith(cur)) ?? null;
        break;
      case "Home":
        next = "";
        break;
      case "End":
        next = this.nodes[this.nodes.length - 1];
        break;
      case "Delete":
      case "Backspace":
        if (cur !== "") this.hooks.deleteSubtree(cur);
        e.preventDefault();
        return;
      case "l":
      case "r":
        this.hooks.addChild(cur, e.key.toUpperCase());
        e.preventDefault();
        return;
      default:
        return;
    }
    e.preventDefault();
    if (next !== null && next !== undefined) {
      this.hooks.select(next);
      this.focusSelected();
    }
  }
}

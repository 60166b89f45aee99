// The Edit mode's form: the fields of the selected element (the board, the start point, a target,
// an obstacle or an edge), its actions and its problem line. Each change becomes a new model
// through the page module's `commit`, so it can be undone like a drag on the board.

import { clone, isFree, leafOrder } from "./editor-tree.js";

const $ = (id) => document.getElementById(id);

/** Draw the form for `h.st.selection`, keeping a field being typed in and following a drag.
 *  `h`: `{st, shown, commit, editEdge, deleteSelected, removeSubtree}` of the page module. */
export function renderForm(h) {
  const { st } = h;
  const sel = st.selection;
  const m = h.shown();
  const f = $("editor-form");
  const actions = $("editor-form-actions");
  if (f.contains(document.activeElement) && st.preview === null && f.dataset.for === selKey(sel)) {
    // keep the field being typed in; only refresh the problem line
  } else if (st.preview !== null && f.dataset.for === selKey(sel)) {
    // a drag: the dragged element's fields follow it
    for (const input of f.querySelectorAll("input")) {
      const v = fieldValue(m, sel, input.name);
      if (v !== undefined) input.value = String(v);
    }
  } else {
    f.replaceChildren();
    actions.replaceChildren();
    f.dataset.for = selKey(sel);
    const fields = [];
    let title = "board";
    if (!sel) fields.push(["width", "Board width", m.width], ["height", "Board height", m.height]);
    else if (sel.kind === "start") {
      title = "start point";
      fields.push(["x", "Start x", m.start[0]], ["y", "Start y", m.start[1]]);
    } else if (sel.kind === "target") {
      const leaf = leafOrder(m.edges)[sel.index];
      title = `target ${sel.index + 1}${leaf ? ` (leaf ${leaf})` : " (no leaf)"}`;
      fields.push(["x", "Target x", m.targets[sel.index][0]], ["y", "Target y", m.targets[sel.index][1]]);
      actions.append(button("Delete target", h.deleteSelected));
    } else if (sel.kind === "obstacle") {
      title = `obstacle ${sel.index + 1}`;
      const o = m.obstacles[sel.index];
      fields.push(["x1", "x1", o[0]], ["y1", "y1", o[1]], ["x2", "x2", o[2]], ["y2", "y2", o[3]]);
      actions.append(button("Delete obstacle", h.deleteSelected));
    } else if (sel.kind === "edge") {
      const e = m.edges.find((x) => x.path === sel.path);
      title = `edge ${sel.path}`;
      fields.push(["length", "Length", e.length], ["min", "Joint min (°)", e.min], ["max", "Joint max (°)", e.max]);
      actions.append(
        button("Free joint (0…360)", () => h.editEdge(sel.path, { min: 0, max: 360 })),
        button("Delete subtree", () => h.removeSubtree(sel.path)),
      );
    }
    $("editor-selected-name").textContent = title;
    for (const [name, label, value] of fields) {
      const l = document.createElement("label");
      l.className = "field";
      const span = document.createElement("span");
      span.textContent = label;
      const input = document.createElement("input");
      input.type = "number";
      input.step = "any";
      input.id = `editor-field-${name}`;
      input.name = name;
      input.value = String(value);
      input.addEventListener("change", () => formChanged(h, sel, name, input, l));
      l.append(span, input);
      f.appendChild(l);
    }
    if (sel && sel.kind === "edge") {
      const e = m.edges.find((x) => x.path === sel.path);
      const p = document.createElement("p");
      p.className = "hint field wide";
      p.textContent = isFree(e)
        ? "A free joint: any angle. Angle 0 continues the parent's direction (the dashed line at the joint)."
        : "The wedge at the joint is the allowed range; angle 0 continues the parent's direction (dashed).";
      f.appendChild(p);
    }
  }
  const problem = (st.checked?.problems || []).concat(st.checked?.warnings || []).find((p) => sameElement(p.element, sel));
  const box = $("editor-form-problem");
  box.hidden = !problem;
  box.textContent = problem ? problem.message : "";
}

function fieldValue(m, sel, name) {
  if (!sel) return m[name];
  const xy = { x: 0, y: 1 }[name];
  if (sel.kind === "start") return m.start[xy];
  if (sel.kind === "target") return m.targets[sel.index]?.[xy];
  if (sel.kind === "obstacle") return m.obstacles[sel.index]?.[["x1", "y1", "x2", "y2"].indexOf(name)];
  return undefined;
}

function formChanged(h, sel, name, input, label) {
  const v = Number(input.value);
  if (input.value.trim() === "" || !Number.isFinite(v)) {
    label.classList.add("invalid");
    return;
  }
  label.classList.remove("invalid");
  const m = clone(h.st.model);
  if (!sel) m[name] = v;
  else if (sel.kind === "start") m.start[name === "x" ? 0 : 1] = v;
  else if (sel.kind === "target") m.targets[sel.index][name === "x" ? 0 : 1] = v;
  else if (sel.kind === "obstacle") m.obstacles[sel.index][["x1", "y1", "x2", "y2"].indexOf(name)] = v;
  else if (sel.kind === "edge") return h.editEdge(sel.path, { [name]: v });
  h.commit(m, { keepSelection: true });
}

export function key(el) {
  if (el.kind === "target" || el.kind === "obstacle") return `${el.kind}:${el.index}`;
  if (el.kind === "edge") return `edge:${el.path}`;
  return el.kind;
}

export function selKey(sel) {
  return sel ? key(sel) : "board";
}

export function sameElement(el, sel) {
  if (!sel) return el.kind === "board";
  if (el.kind === "targets" && sel.kind === "target") return true;
  return key(el) === key(sel);
}

function button(text, fn) {
  const b = document.createElement("button");
  b.type = "button";
  b.textContent = text;
  b.addEventListener("click", fn);
  return b;
}

// Run mode's scenario choice: the grouped list (command line, bundled, uploaded), the
// error box under it and the one-line summary of a scenario.

import { $ } from "./page.js";
import { num } from "./stats.js";

export function scenarioError(message, line) {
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

export function clearScenarioError() {
  $("scenario-error").hidden = true;
  $("scenario-error").replaceChildren();
}

export function addChoice(app, ref, label) {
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

export function buildScenarioChoice(app, list) {
  const select = $("scenario-select");
  select.replaceChildren();
  const groups = { cli: "Command line", bundled: "Bundled", upload: "Uploaded" };
  for (const [source, label] of Object.entries(groups)) {
    const g = document.createElement("optgroup");
    g.label = label;
    g.dataset.source = source;
    select.appendChild(g);
  }
  for (const ref of list.scenarios) addChoice(app, ref, ref.source === "cli" ? `${ref.name} (command line)` : ref.name);
  select.value = `${list.default.source}:${list.default.name}`;
}

export function summaryText(sc) {
  return `${sc.dof} edges, ${sc.leaves.length} leaves, depth ${sc.depth}, ${sc.obstacles.length} obstacles, ` +
    `board ${num(sc.width)} × ${num(sc.height)}`;
}

// The Edit mode's words on the scenario: the status line under the board (the page's own note, a
// problem, a drag's re-evaluated pose, or the check and the live solve's pose together) and how
// an element of the scenario is named in the problem list.

/** `{text, level}` of the status line. `st` is the editor's state, `checked` the newest edit's
 *  `editor_checked` (or null), `result` the pose the board shows, `empty` whether the tree has no
 *  edge, `problems` the problems listed. */
export function statusLine({ st, checked: c, result: r, empty, problems }) {
  const s = st.solved && st.solved.seq === st.seq ? st.solved : null;
  if (st.note) return { text: st.note, level: "problem" };
  if (st.preview) {
    const text = c && c.pose_problem ? `Moving: ${c.pose_problem}` : r && !r.exact ? `Moving: the pose has ${poseText(r)}.` : "Moving…";
    return { text, level: "" };
  }
  if (st.waiting || !c) return { text: "Checking the edit…", level: "" };
  if (empty) return { text: "Empty tree: add the first edge (see the hint above).", level: "" };
  if (!c.ok) return { text: `${plural(problems.length || 1, "problem")}: not solved until fixed (listed below).`, level: "problem" };
  const sum = c.summary;
  const valid = `Valid: ${sum.edges} edges, ${sum.leaves.length} leaves, depth ${sum.depth}, ${sum.obstacles} obstacles`;
  if (s && (s.status === "too-large" || s.status === "failed")) return { text: `${valid}. ${s.message}`, level: "" };
  if (!s) return { text: `${valid}. Live solve: solving…`, level: "" };
  const how = `${s.evaluations.toLocaleString("en-US")} evaluation${s.evaluations === 1 ? "" : "s"}, ${plural(s.generations, "generation")}`;
  const stop = { "max-evaluations": ", evaluation budget reached", "time-limit": ", time budget reached" }[s.reason] || "";
  if (s.status === "exact") {
    return { text: `${valid}. Live solve: exact pose, every leaf on its target, no violations (${how}).`, level: "good" };
  }
  return { text: `${valid}. Live solve: best pose, ${poseText(r || s)} (${how}${stop}).`, level: "" };
}

/** "score S, N violations (edges …), max distance D" of an evaluated pose. */
export function poseText(r) {
  const crossing = r.paths && r.edge_violations ? r.paths.filter((_, i) => r.edge_violations[i] > 0) : [];
  const dist = r.max_distance !== undefined ? `, max distance ${fmt(r.max_distance)}` : "";
  return `score ${fmt(r.score)}, ${plural(r.violations, "violation")}${crossing.length ? ` (edges ${crossing.join(", ")})` : ""}${dist}`;
}

/** What a problem's element selects on the board (null: nothing to select). */
export function selectionOf(el) {
  if (el.kind === "target" || el.kind === "obstacle") return { kind: el.kind, index: el.index };
  if (el.kind === "edge") return { kind: "edge", path: el.path };
  if (el.kind === "start" || el.kind === "targets" || el.kind === "tree") return { kind: "start" };
  return null;
}

/** How the problem list names an element. */
export function elementName(el) {
  switch (el.kind) {
    case "board":
      return `Board ${el.field}`;
    case "start":
      return "Start point";
    case "target":
      return `Target ${el.index + 1}`;
    case "targets":
      return "Targets";
    case "obstacle":
      return `Obstacle ${el.index + 1}`;
    case "edge":
      return `Edge ${el.path}`;
    case "tree":
      return "Tree";
    default:
      return "Scenario";
  }
}

export function plural(n, word) {
  return `${n} ${word}${n === 1 ? "" : "s"}`;
}

export function fmt(v) {
  if (v === null || v === undefined) return "–";
  if (v === 0) return "0";
  return Math.abs(v) >= 1e-3 ? String(Number(v.toPrecision(6))) : v.toExponential(3);
}

// Track mode by keyboard: the board takes the focus; N and P select a target or the start point in
// turn, the arrow keys move it (Shift: ten steps), Escape lets go of the selection. A move is the
// mouse drag's message (`track_drag`), sent through Track mode's own one-in-flight queue, so keys
// held down never queue work on the server.

const $ = (id) => document.getElementById(id);

/** One step of a move: a round power of ten, about a fiftieth of the board's larger side. */
export function keyStep(width, height) {
  return 10 ** Math.floor(Math.log10(Math.max(width, height) / 50));
}

export function mountTrackKeys({ sock }) {
  const track = window.treeikTrack;
  if (!track) return;
  const { st, board } = track;
  const canvas = board.canvas;
  canvas.tabIndex = 0;
  canvas.setAttribute("role", "application");
  canvas.setAttribute(
    "aria-label",
    "Track board: drag a target or the start point, or press N or P to select one and the arrow keys to move it",
  );
  canvas.setAttribute("aria-describedby", "track-key-status");
  const status = document.createElement("p");
  status.id = "track-key-status";
  status.className = "hint track-only";
  status.setAttribute("role", "status");
  status.textContent = "Keyboard: focus the board, N / P select a target or the start point, arrow keys move it (Shift: ten steps).";
  document.querySelector(".board-card").appendChild(status);

  const kb = { what: null, point: null }; // the selection, and where the keys have put it (until the motion takes it back)

  function current(what) {
    const f = st.frames.length > 0 ? st.frames[st.frames.length - 1] : null;
    const sc = st.loaded.scenario;
    const p = what === "start" ? (f ? f.start : sc.start) : (f ? f.targets : sc.targets)[what];
    return [p[0], p[1]];
  }

  function name(what) {
    return what === "start" ? "the start point" : `target ${what + 1}`;
  }

  function show() {
    board.selected = kb.what === null ? null : kb.what === "start" ? { kind: "start" } : { kind: "target", index: kb.what };
    board.draw();
    if (kb.what === null) return;
    const [x, y] = kb.point ?? current(kb.what);
    status.textContent = `Selected ${name(kb.what)} at (${x.toFixed(3)}, ${y.toFixed(3)}): arrow keys move it, N / P select another, Escape lets go.`;
  }

  function select(dir) {
    const n = st.loaded.scenario.targets.length;
    const order = [...Array(n).keys(), "start"];
    const i = kb.what === null ? (dir > 0 ? -1 : order.length) : order.indexOf(kb.what);
    kb.what = order[(i + dir + order.length) % order.length];
    kb.point = null;
    show();
  }

  function move(dx, dy, big) {
    if (kb.what === null) select(1);
    const sc = st.loaded.scenario;
    const step = keyStep(sc.width, sc.height) * (big ? 10 : 1);
    const [x, y] = kb.point ?? current(kb.what);
    const clamp = (v, hi) => Math.min(hi, Math.max(0, Math.round((v) * 1e6) / 1e6));
    kb.point = [clamp(x + dx * step, sc.width), clamp(y + dy * step, sc.height)];
    st.shown = null; // a move works on the live frame, as a drag does
    const msg = { what: kb.what, point: kb.point.slice() };
    if (st.inFlight) st.pending = msg; // Track mode sends it when the frame in flight arrives
    else if (sock.send("track_drag", { target: msg.what, x: msg.point[0], y: msg.point[1] })) st.inFlight = true;
    show();
  }

  canvas.addEventListener("keydown", (e) => {
    if (!st.loaded || e.ctrlKey || e.metaKey || e.altKey) return;
    const arrows = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] };
    if (arrows[e.key]) move(...arrows[e.key], e.shiftKey);
    else if (e.key === "n" || e.key === "N") select(e.shiftKey ? -1 : 1);
    else if (e.key === "p" || e.key === "P") select(-1);
    else if (e.key === "Escape") {
      kb.what = kb.point = null;
      show();
    } else return;
    e.preventDefault();
  });
  canvas.addEventListener("pointerdown", () => {
    kb.point = null; // the mouse takes over
  });
  sock.on("track_loaded", () => {
    kb.what = kb.point = null;
    board.selected = null;
  });
  $("track-release").addEventListener("click", () => {
    kb.point = null; // released: the motion moves the points again
  });
}

// Edit mode's keys: undo and redo anywhere on the page, and on the board the tools
// (v t o h), arrows (nudge), n / p (cycle the selection), Delete, zoom (+ - 0) and Escape.

/** Listen for Edit mode's keys; the handlers are the editor's own. */
export function wireKeys({ canvas, board, undo, redo, setTool, nudge, cycle, deleteSelected, select }) {
  document.addEventListener("keydown", (e) => {
    if (document.body.dataset.mode !== "edit") return;
    const typing = e.target.closest && e.target.closest("input, select, textarea");
    const mod = e.ctrlKey || e.metaKey;
    if (mod && !typing) {
      const k = e.key.toLowerCase();
      if (k === "z" && !e.shiftKey) {
        undo();
        e.preventDefault();
      } else if ((k === "z" && e.shiftKey) || k === "y") {
        redo();
        e.preventDefault();
      }
      return;
    }
    if (e.target !== canvas || mod) return;
    const tools = { v: "select", t: "target", o: "obstacle", h: "pan" };
    const arrows = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] };
    if (tools[e.key]) setTool(tools[e.key]);
    else if (arrows[e.key]) nudge(...arrows[e.key]);
    else if (e.key === "n" || e.key === "p") cycle(e.key === "n" ? 1 : -1);
    else if (e.key === "Delete" || e.key === "Backspace") deleteSelected();
    else if (e.key === "+" || e.key === "=") board.zoomBy(1.25);
    else if (e.key === "-") board.zoomBy(0.8);
    else if (e.key === "0") board.fit();
    else if (e.key === "Escape") {
      board.cancel();
      select(null);
    } else return;
    e.preventDefault();
  });
}

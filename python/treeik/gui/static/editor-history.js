// The Edit mode's undo history: the models before the present one (at most `limit`) and the ones
// undone since the last edit. The models are never changed in place, so keeping them is enough.

export class History {
  constructor(limit) {
    this.limit = limit;
    this.past = [];
    this.future = [];
  }

  /** `present` gives way to a new model: it can be undone to, and nothing can be redone any more. */
  push(present) {
    this.past.push(present);
    if (this.past.length > this.limit) this.past.shift();
    this.future = [];
  }

  /** The model before `present`, or null when there is none; `present` can then be redone to. */
  undo(present) {
    if (this.past.length === 0) return null;
    this.future.push(present);
    return this.past.pop();
  }

  /** The model undone last, or null when there is none; `present` can then be undone to. */
  redo(present) {
    if (this.future.length === 0) return null;
    this.past.push(present);
    return this.future.pop();
  }

  get canUndo() {
    return this.past.length > 0;
  }

  get canRedo() {
    return this.future.length > 0;
  }
}

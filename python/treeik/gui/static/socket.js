// One WebSocket per browser tab = one run on the server (protocol in docs/gui.md).

export class RunSocket {
  constructor(url) {
    this.url = url;
    this.handlers = new Map();
    this.ws = null;
  }

  /** Register a handler for server messages of one type ("*" sees every message). */
  on(type, fn) {
    if (!this.handlers.has(type)) this.handlers.set(type, []);
    this.handlers.get(type).push(fn);
    return this;
  }

  emit(type, payload) {
    for (const fn of this.handlers.get(type) || []) fn(payload);
  }

  connect() {
    this.ws = new WebSocket(this.url);
    this.ws.addEventListener("open", () => this.emit("open", {}));
    this.ws.addEventListener("close", (ev) => this.emit("close", { code: ev.code, reason: ev.reason }));
    this.ws.addEventListener("message", (ev) => {
      let msg;
      try {
        msg = JSON.parse(ev.data);
      } catch {
        this.emit("error", { type: "error", message: "the server sent a message that is not JSON" });
        return;
      }
      this.emit("*", msg);
      this.emit(msg.type, msg);
    });
  }

  get open() {
    return this.ws !== null && this.ws.readyState === WebSocket.OPEN;
  }

  /** Send one message: {type, ...fields}. Returns false when the socket is not open. */
  send(type, fields = {}) {
    if (!this.open) return false;
    this.ws.send(JSON.stringify({ type, ...fields }));
    return true;
  }
}

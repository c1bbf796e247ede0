// live.js: the WebSocket to /api/ws. Reconnects by itself with a capped
// back-off, re-sends the log subscription after every reconnect, and shows
// its state on #conn-state: connected / reconnecting (lost, retrying) /
// offline (not reachable for a while, still retrying, more slowly).
// A socket that goes silent while the mission runs (a Wi-Fi link that
// dropped without a FIN) is closed and reopened by a watchdog: the server
// sends every running tick's telemetry, so silence means a dead link.

const OFFLINE_AFTER_FAILS = 4;
const SILENT_MS = 5000;
const CONNECT_TIMEOUT_MS = 8000;

export class Live {
  constructor({ onTelemetry, onLog, onEvent, onState, onAuthCheck }) {
    this.handlers = { onTelemetry, onLog, onEvent, onState, onAuthCheck };
    this.subscription = null;
    this.fails = 0;
    this.ws = null;
    this.lastMessage = 0;
    this.expectTraffic = true;
    this.state = "offline";
    this.stopped = false;
    setInterval(() => this.watchdog(), 1000);
  }

  url() {
    const u = new URL("api/ws", document.baseURI);
    u.protocol = u.protocol === "https:" ? "wss:" : "ws:";
    return u.href;
  }

  setState(state) {
    if (state === this.state) return;
    this.state = state;
    this.handlers.onState?.(state);
  }

  connect() {
    if (this.stopped) return;
    const ws = new WebSocket(this.url());
    this.ws = ws;
    this.connectStarted = Date.now();
    ws.onopen = () => {
      this.fails = 0;
      this.lastMessage = Date.now();
      this.setState("connected");
      if (this.subscription) this.sendSubscription();
    };
    ws.onmessage = (ev) => {
      this.lastMessage = Date.now();
      let msg;
      try {
        msg = JSON.parse(ev.data);
      } catch {
        return;
      }
      if (msg.type === "telemetry") this.handlers.onTelemetry?.(msg.data);
      else if (msg.type === "log") this.handlers.onLog?.(msg.data);
      else if (msg.type === "event") this.handlers.onEvent?.(msg.data);
    };
    ws.onclose = () => this.lost(ws);
  }

  /** The socket closed, or the watchdog gave up on it: retry. */
  lost(ws) {
    if (this.ws !== ws) return;
    this.ws = null;
    this.fails += 1;
    this.setState(this.fails >= OFFLINE_AFTER_FAILS ? "offline" : "reconnecting");
    // A refused upgrade looks like any other close: ask over HTTP whether
    // the token is the problem before retrying for ever.
    if (this.fails >= 2) this.handlers.onAuthCheck?.();
    const delay = Math.min(500 * 2 ** Math.min(this.fails - 1, 4), 5000);
    setTimeout(() => this.connect(), delay);
  }

  /** Whether the server should be sending telemetry (mission not over). */
  setExpectTraffic(yes) {
    this.expectTraffic = yes;
  }

  watchdog() {
    const ws = this.ws;
    if (!ws) return;
    const silent = ws.readyState === WebSocket.OPEN && this.expectTraffic
      && Date.now() - this.lastMessage > SILENT_MS;
    const stuck = ws.readyState === WebSocket.CONNECTING
      && Date.now() - this.connectStarted > CONNECT_TIMEOUT_MS;
    if (silent || stuck) {
      ws.onclose = null;
      ws.close();
      this.lost(ws);
    }
  }

  /** {components: [...], level}; kept and re-sent after every reconnect. */
  subscribe(logs) {
    this.subscription = logs;
    this.sendSubscription();
  }

  sendSubscription() {
    if (this.ws?.readyState === WebSocket.OPEN && this.subscription) {
      this.ws.send(JSON.stringify({ type: "subscribe", logs: this.subscription }));
    }
  }

  /** Sends the E-STOP over the open socket; whether it could. */
  sendEstop() {
    if (this.ws?.readyState !== WebSocket.OPEN) return false;
    this.ws.send(JSON.stringify({ type: "estop" }));
    return true;
  }

  stop() {
    this.stopped = true;
    this.ws?.close();
  }
}

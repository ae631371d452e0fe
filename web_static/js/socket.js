// A WebSocket that reconnects by itself with capped exponential back-off and jitter
// (0.5 s, 1 s, 2 s, ... up to 15 s), reporting its state so the page can show it plainly.
// The owner resumes its own protocol in onOpen (e.g. `resume since_seq`, re-subscribe).

const BASE_DELAY_MS = 500;
const MAX_DELAY_MS = 15000;
const PING_EVERY_MS = 20000;
// A connection that stayed up this long resets the back-off.
const STABLE_AFTER_MS = 5000;

export class ReconnectingSocket {
  // urlFn() -> URL (re-evaluated on every attempt, so a new key is picked up).
  // handlers: onOpen(sock), onMessage(obj), onState({state, attempt, retryInMs, code, reason})
  constructor(urlFn, handlers) {
    this.urlFn = urlFn;
    this.h = handlers;
    this.ws = null;
    this.attempt = 0;
    this.closedByUs = false;
    this.retryTimer = null;
    this.pingTimer = null;
    this.openedAt = 0;
    this.state = 'idle';
    this.onOnline = () => { if (this.state === 'waiting') this.reconnectNow(); };
    window.addEventListener('online', this.onOnline);
    this.connect();
  }

  connect() {
    clearTimeout(this.retryTimer);
    this.retryTimer = null;
    if (this.closedByUs) return;
    this.setState('connecting');
    let ws;
    try {
      ws = new WebSocket(this.urlFn());
    } catch (e) {
      this.scheduleRetry(0, String(e));
      return;
    }
    this.ws = ws;
    ws.onopen = () => {
      if (ws !== this.ws) return;
      this.openedAt = Date.now();
      this.setState('open');
      clearInterval(this.pingTimer);
      this.pingTimer = setInterval(() => this.send({ op: 'ping' }), PING_EVERY_MS);
      if (this.h.onOpen) this.h.onOpen(this);
    };
    ws.onmessage = ev => {
      if (ws !== this.ws) return;
      let msg;
      try { msg = JSON.parse(ev.data); } catch { return; }
      if (this.h.onMessage) this.h.onMessage(msg);
    };
    ws.onclose = ev => {
      if (ws !== this.ws) return;
      clearInterval(this.pingTimer);
      this.ws = null;
      if (this.closedByUs) { this.setState('closed'); return; }
      if (this.openedAt && Date.now() - this.openedAt > STABLE_AFTER_MS) this.attempt = 0;
      this.openedAt = 0;
      // 1000 after a `deleted` event: the owner decides (it closes us); otherwise retry.
      this.scheduleRetry(ev.code, ev.reason);
    };
    // onerror is always followed by onclose; nothing to do here.
    ws.onerror = () => {};
  }

  scheduleRetry(code, reason) {
    const exp = Math.min(MAX_DELAY_MS, BASE_DELAY_MS * 2 ** this.attempt);
    const delay = Math.round(exp * (0.75 + Math.random() * 0.5));
    this.attempt += 1;
    this.retryAt = Date.now() + delay;
    this.setState('waiting', { code, reason, retryInMs: delay });
    this.retryTimer = setTimeout(() => this.connect(), delay);
  }

  reconnectNow() {
    if (this.closedByUs) return;
    if (this.ws) { const old = this.ws; this.ws = null; closeQuietly(old); }
    this.connect();
  }

  send(obj) {
    if (this.ws && this.ws.readyState === WebSocket.OPEN) {
      this.ws.send(JSON.stringify(obj));
      return true;
    }
    return false;
  }

  close() {
    this.closedByUs = true;
    clearTimeout(this.retryTimer);
    clearInterval(this.pingTimer);
    window.removeEventListener('online', this.onOnline);
    if (this.ws) { const ws = this.ws; this.ws = null; closeQuietly(ws); }
    this.setState('closed');
  }

  setState(state, extra = {}) {
    this.state = state;
    if (this.h.onState) this.h.onState({ state, attempt: this.attempt, ...extra });
  }
}

// Closing a socket that is still connecting makes Chromium log a console error; let such a
// socket finish its handshake and close it then.
function closeQuietly(ws) {
  ws.onmessage = null;
  ws.onclose = null;
  ws.onerror = () => {};
  if (ws.readyState === WebSocket.CONNECTING) ws.onopen = () => ws.close(1000);
  else { ws.onopen = null; if (ws.readyState === WebSocket.OPEN) ws.close(1000); }
}

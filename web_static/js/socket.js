// A WebSocket that reconnects by itself with capped exponential back-off and jitter
// (0.5 s, 1 s, 2 s, ... up to 15 s), reporting its state so the page can show it plainly.
// The owner resumes its own protocol in onOpen (e.g. `resume since_seq`, re-subscribe).

export const BASE_DELAY_MS = 500;
export const MAX_DELAY_MS = 15000;
const PING_EVERY_MS = 20000;
// A connection that stayed up this long resets the back-off.
export const STABLE_AFTER_MS = 5000;

// Milliseconds to wait before reconnect attempt number `attempt` (0 = the first retry):
// BASE_DELAY_MS · 2^attempt capped at MAX_DELAY_MS, times a jitter factor in [0.75, 1.25)
// (random() in [0, 1)), so that many pages dropped together do not come back in step.
export function backoffDelay(attempt, random = Math.random) {
  const n = Math.max(0, Math.floor(attempt));
  const exp = Math.min(MAX_DELAY_MS, BASE_DELAY_MS * 2 ** Math.min(n, 30));
  return Math.round(exp * (0.75 + random() * 0.5));
}

// The attempt count to continue from after a connection closed: a connection that stayed open
// longer than STABLE_AFTER_MS starts the back-off again (openedAtMs 0: it never opened).
export function attemptsAfterClose(attempt, openedAtMs, nowMs) {
  return openedAtMs && nowMs - openedAtMs > STABLE_AFTER_MS ? 0 : attempt;
}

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
      this.attempt = attemptsAfterClose(this.attempt, this.openedAt, Date.now());
      this.openedAt = 0;
      // 1000 after a `deleted` event: the owner decides (it closes us); otherwise retry.
      this.scheduleRetry(ev.code, ev.reason);
    };
    // onerror is always followed by onclose; nothing to do here.
    ws.onerror = () => {};
  }

  scheduleRetry(code, reason) {
    const delay = backoffDelay(this.attempt);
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

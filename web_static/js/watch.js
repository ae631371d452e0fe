// The watched twin: its own stream (/api/v1/twins/{id}/stream) feeding the charts, instruments
// and RSR read-outs; history back-filled from GET /telemetry when it is picked (and when the
// window grows); `resume since_seq` after every reconnect so no frame is lost or doubled; the
// twin view polled for metrics, status and configuration.

import { api, wsUrl } from './api.js';
import { ReconnectingSocket } from './socket.js';
import { TelemetryBuffer } from './series.js';
import { fmtClock } from './charts.js';
import { $, fmt, fmtPct, fmtKn, seaLabel, modeLabel, setText, short } from './format.js';
import { MeasuredPanel, isMeasured } from './measured.js';
import { SeaPanel } from './sea.js';

const POLL_MS = 1000;
const LIVE_MS = 100;
// Seconds of history the server holds (its --history-s), learnt from the first answer; the
// server clamps a longer last_s to it.
let historyS = Infinity;
const EVENT_LOG_MAX = 40;

export class Watch {
  constructor(app, charts, instruments) {
    this.app = app;
    this.charts = charts;
    this.instruments = instruments;
    this.id = null;
    this.view = null;
    this.buffer = null;
    this.socket = null;
    this.lastFrame = null;
    this.wallSamples = [];
    this.pollTimer = null;
    this.liveTimer = null;
    this.backfilledS = 0;
    this.generation = 0;
    this.measuredPanel = new MeasuredPanel();
    this.seaPanel = new SeaPanel();
  }

  get windowS() { return this.charts.windowS; }

  async start(id) {
    this.stop();
    const gen = ++this.generation;
    this.id = id;
    this.reconnects = 0;
    this.buffer = new TelemetryBuffer();
    this.charts.attach(this.buffer);
    this.clearEvents();
    this.setHeader({ id, name: id, status: '…' });
    // 1. the twin view (configuration, limits); 2. the history of the chart window;
    // 3. the stream, resuming right after the last frame of the history.
    try {
      const { data } = await api.getTwin(id);
      if (gen !== this.generation) return;
      this.applyView(data);
    } catch (e) {
      if (gen !== this.generation) return;
      this.app.onWatchLost(id, e.status === 404 ? `Twin ${id} does not exist.` : `Could not read ${id}: ${e.describe ? e.describe() : e}`);
      return;
    }
    await this.backfill(this.windowS, gen);
    if (gen !== this.generation) return;
    this.loadEvents(gen);
    this.socket = new ReconnectingSocket(() => wsUrl(`/api/v1/twins/${encodeURIComponent(id)}/stream`), {
      onOpen: s => {
        if (this.buffer.lastSeq !== null) s.send({ op: 'resume', since_seq: this.buffer.lastSeq });
        this.reconnects = (this.reconnects || 0) + 1;
      },
      onMessage: m => this.onMessage(m),
      onState: st => {
        this.app.onSocketState('watch', st);
        if (st.state === 'waiting' && st.attempt >= 3) this.checkExists(gen);
      },
    });
    this.pollTimer = setInterval(() => this.poll(gen), POLL_MS);
  }

  stop() {
    this.generation++;
    if (this.socket) { this.socket.close(); this.socket = null; }
    clearInterval(this.pollTimer);
    this.pollTimer = null;
    this.id = null;
    this.view = null;
    this.status = null;
    this.statusSeq = null;
    this.lastFrame = null;
    this.wallSamples = [];
    this.rate = null;
    this.lastRate = 0;
    this.lastFrameAt = 0;
    clearTimeout(this.liveTimer);
    this.liveTimer = null;
    this.backfilledS = 0;
    this.charts.setMeasured(false);
    this.measuredPanel.update(null, null);
    this.seaPanel.update(null);
    this.app.onSocketState('watch', { state: 'idle' });
  }

  // Fetches the last `seconds` of telemetry and merges it into the buffer.
  async backfill(seconds, gen = this.generation) {
    if (!this.id) return;
    // The server holds --history-s of frames (default 300 s) and says so (`history_s`); once
    // known, a wider window does not ask again for what cannot be there.
    const askS = Math.min(seconds, historyS);
    if (askS <= this.backfilledS) return;
    try {
      const page = this.app.contract.query('/api/v1/twins/{id}/telemetry', 'get', 'limit').max;
      const { data } = await api.telemetry(this.id, askS, page);
      if (gen !== this.generation) return;
      if (data && Number.isFinite(data.history_s)) historyS = data.history_s;
      const frames = data.items;
      this.buffer.merge(frames);
      this.backfilledS = Math.max(this.backfilledS, askS);
      if (frames.length && !this.lastFrame) this.onFrame(frames.reduce((a, b) => (b.seq > a.seq ? b : a)), false);
      this.charts.requestDraw(true);
    } catch (e) {
      if (gen === this.generation) this.app.note(`History not available: ${e.describe ? e.describe() : e}`);
    }
  }

  setWindow(seconds) {
    this.charts.setWindow(seconds);
    if (this.id && seconds > this.backfilledS) this.backfill(seconds);
  }

  onMessage(m) {
    if (!m || typeof m !== 'object') return;
    switch (m.type) {
      case 'telemetry':
        if (m.twin && m.twin !== this.id) return;
        this.onFrame(m, true);
        break;
      case 'hello':
        // A twin whose seq went back is a new run (a server restarted without its state):
        // start a fresh record instead of mixing the two.
        if (m.twin && Number.isFinite(m.twin.seq) && this.buffer.lastSeq !== null && m.twin.seq < this.buffer.lastSeq) {
          this.buffer.clear();
          this.lastFrame = null;
          this.charts.attach(this.buffer);
          this.addEvent({ t_s: m.twin.t_s, text: 'the server restarted this twin from scratch' });
          this.backfilledS = 0;
          this.backfill(this.windowS);   // the frames of the new run sent before we reconnected
        }
        if (m.twin) this.applyView({ ...(this.view || {}), ...m.twin });
        break;
      case 'event':
        this.onEvent(m);
        break;
      case 'job':
        // a job of this twin (the roll polar): progress and status, not in the event log
        if (m.twin === this.id && this.app.onJobMessage) this.app.onJobMessage(m);
        break;
      case 'gap':
        this.addEvent({ t_s: this.lastFrame ? this.lastFrame.t_s : null, text: `frames ${m.from_seq}–${m.to_seq} are no longer held by the server (gap in the charts)` });
        break;
      case 'error': {
        const p = m.problem;
        this.app.note(`Stream error: ${p.title}${p.detail ? ` — ${p.detail}` : ''}`);
        break;
      }
      default:
        break;
    }
  }

  onFrame(f, live) {
    const b = this.buffer;
    if (!b.push(f)) {
      if (b.lastSeq !== null && f.seq < b.lastSeq) b.merge([f]);   // a replayed older frame
      else return;                                                  // a duplicate
    }
    if (!this.lastFrame || f.seq >= this.lastFrame.seq) this.lastFrame = f;
    if (f.status && f.status !== this.status && f.seq > (this.statusSeq ?? -1)) {
      this.status = f.status;
      this.statusSeq = f.seq;
      if (this.view) this.setHeader(this.view);
    }
    if (live) this.countFrame();
    if (Number.isFinite(f.tick_wall_unix_ns) && Number.isFinite(f.t_s)) {
      this.wallSamples.push([f.tick_wall_unix_ns / 1e9, f.t_s]);
      if (this.wallSamples.length > 400) this.wallSamples.splice(0, this.wallSamples.length - 400);
    }
    b.trim(Math.max(this.windowS, 60));
    this.charts.requestDraw();
    // Text and instruments at most every LIVE_MS, however fast frames come (time scale 100).
    if (!this.liveTimer) this.liveTimer = setTimeout(() => { this.liveTimer = null; this.renderLive(); }, LIVE_MS);
  }

  countFrame() {
    const now = performance.now();
    if (!this.rate || now - this.rate.start > 1000) {
      if (this.rate) this.lastRate = this.rate.n / ((now - this.rate.start) / 1000);
      this.rate = { start: now, n: 0 };
    }
    this.rate.n++;
    this.lastFrameAt = now;
  }

  // Frames per second arriving on the stream (for the connection badge).
  framesPerSecond() {
    if (!this.lastFrameAt || performance.now() - this.lastFrameAt > 2000) return 0;
    return this.lastRate || 0;
  }

  // Simulated seconds per wall second, from the frames' tick wall times (last ~2 s of wall time).
  estimatedRealTimeFactor() {
    const s = this.wallSamples;
    if (s.length < 3) return null;
    const last = s[s.length - 1];
    let i = s.length - 2;
    while (i > 0 && last[0] - s[i][0] < 2) i--;
    const dw = last[0] - s[i][0], dt = last[1] - s[i][1];
    return dw > 0.2 && dt >= 0 ? dt / dw : null;
  }

  onEvent(m) {
    this.addEvent({ t_s: m.t_s, text: describeEvent(m, this.app.contract.seaStates) });
    const kind = m.kind;
    if (kind === 'deleted') {
      this.app.onWatchLost(this.id, `Twin ${this.id} was deleted.`);
      return;
    }
    if (kind === 'reset') {
      this.buffer.clear();
      this.lastFrame = null;
      this.charts.attach(this.buffer);
    }
    this.poll(this.generation);
  }

  async poll(gen) {
    if (!this.id || gen !== this.generation) return;
    // while the server is unreachable, poll every 5 s instead of every second
    if (this.app.restDown && Date.now() - (this.lastPollFail || 0) < 5000) return;
    try {
      const { data } = await api.getTwin(this.id);
      if (gen !== this.generation) return;
      this.applyView(data);
      this.app.onRestOk();
    } catch (e) {
      if (gen !== this.generation) return;
      if (e.status === 0) this.lastPollFail = Date.now();
      if (e.status === 404) this.app.onWatchLost(this.id, `Twin ${this.id} no longer exists.`);
      else this.app.onRestError(e);
    }
  }

  async checkExists(gen) {
    try { await api.getTwin(this.id); } catch (e) {
      if (gen === this.generation && e.status === 404) this.app.onWatchLost(this.id, `Twin ${this.id} no longer exists.`);
    }
  }

  applyView(v) {
    if (!v || (this.id && v.id && v.id !== this.id)) return;
    this.view = { ...(this.view || {}), ...v };
    // The status is the newest word on it: this view, or a frame with a later seq.
    if (v.status) { this.status = v.status; if (Number.isFinite(v.seq)) this.statusSeq = v.seq; }
    if (v.state && !this.lastFrame) this.lastFrame = { ...v.state };
    this.setHeader(this.view);
    this.charts.setMeasured(isMeasured(this.view));
    this.charts.setLimits(limitsOf(this.view));
    this.app.onViewChanged(this.view);
    // the estimated sea changes with the view (polled every POLL_MS), not with the frames
    this.seaPanel.update(this.view);
    this.renderMetrics();
    this.renderLive();
  }

  setHeader(v) {
    setText($('w-name'), v.name);
    setText($('w-id'), v.id && v.name && v.name !== v.id ? v.id : '');
    const status = this.status || v.status || '—';
    const badge = $('w-status');
    setText(badge, status);
    badge.className = `badge ${status}`;
    const c = v.config, eff = v.sea_effective;
    // χ is the encounter angle now (sea_effective): in follows_heading it changes with ψ
    setText($('w-sea'), c && eff ? `${seaLabel(c.sea, this.app.contract.seaStates)} · χ ${fmt(eff.encounter_angle_deg, 0, '°')} · ${modeLabel(c.controller.mode)} · ${short(c.time_scale, 2)}× time · ${fmt(c.speed_mps, 1)} m/s` : '');
    const fault = $('w-fault');
    fault.classList.toggle('hidden', !v.fault_reason);
    setText(fault, v.fault_reason ? `Fault: ${v.fault_reason}` : '');
    for (const b of ['b-pause', 'b-resume', 'b-reset', 'b-fork', 'b-delete']) $(b).disabled = !this.id;
    // a measured twin follows a simulated one; the server's document says whether it can
    $('b-follow').classList.toggle('hidden', !this.app.canFollow);
    $('b-follow').disabled = !this.id || !this.app.canFollow || isMeasured(v);
    if (this.id) {
      $('b-pause').disabled = status !== 'running';
      $('b-resume').disabled = status !== 'paused';
    }
  }

  renderLive() {
    const f = this.lastFrame;
    if (!f) return;
    setText($('w-t'), `${fmtClock(f.t_s)} (${fmt(f.t_s, 1)} s)`);
    const rsr = $('r-rsr');
    setText(rsr, fmtPct(f.rsr_roll_pct));
    rsr.classList.toggle('low', Number.isFinite(f.rsr_roll_pct) && f.rsr_roll_pct < 30);
    setText($('r-rsr-rate'), fmtPct(f.rsr_roll_rate_pct));
    const mode = this.view && this.view.config ? this.view.config.controller.mode : null;
    setText($('rsr-now'), plainRsr(f.rsr_roll_pct, mode));

    this.instruments.update(f, this.view ? this.view.sea_effective : null);
    this.measuredPanel.update(this.view, f);
    if (this.app.connect) this.app.connect.update(f);
    this.renderRuntime();
  }

  renderMetrics() {
    const w = this.view && this.view.metrics ? this.view.metrics.window : null;
    if (!w) return;
    setText($('r-rms'), `${fmt(w.rms_roll_deg, 2)}° / ${fmt(w.rms_roll_shadow_deg, 2)}°`);
    setText($('r-max'), `${fmt(w.rudder_max_deg, 1, '°')} · ${fmtKn(w.fin_force_max_n)}`);
    setText($('r-ratelim'), `${fmtPct(w.rudder_rate_limited_pct)} · ${fmtPct(w.fin_rate_limited_pct)}`);
    const cfgWindow = this.view.config && this.view.config.metrics_window_s;
    if (Number.isFinite(cfgWindow)) {
      const sofar = Number.isFinite(w.duration_s) && w.duration_s < cfgWindow - 0.5 ? ` (${fmt(w.duration_s, 0)} s so far)` : '';
      setText($('r-window'), `${fmt(cfgWindow, 0)} s${sofar}`);
    } else if (Number.isFinite(w.duration_s)) setText($('r-window'), `${fmt(w.duration_s, 0)} s`);
    this.renderRuntime();
  }

  renderRuntime() {
    const rt = runtimeOf(this.view);
    const rtf = Number.isFinite(rt.rtf) ? rt.rtf : this.estimatedRealTimeFactor();
    const lat = Number.isFinite(rt.latencyMs) ? `${rt.latencyMs < 10 ? rt.latencyMs.toFixed(2) : rt.latencyMs.toFixed(0)} ms${rt.latencyLabel ? ' ' + rt.latencyLabel : ''}` : 'n/a';
    const status = this.view ? this.view.status : null;
    setText($('r-rt'), `${status === 'paused' ? 'paused' : fmt(rtf, 2, '×')} · ${lat}`);
  }

  clearEvents() { $('events').textContent = ''; }

  addEvent({ t_s, text }) {
    const list = $('events');
    const li = document.createElement('li');
    const t = document.createElement('span');
    t.className = 'ev-t';
    t.textContent = Number.isFinite(t_s) ? fmtClock(t_s) : '';
    li.append(t, document.createTextNode(text));
    list.prepend(li);
    while (list.children.length > EVENT_LOG_MAX) list.lastChild.remove();
  }

  async loadEvents(gen) {
    try {
      const { data } = await api.events(this.id);
      if (gen !== this.generation) return;
      for (const ev of data.items.slice(-12)) this.addEvent({ t_s: ev.t_s, text: describeEvent(ev, this.app.contract.seaStates) });
    } catch { /* the log is a convenience; the stream carries new events */ }
  }
}

// The limits drawn on the rudder and fin charts: the twin view's effective limits (docs/api.md
// "Twin view", `limits`; the fin force limit scales with speed on the server).
function limitsOf(view) {
  const l = view && view.limits;
  return {
    rudderMaxDeg: l && Number.isFinite(l.rudder_max_deg) ? l.rudder_max_deg : null,
    finMaxN: l && Number.isFinite(l.fin_force_max_n) ? l.fin_force_max_n : null,
  };
}

// Real-time factor and tick lateness as the server reports them in the twin view
// (docs/api.md: `real_time_factor`, `tick_lateness_max_s` over the last measurement window).
// A running twin's factor is 0 until its first window completes: then the page estimates it.
function runtimeOf(view) {
  const v = view || {};
  const running = v.status === 'running';
  const rtf = Number.isFinite(v.real_time_factor) && (v.real_time_factor > 0 || !running) ? v.real_time_factor : null;
  const lat = Number.isFinite(v.tick_lateness_max_s) ? v.tick_lateness_max_s * 1000 : null;
  return { rtf, latencyMs: lat, latencyLabel: lat === null ? '' : 'max' };
}

function plainRsr(rsr, mode) {
  if (mode === 'off') return 'The controller is off: the ship rolls like its uncontrolled shadow.';
  if (!Number.isFinite(rsr)) return '';
  if (rsr >= 1) return `Right now the fins and rudder remove ${rsr.toFixed(0)} % of the roll.`;
  if (rsr > -1) return 'Right now the controller makes no difference to the roll.';
  return `Right now the ship rolls ${(-rsr).toFixed(0)} % more than without control.`;
}

// One line for an event (docs/api.md: `details` of setpoint_changed {setpoint_deg,
// previous_deg}, sea_changed {sea, previous}, controller_changed {controller, previous},
// faulted {reason}).
function describeEvent(ev, presets) {
  const d = ev.details;
  switch (ev.kind) {
    case 'setpoint_changed': return `heading setpoint → ${fmt(d.setpoint_deg, 1, '°')}`;
    case 'sea_changed': {
      const s = d.sea;
      return `sea → ${seaLabel(s, presets)}${Number.isFinite(s.encounter_angle_deg) ? `, ${fmt(s.encounter_angle_deg, 0, '°')}` : ''}`;
    }
    case 'controller_changed': return `controller → ${modeLabel(d.controller.mode)}`;
    case 'faulted': return `FAULT: ${d.reason}`;
    default: return ev.kind;
  }
}

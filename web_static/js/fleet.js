// The fleet list: every twin on the server (GET /twins, refreshed every few seconds and after
// events), with live RSR, setpoint and status from the multiplexed stream (/api/v1/stream,
// subscribe at a low rate). Create (presets or custom), delete, pick one to watch (fork: the watched twin's header).

import { api, itemsOf, wsUrl } from './api.js';
import { ReconnectingSocket } from './socket.js';
import { $, fmt, seaLabel, modeLabel, setText, fillSeaSelect, say, armed, SEA_PRESETS } from './format.js';

const FLEET_HZ = 2;
const LIST_LIMIT = 500;
const REFRESH_MS = 5000;
// The paper's cases (Carletti et al. 2010, §4.2): sea states 3 and 5 at 45°, 90°, 135°.
const PAPER_CASES = [3, 5].flatMap(ss => [45, 90, 135].map(a => ({ ss, a })));

export class Fleet {
  // app: {watch(id), unwatch(reason), watchedId(), onSocketState(name, st)}
  constructor(app) {
    this.app = app;
    this.twins = new Map();      // id -> {view, live}
    this.rows = new Map();       // id -> {tr, cells}
    this.subscribed = new Set();
    this.body = $('fleet-body');
    this.refreshTimer = null;
    this.refreshing = null;
    this.buildPresets();
    this.buildCustomForm();
    this.socket = new ReconnectingSocket(() => wsUrl('/api/v1/stream'), {
      onOpen: () => { this.subscribed.clear(); this.syncSubscriptions(); },
      onMessage: m => this.onMessage(m),
      onState: st => this.app.onSocketState('fleet', st),
    });
    this.timer = setInterval(() => this.refresh(), REFRESH_MS);
  }

  // Re-reads the list (coalesced). Resolves when done.
  refresh() {
    if (this.refreshing) { this.again = true; return this.refreshing; }
    this.refreshing = (async () => {
      try {
        const { data } = await api.listTwins(LIST_LIMIT);
        const items = itemsOf(data);
        const seen = new Set();
        for (const v of items) {
          if (!v || typeof v.id !== 'string') continue;
          seen.add(v.id);
          const t = this.twins.get(v.id);
          if (t) t.view = { ...t.view, ...v };
          else this.twins.set(v.id, { view: v, live: {} });
        }
        for (const id of [...this.twins.keys()]) if (!seen.has(id)) this.twins.delete(id);
        const more = $('fleet-more');
        more.classList.toggle('hidden', !(data && data.next_cursor));
        more.textContent = data && data.next_cursor ? `Showing the first ${LIST_LIMIT} twins.` : '';
        this.app.onRestOk();
        this.render();
        this.syncSubscriptions();
      } catch (e) {
        this.app.onRestError(e);
      } finally {
        this.refreshing = null;
        if (this.again) { this.again = false; this.refresh(); }
      }
    })();
    return this.refreshing;
  }

  syncSubscriptions() {
    const want = new Set(this.twins.keys());
    const add = [...want].filter(id => !this.subscribed.has(id));
    const drop = [...this.subscribed].filter(id => !want.has(id));
    if (add.length && this.socket.send({ op: 'subscribe', twins: add, hz: FLEET_HZ })) add.forEach(id => this.subscribed.add(id));
    if (drop.length && this.socket.send({ op: 'unsubscribe', twins: drop })) drop.forEach(id => this.subscribed.delete(id));
  }

  onMessage(m) {
    if (!m || typeof m !== 'object') return;
    if (m.type === 'telemetry') {
      const t = this.twins.get(m.twin);
      if (!t) return;
      t.live = m;
      this.updateRow(m.twin);
    } else if (m.type === 'event') {
      const id = m.twin || (m.twin_id ?? null);
      if (m.kind === 'deleted' && id) {
        this.twins.delete(id);
        this.subscribed.delete(id);
        this.render();
      } else {
        this.scheduleRefresh();
      }
    } else if (m.type === 'hello' && m.twin && m.twin.id) {
      const t = this.twins.get(m.twin.id);
      if (t) { t.view = { ...t.view, ...m.twin }; this.updateRow(m.twin.id); }
    }
  }

  scheduleRefresh() {
    clearTimeout(this.refreshTimer);
    this.refreshTimer = setTimeout(() => this.refresh(), 150);
  }

  render() {
    const ids = [...this.twins.keys()].sort((a, b) => {
      const na = this.twins.get(a).view.name || a, nb = this.twins.get(b).view.name || b;
      return na.localeCompare(nb) || a.localeCompare(b);
    });
    for (const [id, row] of this.rows) if (!this.twins.has(id)) { row.tr.remove(); this.rows.delete(id); }
    ids.forEach((id, i) => {
      let row = this.rows.get(id);
      if (!row) row = this.makeRow(id);
      if (this.body.children[i] !== row.tr) this.body.insertBefore(row.tr, this.body.children[i] || null);
      this.updateRow(id);
    });
    setText($('fleet-count'), `${ids.length} twin${ids.length === 1 ? '' : 's'}`);
    $('fleet-empty').classList.toggle('hidden', ids.length > 0);
  }

  makeRow(id) {
    const tr = document.createElement('tr');
    tr.dataset.twin = id;
    const cells = {};
    for (const k of ['name', 'sea', 'sp', 'ctrl', 'rsr', 'status']) {
      const td = document.createElement('td');
      td.className = k === 'name' ? 'name' : ['sp', 'rsr'].includes(k) ? 'num' : k;
      tr.append(td);
      cells[k] = td;
    }
    const actions = document.createElement('td');
    const box = document.createElement('div');
    box.className = 'row-actions';
    const del = document.createElement('button');
    del.textContent = '✕';
    del.title = 'Delete this twin';
    del.className = 'danger';
    del.addEventListener('click', ev => { ev.stopPropagation(); if (armed(del, '✕?')) this.remove(id); });
    box.append(del);
    actions.append(box);
    tr.append(actions);
    tr.addEventListener('click', () => this.app.watch(id));
    const row = { tr, cells };
    this.rows.set(id, row);
    return row;
  }

  updateRow(id) {
    const row = this.rows.get(id), t = this.twins.get(id);
    if (!row || !t) return;
    const v = t.view, c = v.config || {}, live = t.live || {};
    const sea = c.sea || {};
    setText(row.cells.name, v.name || id);
    row.cells.name.title = `${v.name || id} (${id})`;
    setText(row.cells.sea, `${seaLabel(sea)} ${fmt(sea.encounter_angle_deg, 0, '°')}`);
    const sp = Number.isFinite(live.psi_d_deg) ? live.psi_d_deg : c.heading ? c.heading.setpoint_deg : null;
    setText(row.cells.sp, fmt(sp, 0, '°'));
    setText(row.cells.ctrl, modeLabel(c.controller && c.controller.mode));
    setText(row.cells.rsr, fmt(live.rsr_roll_pct, 0, ' %'));
    const status = live.status || v.status || '—';
    setText(row.cells.status, status);
    row.cells.status.className = `status st-${status}`;
    row.tr.classList.toggle('watched', this.app.watchedId() === id);
  }

  markWatched() { for (const id of this.rows.keys()) this.updateRow(id); }

  // Creates a twin and watches it. body: a twin configuration.
  async create(body, id) {
    const msg = $('create-msg');
    try {
      const { data } = await api.createTwin(body, id);
      say(msg, `Created ${data.name || data.id}.`, true);
      this.twins.set(data.id, { view: data, live: {} });
      this.render();
      this.syncSubscriptions();
      this.app.watch(data.id);
      return data;
    } catch (e) {
      say(msg, `Could not create the twin: ${e.describe ? e.describe() : e}`);
      return null;
    }
  }

  async fork(id) {
    const t = this.twins.get(id);
    const name = `${(t && t.view.name) || id} fork`.slice(0, 64);
    const msg = $('create-msg');
    try {
      const { data } = await api.fork(id, { name });
      say(msg, `Forked ${id} → ${data.id}.`, true);
      this.twins.set(data.id, { view: data, live: {} });
      this.render();
      this.syncSubscriptions();
      this.app.watch(data.id);
    } catch (e) {
      say(msg, `Fork failed: ${e.describe ? e.describe() : e}`);
    }
  }

  async remove(id) {
    const msg = $('create-msg');
    if (this.app.watchedId() === id) this.app.unwatch(`Deleted ${id}.`);
    try {
      await api.deleteTwin(id);
      this.twins.delete(id);
      this.subscribed.delete(id);
      this.render();
      say(msg, `Deleted ${id}.`, true);
    } catch (e) {
      say(msg, `Delete failed: ${e.describe ? e.describe() : e}`);
      this.refresh();
    }
  }

  buildPresets() {
    const box = $('presets');
    for (const { ss, a } of PAPER_CASES) {
      const b = document.createElement('button');
      const p = SEA_PRESETS[ss];
      b.dataset.preset = `ss${ss}-${a}`;
      b.title = `Sea state ${ss} (Hs ${p.hs} m, T1 ${p.t1} s), encounter angle ${a}°, VSC`;
      const strong = document.createElement('b');
      strong.textContent = `SS${ss} ${a}°`;
      const small = document.createElement('span');
      small.textContent = a === 90 ? 'beam seas' : a < 90 ? 'quartering' : 'bow seas';
      b.append(strong, small);
      b.addEventListener('click', () => this.create({
        name: `SS${ss} ${a}°`,
        sea: { sea_state: ss, encounter_angle_deg: a },
        controller: { mode: 'vsc' },
        time_scale: this.timeScale(),
      }));
      box.append(b);
    }
  }

  timeScale() {
    const v = parseFloat($('new-time-scale').value);
    return Number.isFinite(v) && v > 0 ? v : 1;
  }

  buildCustomForm() {
    const sea = $('c-sea');
    fillSeaSelect(sea, { custom: true });
    sea.value = '5';
    sea.addEventListener('change', () => {
      const custom = sea.value === 'custom';
      $('c-hs').disabled = !custom;
      $('c-t1').disabled = !custom;
    });
    $('custom-form').addEventListener('submit', ev => {
      ev.preventDefault();
      const num = id => { const v = $(id).value.trim(); return v === '' ? undefined : Number(v); };
      const body = { sea: {}, heading: {}, controller: { mode: $('c-mode').value }, time_scale: this.timeScale() };
      const name = $('c-name').value.trim();
      if (name) body.name = name;
      if (sea.value === 'custom') { body.sea.hs_m = num('c-hs'); body.sea.t1_s = num('c-t1'); }
      else body.sea.sea_state = Number(sea.value);
      const angle = num('c-angle'); if (angle !== undefined) body.sea.encounter_angle_deg = angle;
      const sp = num('c-heading'); if (sp !== undefined) body.heading.setpoint_deg = sp;
      const speed = num('c-speed'); if (speed !== undefined) body.speed_mps = speed;
      body.model_variant = $('c-model').value;
      const seed = num('c-seed'); if (seed !== undefined) body.seed = seed;
      const id = $('c-id').value.trim();
      this.create(body, id || undefined);
    });
  }
}

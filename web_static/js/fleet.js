// The fleet list: every twin on the server (GET /twins, refreshed every few seconds and after
// events), with live RSR, setpoint and status from the multiplexed stream (/api/v1/stream,
// subscribe at a low rate). Create (presets or custom), delete, pick one to watch (fork: the watched twin's header).

import { api, wsUrl } from './api.js';
import { ReconnectingSocket } from './socket.js';
import { $, fmt, seaLabel, modeLabel, setText, say, armed, presetFor, presetLabel, short } from './format.js';
import { applyNumberField, buildFields, fieldOf, firstInvalid, readFields, showSource } from './forms.js';
import { checkNumber } from './schema.js';
import { followRequest, isMeasured } from './measured.js';

const FLEET_HZ = 2;
const REFRESH_MS = 5000;
// The paper's cases (Carletti et al. 2010, §4.2): sea states 3 and 5 at 45°, 90°, 135° (their
// Hs and T1 are the server's, GET /sea-states).
const PAPER_CASES = [3, 5].flatMap(ss => [45, 90, 135].map(a => ({ ss, a })));

export class Fleet {
  // app: {watch(id), unwatch(reason), watchedId(), onSocketState(name, st)}
  constructor(app) {
    this.app = app;
    this.contract = app.contract;
    this.twins = new Map();      // id -> {view, live}
    this.rows = new Map();       // id -> {tr, cells}
    this.subscribed = new Set();
    this.body = $('fleet-body');
    this.refreshTimer = null;
    this.refreshing = null;
    this.buildPresets();
    this.buildCustomForm();
    $('b-follow').addEventListener('click', () => { const id = this.app.watchedId(); if (id) this.follow(id); });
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
        // the largest page the document allows
        const limit = this.contract.query('/api/v1/twins', 'get', 'limit').max;
        const { data } = await api.listTwins(limit);
        const seen = new Set();
        for (const v of data.items) {
          seen.add(v.id);
          const t = this.twins.get(v.id);
          if (t) t.view = { ...t.view, ...v };
          else this.twins.set(v.id, { view: v, live: {} });
        }
        for (const id of [...this.twins.keys()]) if (!seen.has(id)) this.twins.delete(id);
        const more = $('fleet-more');
        more.classList.toggle('hidden', !data.next_cursor);
        more.textContent = data.next_cursor ? `Showing the first ${limit} twins.` : '';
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
      if (m.kind === 'deleted') {
        this.twins.delete(m.twin);
        this.subscribed.delete(m.twin);
        this.render();
      } else {
        this.scheduleRefresh();
      }
    } else if (m.type === 'hello' && m.twin) {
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
      const na = this.twins.get(a).view.name, nb = this.twins.get(b).view.name;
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
    const v = t.view, c = v.config, live = t.live;
    setText(row.cells.name, v.name);
    row.cells.name.title = `${v.name} (${id})${isMeasured(v) ? `, a measured twin${v.config.feed_from ? ` following ${v.config.feed_from}` : ''}` : ''}`;
    row.tr.classList.toggle('measured-twin', isMeasured(v));
    // χ now (sea_effective): in follows_heading it changes as the ship turns
    setText(row.cells.sea, `${seaLabel(c.sea, this.contract.seaStates)} ${fmt(v.sea_effective.encounter_angle_deg, 0, '°')}`);
    const sp = Number.isFinite(live.psi_d_deg) ? live.psi_d_deg : c.heading.setpoint_deg;
    setText(row.cells.sp, fmt(sp, 0, '°'));
    setText(row.cells.ctrl, modeLabel(c.controller.mode));
    setText(row.cells.rsr, fmt(live.rsr_roll_pct, 0, ' %'));
    const status = live.status || v.status || '—';
    setText(row.cells.status, status);
    row.cells.status.className = `status st-${status}`;
    row.tr.classList.toggle('watched', this.app.watchedId() === id);
  }

  markWatched() { for (const id of this.rows.keys()) this.updateRow(id); }

  // Creates a twin and watches it. body: a twin configuration.
  async create(body) {
    const msg = $('create-msg');
    try {
      const { data } = await api.createTwin(body);
      say(msg, `Created ${data.name}.`, true);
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
    const name = `${t ? t.view.name : id} fork`.slice(0, this.contract.field('ForkRequest', '/name').maxLength);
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

  // Creates a measured twin that takes the twin `id` as its ship (the server's feed: its motion
  // with sensor noise as the measurements) and watches it.
  async follow(id) {
    const t = this.twins.get(id);
    const view = t ? t.view : (await api.getTwin(id)).data;
    const names = this.contract.configFields().map(f => f.name);
    const body = followRequest(view, {
      nameMaxLength: this.contract.config('/name').maxLength,
      seaFields: names.includes('sea') ? this.contract.configFields('/sea').map(f => f.name) : [],
      hasSpeed: names.includes('speed_mps'),
    });
    return this.create(body);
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
    const presets = this.contract.seaStates;
    const cases = PAPER_CASES.filter(({ ss }) => presetFor(presets, ss));
    for (const { ss, a } of cases) {
      const b = document.createElement('button');
      const p = presetFor(presets, ss);
      b.dataset.preset = `ss${ss}-${a}`;
      b.title = `Sea state ${ss} (Hs ${short(p.hs_m)} m, T1 ${short(p.t1_s)} s), encounter angle ${a}°, VSC`;
      const strong = document.createElement('b');
      strong.textContent = `SS${ss} ${a}°`;
      const small = document.createElement('span');
      small.textContent = a === 90 ? 'beam seas' : a < 90 ? 'quartering' : 'bow seas';
      b.append(strong, small);
      b.addEventListener('click', () => {
        const ts = this.timeScale();
        if (ts === null) return;
        this.create({ name: `SS${ss} ${a}°`, sea: { sea_state: ss, encounter_angle_deg: a }, controller: { mode: 'vsc' }, time_scale: ts });
      });
      box.append(b);
    }
    const hint = $('presets-hint');
    const used = [...new Set(cases.map(c => c.ss))].map(ss => presetFor(presets, ss));
    hint.textContent = `The paper's cases: ${used.map(p => `sea state ${p.sea_state} (Hs ${short(p.hs_m)} m)`).join(' or ')}, waves from 45°, 90° (beam) or 135°.`;
    const ts = this.contract.config('/time_scale');
    applyNumberField($('new-time-scale'), ts).value = String(ts.default);
  }

  // The time scale for a new twin, or null (and a message) when it is out of the document's range.
  timeScale() {
    const field = this.contract.config('/time_scale');
    const v = Number($('new-time-scale').value);
    const why = checkNumber(field, v);
    if (why) { say($('create-msg'), `Time scale: ${why}.`); return null; }
    return v;
  }

  // The custom form: every field of the document's TwinConfig (objects as collapsed groups),
  // the sea state as the list of the server's presets. Only the fields filled in are sent.
  buildCustomForm() {
    const presets = this.contract.seaStates;
    const special = field => {
      if (field.pointer !== '/sea/sea_state') return null;
      const sel = document.createElement('select');
      sel.append(new Option(`(default${field.default !== undefined ? `: SS${field.default}` : ''})`, ''));
      for (const p of presets) sel.append(new Option(presetLabel(p), String(p.sea_state)));
      sel.title = field.description;
      return sel;
    };
    this.customControls = buildFields($('custom-fields'), this.contract.configFields(), { idPrefix: 'c', special });
    // Fields the document marks for one source (a measured twin's sensors, a simulated twin's
    // vessel scale) are shown for that source only, following the form's own `source` list.
    const sourceControl = this.customControls.find(el => el.dataset.pointer === '/source');
    if (sourceControl) {
      const field = fieldOf(sourceControl);
      const apply = () => showSource($('custom-fields'), this.customControls,
        sourceControl.value || (field.default !== undefined ? String(field.default) : 'simulated'));
      sourceControl.addEventListener('change', apply);
      apply();
    }
    $('custom-form').addEventListener('submit', ev => {
      ev.preventDefault();
      const msg = $('create-msg');
      const bad = firstInvalid(this.customControls);
      if (bad) { say(msg, `${bad.el.dataset.pointer}: ${bad.message}`); return; }
      const body = readFields(this.customControls);
      if (body.time_scale === undefined) {
        const ts = this.timeScale();
        if (ts === null) return;
        body.time_scale = ts;
      }
      this.create(body);
    });
  }
}

// Controls of the watched twin, each one REST call (docs/api.md): heading (PUT /heading), sea
// (PUT /sea-state), controller mode and gains (PUT /controller, bumpless on the server), time
// scale (PATCH, merge patch), pause / resume / reset / fork / delete. The inputs follow the twin's
// effective configuration unless the user is editing them; the charts show the server's answer.

import { api } from './api.js';
import { $, fillSeaSelect, say, isCustomSea, armed, fmt } from './format.js';

const VSC_GAINS = [
  ['lambda_roll_per_s', 'λ roll', '1/s'], ['k_roll_rad_s2', 'k roll', 'rad/s²'], ['eps_roll_s_per_rad', 'ε roll', 's/rad'],
  ['lambda_yaw_per_s', 'λ yaw', '1/s'], ['k_yaw_rad_s2', 'k yaw', 'rad/s²'], ['eps_yaw_s_per_rad', 'ε yaw', 's/rad'],
];
const BASELINE_GAINS = [
  ['k_psi', 'k ψ (rudder per heading error)', ''], ['k_r_s', 'k r', 's'],
  ['k_phi_n_per_rad', 'k φ', 'N/rad'], ['k_p_n_s_per_rad', 'k p', 'N·s/rad'],
];

export class Controls {
  // app: {watchedId(), fleet, watch}
  constructor(app) {
    this.app = app;
    this.msg = $('controls-msg');
    this.view = null;
    this.dirty = new Set();
    this.build();
    this.setEnabled(false);
  }

  id() { return this.app.watchedId(); }

  build() {
    // heading: slider + number, sent on release / Enter / Set
    const range = $('heading-range'), num = $('heading-num');
    range.addEventListener('input', () => { num.value = range.value; this.dirty.add('heading'); });
    range.addEventListener('change', () => this.sendHeading());
    num.addEventListener('input', () => { this.dirty.add('heading'); const v = Number(num.value); if (Number.isFinite(v)) range.value = String(Math.round(v)); });
    num.addEventListener('keydown', ev => { if (ev.key === 'Enter') { ev.preventDefault(); this.sendHeading(); } });
    $('heading-set').addEventListener('click', () => this.sendHeading());

    // sea
    const sea = $('sea-select');
    fillSeaSelect(sea, { custom: true });
    sea.addEventListener('change', () => { this.dirty.add('sea'); this.showCustomSea(); });
    for (const id of ['sea-hs', 'sea-t1', 'enc-mode']) $(id).addEventListener('input', () => this.dirty.add('sea'));
    const er = $('enc-range'), en = $('enc-num');
    er.addEventListener('input', () => { en.value = er.value; this.dirty.add('sea'); });
    en.addEventListener('input', () => { this.dirty.add('sea'); const v = Number(en.value); if (Number.isFinite(v)) er.value = String(Math.round(v)); });
    $('sea-apply').addEventListener('click', () => this.sendSea());
    this.showCustomSea();

    // controller
    for (const b of $('mode-seg').querySelectorAll('button')) {
      b.addEventListener('click', () => this.sendController({ mode: b.dataset.mode }));
    }
    this.buildGains('gains-vsc', 'VSC (sliding mode, docs/model.md §4)', VSC_GAINS, 'vsc');
    this.buildGains('gains-baseline', 'PD baseline (docs/model.md §7)', BASELINE_GAINS, 'baseline');
    $('gains-apply').addEventListener('click', () => this.sendGains());

    // time scale
    $('ts-select').addEventListener('change', () => { $('ts-num').value = $('ts-select').value; this.sendTimeScale(Number($('ts-select').value)); });
    $('ts-num').addEventListener('keydown', ev => { if (ev.key === 'Enter') { ev.preventDefault(); this.sendTimeScale(Number($('ts-num').value)); } });
    $('ts-num').addEventListener('change', () => this.sendTimeScale(Number($('ts-num').value)));

    // twin actions
    $('b-pause').addEventListener('click', () => this.action('pause'));
    $('b-resume').addEventListener('click', () => this.action('resume'));
    $('b-reset').addEventListener('click', ev => { if (armed(ev.currentTarget, 'Reset?')) this.action('reset'); });
    $('b-fork').addEventListener('click', () => this.id() && this.app.fleet.fork(this.id()));
    $('b-delete').addEventListener('click', ev => { if (this.id() && armed(ev.currentTarget, 'Delete?')) this.app.fleet.remove(this.id()); });
  }

  buildGains(boxId, title, fields, group) {
    const box = $(boxId);
    const h = document.createElement('h3');
    h.textContent = title;
    box.append(h);
    for (const [key, label, unit] of fields) {
      const id = `gain-${group}-${key}`;
      const l = document.createElement('label');
      l.htmlFor = id;
      l.textContent = `${label}${unit ? ` [${unit}]` : ''}`;
      const input = document.createElement('input');
      input.type = 'number';
      input.step = 'any';
      input.min = '0';
      input.id = id;
      input.dataset.group = group;
      input.dataset.key = key;
      input.addEventListener('input', () => this.dirty.add('gains'));
      box.append(l, input);
    }
  }

  showCustomSea() {
    const custom = $('sea-select').value === 'custom';
    $('sea-hs').disabled = !custom;
    $('sea-t1').disabled = !custom;
  }

  setEnabled(on) {
    for (const el of $('controls').querySelectorAll('input, select, button')) el.disabled = !on;
    if (on) this.showCustomSea();
  }

  // Follows the effective configuration; fields being edited are left alone.
  sync(view) {
    this.view = view;
    this.setEnabled(!!view);
    if (!view || !view.config) return;
    const c = view.config;
    const focused = document.activeElement;
    const free = (key, ...ids) => !this.dirty.has(key) && !ids.some(id => $(id) === focused);
    if (c.heading && free('heading', 'heading-range', 'heading-num')) {
      const sp = c.heading.setpoint_deg;
      if (Number.isFinite(sp)) { $('heading-num').value = String(+sp.toFixed(3)); $('heading-range').value = String(Math.round(sp)); }
    }
    if (c.sea && free('sea', 'sea-select', 'sea-hs', 'sea-t1', 'enc-range', 'enc-num', 'enc-mode')) {
      const s = c.sea;
      $('sea-select').value = isCustomSea(s) ? 'custom' : String(s.sea_state);
      $('sea-hs').value = Number.isFinite(s.hs_m) ? String(s.hs_m) : '';
      $('sea-t1').value = Number.isFinite(s.t1_s) ? String(s.t1_s) : '';
      if (Number.isFinite(s.encounter_angle_deg)) { $('enc-num').value = String(+s.encounter_angle_deg.toFixed(2)); $('enc-range').value = String(Math.round(s.encounter_angle_deg)); }
      if (s.encounter_mode) $('enc-mode').value = s.encounter_mode;
      this.showCustomSea();
    }
    const ctrl = c.controller || {};
    for (const b of $('mode-seg').querySelectorAll('button')) b.classList.toggle('on', b.dataset.mode === ctrl.mode);
    if (free('gains')) {
      for (const input of document.querySelectorAll('#gains-vsc input, #gains-baseline input')) {
        if (input === focused) continue;
        const g = ctrl[input.dataset.group];
        const v = g ? g[input.dataset.key] : undefined;
        input.value = Number.isFinite(v) ? String(v) : '';
      }
    }
    if (Number.isFinite(c.time_scale) && free('ts', 'ts-select', 'ts-num')) {
      const opt = [...$('ts-select').options].find(o => Number(o.value) === c.time_scale);
      $('ts-select').value = opt ? opt.value : '';
      $('ts-num').value = String(c.time_scale);
    }
    // the "what if" sea list defaults to one sea state worse than now
    if (this.app.forecast) this.app.forecast.sync(view);
  }

  // The browser's own range check of the inputs (min/max/step from the contract) before a
  // request: a refused request is a console error, and the message here is quicker.
  invalid(label, ids) {
    for (const id of ids) {
      const el = typeof id === 'string' ? $(id) : id;
      if (!el.disabled && !el.checkValidity()) {
        say(this.msg, `${label}: ${el.getAttribute('aria-label') || el.id} — ${el.validationMessage}`);
        return true;
      }
    }
    return false;
  }

  async run(label, fn, dirtyKey, okText) {
    const id = this.id();
    if (!id) return;
    try {
      const { data } = await fn(id);
      if (dirtyKey) this.dirty.delete(dirtyKey);
      if (okText) say(this.msg, okText, true);
      if (data && data.id === id) this.app.watch.applyView(data);
    } catch (e) {
      say(this.msg, `${label} refused: ${e.describe ? e.describe() : e}`);
    }
  }

  sendHeading() {
    const v = Number($('heading-num').value);
    if (!Number.isFinite(v)) { say(this.msg, 'Heading: enter a number of degrees in [−180, 180).'); return; }
    // the API takes [-180, 180): wrap what the user typed
    const sp = ((((v + 180) % 360) + 360) % 360) - 180;
    this.run('Heading', id => api.setHeading(id, sp), 'heading', `Setpoint ${fmt(sp, 1, '°')} sent; ψd in the chart is what the server now streams.`);
  }

  sendSea() {
    if (this.invalid('Sea', ['sea-hs', 'sea-t1', 'enc-num'])) return;
    if ($('sea-select').value === 'custom' && ($('sea-hs').value === '' || $('sea-t1').value === '')) {
      say(this.msg, 'Sea: give both Hs and T1 for a custom sea.');
      return;
    }
    const body = {};
    const sel = $('sea-select').value;
    if (sel === 'custom') { body.hs_m = Number($('sea-hs').value); body.t1_s = Number($('sea-t1').value); }
    else body.sea_state = Number(sel);
    const angle = Number($('enc-num').value);
    if ($('enc-num').value.trim() !== '' && Number.isFinite(angle)) body.encounter_angle_deg = angle;
    body.encounter_mode = $('enc-mode').value;
    this.run('Sea state', id => api.setSea(id, body), 'sea', 'Sea changed.');
  }

  sendController(body) {
    this.run('Controller', id => api.setController(id, body), null, `Controller → ${body.mode}.`);
  }

  sendGains() {
    if (this.invalid('Gains', [...document.querySelectorAll('#gains-vsc input, #gains-baseline input')])) return;
    const ctrl = (this.view && this.view.config && this.view.config.controller) || {};
    const body = { mode: ctrl.mode || 'vsc', vsc: {}, baseline: {} };
    for (const input of document.querySelectorAll('#gains-vsc input, #gains-baseline input')) {
      if (input.value.trim() === '') continue;
      body[input.dataset.group][input.dataset.key] = Number(input.value);
    }
    this.run('Gains', id => api.setController(id, body), 'gains', 'Gains applied.');
  }

  sendTimeScale(v) {
    if (!Number.isFinite(v) || v <= 0 || v > 100) { say(this.msg, 'Time scale: a number in (0, 100].'); return; }
    this.run('Time scale', id => api.patchTwin(id, { time_scale: v }), 'ts', `Time scale ${v}×.`);
  }

  action(what) {
    this.run(what[0].toUpperCase() + what.slice(1), id => api.action(id, what), null, `${what} done.`);
  }
}

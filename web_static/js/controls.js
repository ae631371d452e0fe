// Controls of the watched twin, each one REST call (docs/api.md): heading (PUT /heading), sea
// (PUT /sea-state), controller mode and gains (PUT /controller, bumpless on the server), time
// scale (PATCH, merge patch), pause / resume / reset / fork / delete. The inputs follow the twin's
// effective configuration unless the user is editing them; the charts show the server's answer.

import { api } from './api.js';
import { $, fillSeaSelect, say, isCustomSea, armed, fmt, short, MODE_LABELS, ENCOUNTER_MODE_LABELS } from './format.js';
import { applyNumberField, buildFields, fillEnumSelect, firstInvalid, readFields } from './forms.js';
import { allowedChoices, checkNumber, getAt, rangeText } from './schema.js';

// Time scales offered in the list (those the document's time_scale range allows).
const TIME_SCALE_CHOICES = [0.5, 1, 2, 5, 10, 20, 50, 100];

// x wrapped into [min, min + 360) (an angle field whose range is one turn, e.g. [-180, 180)).
export function wrapTurn(x, min) {
  return min + ((((x - min) % 360) + 360) % 360);
}

export class Controls {
  // app: {watchedId(), fleet, watch}
  constructor(app) {
    this.app = app;
    this.contract = app.contract;
    this.msg = $('controls-msg');
    this.view = null;
    this.dirty = new Set();
    this.build();
    this.setEnabled(false);
  }

  id() { return this.app.watchedId(); }

  build() {
    const k = this.contract;
    // heading: slider + number, sent on release / Enter / Set
    this.headingField = k.config('/heading/setpoint_deg');
    const range = applyNumberField($('heading-range'), this.headingField), num = applyNumberField($('heading-num'), this.headingField);
    range.addEventListener('input', () => { num.value = range.value; this.dirty.add('heading'); });
    range.addEventListener('change', () => this.sendHeading());
    num.addEventListener('input', () => { this.dirty.add('heading'); const v = Number(num.value); if (Number.isFinite(v)) range.value = String(Math.round(v)); });
    num.addEventListener('keydown', ev => { if (ev.key === 'Enter') { ev.preventDefault(); this.sendHeading(); } });
    $('heading-set').addEventListener('click', () => this.sendHeading());

    // sea: the presets of GET /sea-states, or Hs / T1; the angle and its frame
    const sea = $('sea-select');
    fillSeaSelect(sea, k.seaStates, { custom: true });
    sea.addEventListener('change', () => { this.dirty.add('sea'); this.showCustomSea(); });
    applyNumberField($('sea-hs'), k.config('/sea/hs_m'));
    applyNumberField($('sea-t1'), k.config('/sea/t1_s'));
    fillEnumSelect($('enc-mode'), k.config('/sea/encounter_mode'), { labels: ENCOUNTER_MODE_LABELS });
    for (const id of ['sea-hs', 'sea-t1']) $(id).addEventListener('input', () => this.dirty.add('sea'));
    $('enc-mode').addEventListener('change', () => this.dirty.add('sea'));
    const angle = k.config('/sea/encounter_angle_deg');
    const er = applyNumberField($('enc-range'), angle), en = applyNumberField($('enc-num'), angle);
    er.addEventListener('input', () => { en.value = er.value; this.dirty.add('sea'); });
    en.addEventListener('input', () => { this.dirty.add('sea'); const v = Number(en.value); if (Number.isFinite(v)) er.value = String(Math.round(v)); });
    $('sea-apply').addEventListener('click', () => this.sendSea());
    this.showCustomSea();

    // controller: a button per mode of the document's enum; a gains box per object under
    // /controller (each with every field the document lists, its range and unit)
    const seg = $('mode-seg');
    seg.textContent = '';
    for (const mode of k.config('/controller/mode').options) {
      const b = document.createElement('button');
      b.dataset.mode = mode;
      b.textContent = MODE_LABELS[mode] || mode;
      b.addEventListener('click', () => this.sendController({ mode }));
      seg.append(b);
    }
    const box = $('gains');
    box.textContent = '';
    this.gainInputs = [];
    for (const group of k.configFields('/controller').filter(f => f.kind === 'object')) {
      const div = document.createElement('div');
      div.className = 'gains';
      div.id = `gains-${group.name}`;
      const h = document.createElement('h3');
      h.textContent = `${MODE_LABELS[group.name] || group.name}${group.summary ? ` — ${group.summary}` : ''}`;
      div.append(h);
      this.gainInputs.push(...buildFields(div, group.fields, { idPrefix: 'gain', onInput: () => this.dirty.add('gains') }));
      box.append(div);
    }
    $('gains-apply').addEventListener('click', () => this.sendGains());

    // time scale: the list's choices within the document's range, or any number in it
    this.timeScaleField = k.config('/time_scale');
    const ts = $('ts-select');
    ts.textContent = '';
    for (const v of allowedChoices(this.timeScaleField, TIME_SCALE_CHOICES)) ts.append(new Option(v === 1 ? '1× real time' : `${v}×`, String(v)));
    applyNumberField($('ts-num'), this.timeScaleField);
    ts.addEventListener('change', () => { $('ts-num').value = ts.value; this.sendTimeScale(Number(ts.value)); });
    $('ts-num').addEventListener('keydown', ev => { if (ev.key === 'Enter') { ev.preventDefault(); this.sendTimeScale(Number($('ts-num').value)); } });
    $('ts-num').addEventListener('change', () => this.sendTimeScale(Number($('ts-num').value)));

    // twin actions
    $('b-pause').addEventListener('click', () => this.action('pause'));
    $('b-resume').addEventListener('click', () => this.action('resume'));
    $('b-reset').addEventListener('click', ev => { if (armed(ev.currentTarget, 'Reset?')) this.action('reset'); });
    $('b-fork').addEventListener('click', () => this.id() && this.app.fleet.fork(this.id()));
    $('b-delete').addEventListener('click', ev => { if (this.id() && armed(ev.currentTarget, 'Delete?')) this.app.fleet.remove(this.id()); });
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
    if (free('heading', 'heading-range', 'heading-num')) {
      const sp = c.heading.setpoint_deg;
      if (Number.isFinite(sp)) { $('heading-num').value = short(sp); $('heading-range').value = String(Math.round(sp)); }
    }
    if (free('sea', 'sea-select', 'sea-hs', 'sea-t1', 'enc-range', 'enc-num', 'enc-mode')) {
      const s = c.sea;
      $('sea-select').value = isCustomSea(s, this.contract.seaStates) ? 'custom' : String(s.sea_state);
      $('sea-hs').value = Number.isFinite(s.hs_m) ? String(s.hs_m) : '';
      $('sea-t1').value = Number.isFinite(s.t1_s) ? String(s.t1_s) : '';
      if (Number.isFinite(s.encounter_angle_deg)) { $('enc-num').value = short(s.encounter_angle_deg, 2); $('enc-range').value = String(Math.round(s.encounter_angle_deg)); }
      $('enc-mode').value = s.encounter_mode;
      this.showCustomSea();
    }
    for (const b of $('mode-seg').querySelectorAll('button')) b.classList.toggle('on', b.dataset.mode === c.controller.mode);
    if (free('gains')) {
      for (const input of this.gainInputs) {
        if (input === focused) continue;
        const v = getAt(c, input.dataset.pointer);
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

  // The range check of the inputs (the document's ranges) before a request: a refused request
  // is a console error, and the message here is quicker.
  invalid(label, controls) {
    const bad = firstInvalid(controls.map(c => (typeof c === 'string' ? $(c) : c)));
    if (!bad) return false;
    say(this.msg, `${label}: ${bad.el.getAttribute('aria-label') || bad.el.dataset.pointer || bad.el.id} — ${bad.message}`);
    return true;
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
    const f = this.headingField;
    const v = Number($('heading-num').value);
    if ($('heading-num').value.trim() === '' || !Number.isFinite(v)) { say(this.msg, `Heading: enter a number of degrees in ${rangeText(f)}.`); return; }
    // a range of one turn ([-180, 180)): wrap what the user typed into it
    const turn = f.min !== null && f.max !== null && f.max - f.min === 360;
    const sp = turn ? wrapTurn(v, f.min) : v;
    const why = checkNumber(f, sp);
    if (why) { say(this.msg, `Heading: ${why}.`); return; }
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
    this.run('Controller', id => api.setController(id, body), null, `Controller → ${MODE_LABELS[body.mode] || body.mode}.`);
  }

  // Every gain shown (the twin's values, edited or not), merged onto the current controller.
  sendGains() {
    if (this.invalid('Gains', this.gainInputs)) return;
    const body = readFields(this.gainInputs, { strip: '/controller' });
    if (!Object.keys(body).length) { say(this.msg, 'Gains: nothing to apply.'); return; }
    this.run('Gains', id => api.setController(id, body), 'gains', 'Gains applied.');
  }

  sendTimeScale(v) {
    const why = checkNumber(this.timeScaleField, v);
    if (why) { say(this.msg, `Time scale: ${why} (${rangeText(this.timeScaleField)}).`); return; }
    this.run('Time scale', id => api.patchTwin(id, { time_scale: v }), 'ts', `Time scale ${v}×.`);
  }

  action(what) {
    this.run(what[0].toUpperCase() + what.slice(1), id => api.action(id, what), null, `${what} done.`);
  }
}

// "What if the sea gets worse in the next 10 min?": POST /twins/{id}/forecast runs a copy of
// the watched twin ahead on the server with the chosen changes; the predicted metrics are shown
// beside the live ones (the live twin is untouched). The request asks for an ensemble of
// ENSEMBLE_MEMBERS (docs/api.md "Forecast"): the predicted column is then the members' mean over
// the horizon and the next one their 10-90 % band.

import { api } from './api.js';
import { $, fmt, fmtPct, fmtKn, fillSeaSelect, say, seaLabel, modeLabel, MODE_LABELS } from './format.js';
import { fillEnumSelect } from './forms.js';
import { allowedChoices } from './schema.js';

// Horizons offered (those the document's horizon_s range allows); 10 min is preselected.
const HORIZON_CHOICES_S = [120, 300, 600, 1800];
const DEFAULT_HORIZON_S = 600;
const ENSEMBLE_MEMBERS = 20;

const ROWS = [
  ['RSR(φ)', m => fmtPct(m.rsr_roll_pct)],
  ['RSR(φ̇)', m => fmtPct(m.rsr_roll_rate_pct)],
  ['RMS roll', m => fmt(m.rms_roll_deg, 2, '°')],
  ['RMS roll, no control', m => fmt(m.rms_roll_shadow_deg, 2, '°')],
  ['rudder max', m => fmt(m.rudder_max_deg, 1, '°')],
  ['fin force max', m => fmtKn(m.fin_force_max_n)],
  ['rudder rate-limited', m => fmtPct(m.rudder_rate_limited_pct)],
  ['heading error RMS', m => fmt(m.heading_error_rms_deg, 2, '°')],
];

export class Forecast {
  constructor(app) {
    this.app = app;
    this.contract = app.contract;
    this.msg = $('fc-msg');
    this.view = null;
    this.lastSeaKey = null;
    this.busy = false;
    fillEnumSelect($('fc-mode'), this.contract.config('/controller/mode'), { labels: MODE_LABELS, blank: 'as now' });
    const hz = $('fc-horizon');
    for (const s of allowedChoices(this.contract.field('ForecastRequest', '/horizon_s'), HORIZON_CHOICES_S)) {
      hz.append(new Option(`${s / 60} min`, String(s), false, s === DEFAULT_HORIZON_S));
    }
    $('fc-run').addEventListener('click', () => this.run());
    $('fc-sea').addEventListener('change', () => { this.userPicked = true; });
    this.setEnabled(false);
  }

  setEnabled(on) {
    for (const id of ['fc-sea', 'fc-mode', 'fc-horizon', 'fc-run']) $(id).disabled = !on || (id === 'fc-run' && this.busy);
  }

  // Rebuilds the sea choices around the twin's current sea: default = one sea state worse.
  sync(view) {
    this.view = view;
    this.setEnabled(!!view);
    const sea = view ? view.config.sea : null;
    const key = sea ? JSON.stringify(sea) : null;
    if (key === this.lastSeaKey) return;
    this.lastSeaKey = key;
    const sel = $('fc-sea');
    const keep = this.userPicked ? sel.value : null;
    const presets = this.contract.seaStates;
    fillSeaSelect(sel, presets, { extra: [['', `as now (${seaLabel(sea, presets)})`]] });
    // the next preset up, or the last one
    const worse = sea ? (presets.find(p => p.sea_state > sea.sea_state) || presets[presets.length - 1]).sea_state : null;
    sel.value = keep !== null && [...sel.options].some(o => o.value === keep) ? keep : worse !== null ? String(worse) : '';
    $('fc-table').classList.add('hidden');
  }

  // `extra`: changes another panel adds to the form's (the roll polar: a course and a speed),
  // named by `label` in the result's heading.
  async run(extra = null, label = '') {
    const id = this.app.watchedId();
    if (!id || this.busy) return;
    const horizon = Number($('fc-horizon').value);
    const changes = {};
    const sea = $('fc-sea').value;
    if (sea !== '') changes.sea = { sea_state: Number(sea) };
    const mode = $('fc-mode').value;
    if (mode) changes.controller = { mode };
    if (extra) Object.assign(changes, extra);
    const body = { horizon_s: horizon, ensemble: ENSEMBLE_MEMBERS };
    if (Object.keys(changes).length) body.changes = changes;
    this.busy = true;
    this.setEnabled(true);
    say(this.msg, `Simulating ${horizon / 60} min ahead on the server…`, true);
    const t0 = performance.now();
    try {
      const { data } = await api.forecast(id, body);
      // the window metrics of the live twin beside the ensemble's mean and band over the
      // horizon (docs/api.md "Forecast", "Twin view"); an answer without an ensemble (a server
      // that predates it) shows its window block
      const live = this.app.watch.view ? this.app.watch.view.metrics.window : null;
      const stat = k => data.ensemble ? Object.fromEntries(Object.entries(data.ensemble.metrics).map(([m, s]) => [m, s[k]])) : null;
      const predicted = data.ensemble ? stat('mean') : data.metrics.window;
      this.render(live, predicted, data, horizon, changes, data.ensemble ? { p10: stat('p10'), p90: stat('p90'), n: data.ensemble.n } : null, label);
      say(this.msg, `Predicted in ${((performance.now() - t0) / 1000).toFixed(1)} s (wall) for ${horizon} s of ship time.`, true);
    } catch (e) {
      say(this.msg, `Forecast refused: ${e.describe ? e.describe() : e}`);
    } finally {
      this.busy = false;
      this.setEnabled(!!this.view);
    }
  }

  render(live, predicted, data, horizon, changes, band, extraLabel = '') {
    const body = $('fc-body');
    body.textContent = '';
    for (const [label, f] of ROWS) {
      const tr = document.createElement('tr');
      const cells = [label, live ? f(live) : '—', predicted ? f(predicted) : '—'];
      if (band) cells.push(`${f(band.p10)} – ${f(band.p90)}`);
      cells.forEach((text, i) => {
        const td = document.createElement('td');
        td.textContent = text;
        if (i === 3) td.className = 'fc-band';
        tr.append(td);
      });
      body.append(tr);
    }
    const what = [changes.sea ? `SS${changes.sea.sea_state}` : null, changes.controller ? modeLabel(changes.controller.mode) : null, extraLabel].filter(Boolean).join(', ');
    const at = ` (t = ${fmt(data.t_s, 0)} s)`;
    $('fc-col').textContent = `${band ? 'mean ' : ''}in ${horizon / 60} min${what ? ', ' + what : ''}${at}`;
    $('fc-band-col').textContent = band ? `10–90 % of ${band.n}` : '';
    $('fc-band-col').classList.toggle('hidden', !band);
    $('fc-table').classList.remove('hidden');
  }
}

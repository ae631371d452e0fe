// The estimated sea of a measured twin: what the estimator has learnt of the waves from the
// ship's motion (the twin view's `estimate.sea`), beside the configured sea it started from, its
// prior. The wave filter's centre ω0 (the frequency the waves meet the ship at) and its gains
// K_w,fin, K_w,rudder are what the estimator tracks; Hs and T1 are worked out from them by the
// server, and in following seas one encounter frequency belongs to up to three wave frequencies
// (the rising and falling sides of ω_e(ω) = ω − ω² U cos χ / g, and the ship overtaking the
// waves), so each branch is listed with the one the server's rule chose marked.
//
// Every value comes from documented members of `estimate.sea` (the served document's
// SeaEstimate and SeaBranch; JSON null where not known yet, and a standard deviation that is null
// has no finite value, as T1's at the tangent point where two branches meet) and is shown as it
// is, in the units the labels name: no physics of the page's own. The functions down to SeaPanel
// are pure (no DOM; tests/web/unit/sea.test.mjs).

import { $, fmt, setText } from './format.js';
import { BAND_SD, isMeasured } from './measured.js';

const finite = v => (typeof v === 'number' && Number.isFinite(v) ? v : null);

// Decimals that show `ref` with `sig` significant digits (0.004 with 3 digits: 5, "0.00400");
// `fallback` when `ref` is not a finite non-zero number.
export function decimalsFor(ref, sig = 3, fallback = 3) {
  const r = finite(ref);
  if (r === null || r === 0) return fallback;
  return Math.min(10, Math.max(0, sig - 1 - Math.floor(Math.log10(Math.abs(r)))));
}

// "2.30 ± 0.40 m": a value and BAND_SD (2) of its standard deviations, the same band the charts
// draw; "2.30 m ± —" when the sd is null, not finite or negative (no finite uncertainty: not
// determined); "—" without a value. `scale` divides both (N -> kN: 1000).
export function pmText(value, sd, { digits = 2, unit = '', scale = 1, k = BAND_SD } = {}) {
  const v = finite(value);
  if (v === null) return '—';
  const u = unit ? ` ${unit}` : '';
  const s = finite(sd);
  if (s === null || s < 0) return `${fmt(v / scale, digits)}${u} ± —`;
  return `${fmt(v / scale, digits)} ± ${fmt((k * s) / scale, digits)}${u}`;
}

// "0.640 rad/s", "—" without a value.
export function valueText(value, { digits = 2, unit = '', scale = 1 } = {}) {
  const v = finite(value);
  if (v === null) return '—';
  return `${fmt(v / scale, digits)}${unit ? ` ${unit}` : ''}`;
}

// The rows of the sea table: [key, label, tooltip, value member, sd member, prior member, format].
// A row without an sd member shows the value alone; without a prior member the prior cell is
// empty (the configured sea does not give one), while a prior member that is null shows "—".
const SEA_ROWS = [
  ['omega0', 'ω0 encounter', 'The wave filter\'s centre: the frequency at which the waves meet the ship (the encounter frequency)',
    'omega0_rad_s', 'omega0_sd_rad_s', 'omega0_rad_s', { digits: 3, unit: 'rad/s' }],
  ['kw_fin', 'K_w,fin gain', 'The gain of the wave input that rolls the ship through the fins\' column (N√s)',
    'kw_fin', 'kw_fin_sd', 'kw_fin', { digits: 1, unit: 'kN√s', scale: 1000 }],
  ['wave_fin_sigma', 'σ fin channel', 'The fin-channel wave input\'s stationary RMS output: a force on the roll, as the fins\' force is',
    'wave_fin_sigma_n', null, null, { digits: 1, unit: 'kN', scale: 1000 }],
  ['hs', 'Hs', 'The significant wave height of the chosen branch',
    'hs_m', 'hs_sd_m', 'hs_m', { digits: 2, unit: 'm' }],
  ['t1', 'T1', 'The mean wave period of the chosen branch',
    't1_s', 't1_sd_s', 't1_s', { digits: 1, unit: 's' }],
  ['kw_rudder', 'K_w,rudder gain', 'The gain of the wave input on the yaw through the rudder\'s column (rad√s)',
    'kw_rudder', 'kw_rudder_sd', 'kw_rudder', { sig: 3, unit: 'rad√s' }],
];

// The steady offsets (`steady`): what the waves' filters cannot hold, a constant moment or a
// sensor's bias; the configured model has none, so their prior is 0.
const STEADY_ROWS = [
  ['rudder_offset', 'steady rudder offset', 'A constant yaw moment (wind, current) or a rudder sensor\'s bias, as a rudder angle added to the measured one',
    'rudder_offset_deg', 'rudder_offset_sd_deg', { digits: 2, unit: '°' }],
  ['fin_offset', 'steady fin offset', 'A constant roll moment (wind heel, a list) or a roll or fin-force sensor\'s bias, as a fin force added to the measured one',
    'fin_force_offset_n', 'fin_force_offset_sd_n', { digits: 2, unit: 'kN', scale: 1000 }],
];

// The roll mode: scales on the configured (nominal) model's roll restoring and damping, whose
// configured value is therefore 1, and the natural frequency and damping ratio they give.
const ROLL_ROWS = [
  ['restoring_scale', 'restoring scale', 'Factor on the model\'s roll restoring (GM, K_φφφ) that the measurements point to',
    'restoring_scale', 'restoring_scale_sd', { digits: 2 }],
  ['damping_scale', 'damping scale', 'Factor on the model\'s roll damping that the measurements point to',
    'damping_scale', 'damping_scale_sd', { digits: 2 }],
  ['natural_frequency', 'natural freq. ω_n', 'The roll mode\'s undamped natural frequency with these scales',
    'natural_frequency_rad_s', null, { digits: 3, unit: 'rad/s' }],
  ['damping_ratio', 'damping ratio ζ', 'The roll mode\'s damping ratio with these scales',
    'damping_ratio', null, { digits: 3 }],
];
const NOMINAL = '1 (the model\'s)';

// How the page names the server's branch rules (a rule without words here is named as it is).
export const BRANCH_RULE_WORDS = {
  nearest_prior_t1: 'the branch whose T1 is nearest the configured T1',
};

// {key, label, title, value, prior} of every row of the sea and roll-mode tables for
// `estimate.sea` (an object; null fields render as "—"); a row whose value comes with a warning
// also has `flag` (its value is then "flag (numbers)").
export function seaRows(sea) {
  const s = sea && typeof sea === 'object' ? sea : {};
  const prior = s.prior && typeof s.prior === 'object' ? s.prior : {};
  const rows = [];
  for (const [key, label, title, vk, sdk, pk, f0] of SEA_ROWS) {
    const f = { ...f0 };
    if (f.sig) {
      // a gain of a few thousandths: the digits the prior (else the value) needs
      f.digits = decimalsFor(finite(prior[pk]) ?? finite(s[vk]), f.sig);
      delete f.sig;
    }
    const shown = sdk ? pmText(s[vk], s[sdk], f) : valueText(s[vk], f);
    const row = { key, label, title, value: shown, prior: pk ? valueText(prior[pk], f) : '' };
    if (key === 'kw_rudder' && s.rudder_observable === false) {
      // the data did not pin it (its sd stayed above half the prior's): say so first
      row.flag = 'not observable';
      row.value = `${row.flag} (${shown})`;
    }
    rows.push(row);
  }
  const steady = s.steady && typeof s.steady === 'object' ? s.steady : {};
  for (const [key, label, title, vk, sdk, f] of STEADY_ROWS) {
    rows.push({ key, label, title, value: pmText(steady[vk], steady[sdk], f), prior: valueText(0, f) });
  }
  return rows;
}

export function rollModeRows(sea) {
  const rm = sea && sea.roll_mode && typeof sea.roll_mode === 'object' ? sea.roll_mode : null;
  const notEstimated = !rm || rm.estimated === false;
  return ROLL_ROWS.map(([key, label, title, vk, sdk, f]) => {
    let value;
    if (!rm) value = '—';
    else if (sdk && notEstimated) value = 'not estimated';
    else value = sdk ? pmText(rm[vk], rm[sdk], f) : valueText(rm[vk], f);
    return { key, label, title, value, prior: sdk ? NOMINAL : '' };
  });
}

// The chosen branch's index into `branches`, or null (none chosen, or an index outside).
export function chosenBranch(sea) {
  const n = sea && Array.isArray(sea.branches) ? sea.branches.length : 0;
  const b = sea ? sea.branch : null;
  return Number.isInteger(b) && b >= 0 && b < n ? b : null;
}

// One row per branch: {index, chosen, cells: [number, ω wave (", overtaking" where the ship
// outruns the waves: `overtaking`), T1 ± 2 sd, Hs ± 2 sd, calibration, mark]}; the number counts
// from 1.
export function branchRows(sea) {
  if (!sea || !Array.isArray(sea.branches)) return [];
  const chosen = chosenBranch(sea);
  return sea.branches.map((b, i) => {
    const x = b && typeof b === 'object' ? b : {};
    const preset = Number.isInteger(x.preset) ? `SS${x.preset}` : '—';
    const cal = x.in_calibration === true ? 'T1 inside' : x.in_calibration === false ? 'T1 outside' : '—';
    return {
      index: i,
      chosen: i === chosen,
      cells: [String(i + 1), `${valueText(x.omega_wave_rad_s, { digits: 3, unit: 'rad/s' })}${x.overtaking === true ? ', overtaking' : ''}${x.beyond_peak === true ? ', the peak (the estimate lies above it)' : ''}`,
        pmText(x.t1_s, x.t1_sd_s, { digits: 1, unit: 's' }), pmText(x.hs_m, x.hs_sd_m, { digits: 2, unit: 'm' }),
        `${preset} · ${cal}`, i === chosen ? '◀ chosen' : ''],
    };
  });
}

// The sentence above the branches: how many, which was chosen and by which rule.
export function branchSummary(sea) {
  if (!sea || typeof sea !== 'object') return '';
  const n = Array.isArray(sea.branches) ? sea.branches.length : 0;
  if (n === 0) return 'No branch: the encounter frequency gives no wave period yet.';
  const chosen = chosenBranch(sea);
  if (n === 1) return chosen === null ? 'One branch, not chosen.' : 'One branch: one wave frequency meets the ship at this encounter frequency.';
  const head = `${n} branches: in following seas up to three wave frequencies meet the ship at the same encounter frequency`;
  if (chosen === null) return `${head}; none is chosen.`;
  const rule = typeof sea.branch_rule === 'string' && sea.branch_rule ? sea.branch_rule : null;
  const words = rule && Object.prototype.hasOwnProperty.call(BRANCH_RULE_WORDS, rule) ? BRANCH_RULE_WORDS[rule] : null;
  const priorT1 = sea.prior ? finite(sea.prior.t1_s) : null;
  const why = !rule ? ', by a rule the server does not name'
    : `, by the rule ${rule}${words ? ` (${words}${rule === 'nearest_prior_t1' && priorT1 !== null ? `, ${fmt(priorT1, 1)} s` : ''})` : ''}`;
  return `${head}. Chosen: ${chosen + 1}${why}.`;
}

// What the panel shows for a twin view: {show, waiting, rows, roll, branches, summary, note}.
// Shown for a measured twin whose view's `estimate` has a member `sea` (the server estimates
// the sea); `sea` null: no estimate yet.
export function seaPanelModel(view) {
  const est = view && view.estimate && typeof view.estimate === 'object' ? view.estimate : null;
  const show = isMeasured(view) && !!est && Object.prototype.hasOwnProperty.call(est, 'sea');
  if (!show) return { show: false };
  const sea = est.sea && typeof est.sea === 'object' ? est.sea : null;
  if (!sea) return { show: true, waiting: true, rows: [], roll: [], branches: [], summary: '', note: '' };
  return {
    show: true,
    waiting: false,
    rows: seaRows(sea),
    roll: rollModeRows(sea),
    branches: branchRows(sea),
    summary: branchSummary(sea),
    note: typeof sea.note === 'string' ? sea.note : '',
  };
}

// The panel "Sea (estimated)" under the estimator panel. Fed by the twin view the watched twin
// already polls every second (js/watch.js): no request of its own.
export class SeaPanel {
  constructor() {
    this.panel = $('sea-panel');
    this.key = null;
  }

  update(view) {
    const m = seaPanelModel(view);
    this.panel.classList.toggle('hidden', !m.show);
    const key = JSON.stringify(m);
    if (key === this.key) return;
    this.key = key;
    if (!m.show) return;
    $('sea-waiting').classList.toggle('hidden', !m.waiting);
    $('sea-tables').classList.toggle('hidden', m.waiting);
    fillRows($('sea-body'), m.rows);
    fillRows($('sea-roll-body'), m.roll);
    setText($('sea-branch-text'), m.summary);
    const body = $('sea-branches-body');
    body.textContent = '';
    for (const b of m.branches) {
      const tr = document.createElement('tr');
      tr.dataset.branch = String(b.index);
      tr.classList.toggle('chosen', b.chosen);
      for (const text of b.cells) {
        const td = document.createElement('td');
        td.textContent = text;
        tr.append(td);
      }
      body.append(tr);
    }
    // a single branch is the table above; several are listed
    $('sea-branches').classList.toggle('hidden', m.branches.length < 2);
    const note = $('sea-note');
    setText(note, m.note);
    note.classList.toggle('hidden', !m.note);
  }
}

function fillRows(body, rows) {
  body.textContent = '';
  for (const r of rows) {
    const tr = document.createElement('tr');
    tr.dataset.key = r.key;
    for (const [i, text] of [r.label, r.value, r.prior].entries()) {
      const td = document.createElement(i === 0 ? 'th' : 'td');
      if (i === 1 && r.flag && text.startsWith(`${r.flag} `)) {
        // the warning on a line of its own, the numbers after it (the text stays r.value)
        const flag = document.createElement('span');
        flag.className = 'sea-flag';
        flag.textContent = r.flag;
        td.append(flag, document.createTextNode(text.slice(r.flag.length)));
      } else td.textContent = text;
      if (i === 0) { td.title = r.title; td.scope = 'row'; }
      tr.append(td);
    }
    body.append(tr);
  }
}

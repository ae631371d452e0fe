// A measured twin shown as such: its state is an estimate from a ship's measurements (docs/api.md
// "Measured twins"), so the page draws the measured roll and heading over the estimate with the
// estimate's ±2 sd band, says how the estimator is doing (its tracking status and its normalised
// innovation squared, NIS, with the degrees of freedom) and puts the controller's advice beside
// the measured rudder and fin. It also makes a measured twin that follows a simulated one
// ("feed_from", the server's demo feed).
//
// Every value comes from documented fields of documented messages: the telemetry frame's
// `tracking`, `nis`, `nis_dof`, `sd_phi_deg`, `sd_psi_deg`, `phi_meas_deg`, `psi_meas_deg`,
// `advised_delta_deg`, `advised_fin_force_n`, and the twin view's `config.source` and `estimate`.
// The functions down to MeasuredPanel are pure (no DOM; tests/web/unit/measured.test.mjs).

import { $, fmt, fmtKn, setText } from './format.js';

// The telemetry frame fields of the overlay, by what the page draws.
export const MEASURED = Object.freeze({
  phiMeas: 'phi_meas_deg', psiMeas: 'psi_meas_deg', sdPhi: 'sd_phi_deg', sdPsi: 'sd_psi_deg',
  advisedDelta: 'advised_delta_deg', advisedFin: 'advised_fin_force_n', nis: 'nis', nisDof: 'nis_dof',
  tracking: 'tracking',
});

// How many standard deviations the band around the estimate spans on each side.
export const BAND_SD = 2;

// What each tracking status means, in the page's words (the values themselves are the
// document's enum; a value the page has no words for is shown as it is, neutral).
const TRACKING_WORDS = {
  converging: 'The estimator is still settling: too few updates, or its roll uncertainty is still large',
  tracking: 'The estimate follows the measurements: the NIS is inside its 95 % band',
  degraded: 'The measurements disagree with the model (NIS outside its band too often, or many items gated out)',
  stale: 'No measurement has arrived for longer than sensors.stale_after_s: the estimate is not moving',
};

// The source of a twin view: "measured" or "simulated" (a view without `source` is a simulated
// twin of a server that has no measured twins).
export function sourceOf(view) {
  const s = view && view.config ? view.config.source : undefined;
  return typeof s === 'string' ? s : 'simulated';
}
export function isMeasured(view) { return sourceOf(view) === 'measured'; }

// {cls, label, hint} of a tracking status for the badge; null when there is none (a simulated
// twin's frames carry `none`, or no field at all).
export function trackingBadge(status) {
  if (typeof status !== 'string' || status === '' || status === 'none') return null;
  const known = Object.prototype.hasOwnProperty.call(TRACKING_WORDS, status);
  return { cls: known ? `tracking-${status}` : 'tracking-other', label: status, hint: known ? TRACKING_WORDS[status] : '' };
}

// "2.31 (3 dof)"; "— (3 dof)" before the first update; "—" without a dof.
export function nisText(nis, dof) {
  const d = Number.isInteger(dof) && dof > 0 ? ` (${dof} dof)` : '';
  if (!d) return Number.isFinite(nis) ? fmt(nis, 2) : '—';
  return `${Number.isFinite(nis) ? fmt(nis, 2) : '—'}${d}`;
}

// The band center ± k·sd as two columns [upper, lower]; a point without a finite center or a
// positive finite sd is null in both (no band where the server reports no uncertainty).
export function bandColumns(center, sd, k = BAND_SD) {
  const n = center.length;
  const upper = new Array(n), lower = new Array(n);
  for (let i = 0; i < n; i++) {
    const c = center[i], s = sd ? sd[i] : null;
    if (Number.isFinite(c) && Number.isFinite(s) && s > 0) {
      upper[i] = c + k * s;
      lower[i] = c - k * s;
    } else {
      upper[i] = null;
      lower[i] = null;
    }
  }
  return [upper, lower];
}

// `value` moved by whole turns to the turn nearest to `ref` (both in degrees), so a heading the
// ship reports in [0, 360) sits next to the unwrapped heading it is compared with. null stays
// null, and without a reference the value is unchanged.
export function nearestTurn(value, ref) {
  if (value === null || value === undefined || !Number.isFinite(value)) return null;
  if (ref === null || ref === undefined || !Number.isFinite(ref)) return value;
  return value + 360 * Math.round((ref - value) / 360);
}
export function alignTurns(values, refs) {
  const out = new Array(values.length);
  for (let i = 0; i < values.length; i++) out[i] = nearestTurn(values[i], refs[i]);
  return out;
}

// The body of POST /api/v1/twins for a measured twin that follows the twin of `view`: source
// "measured", feed_from its id, a name saying so (cut to the document's maxLength), and the
// followed twin's sea and speed, the sea the estimator is told to expect (its process noise),
// keeping only the members the document's TwinConfig has (`seaFields`: names of /sea's fields;
// `hasSpeed`: whether /speed_mps is one).
export function followRequest(view, { nameMaxLength = null, seaFields = [], hasSpeed = false } = {}) {
  if (!view || typeof view.id !== 'string') throw new Error('no twin to follow');
  let name = `${view.name || view.id} · measured`;
  if (Number.isInteger(nameMaxLength) && [...name].length > nameMaxLength) name = [...name].slice(0, nameMaxLength).join('');
  const body = { name, source: 'measured', feed_from: view.id };
  const c = view.config || {};
  if (c.sea && typeof c.sea === 'object') {
    const sea = {};
    for (const k of seaFields) if (c.sea[k] !== undefined && c.sea[k] !== null) sea[k] = c.sea[k];
    if (Object.keys(sea).length) body.sea = sea;
  }
  if (hasSpeed && Number.isFinite(c.speed_mps)) body.speed_mps = c.speed_mps;
  return body;
}

// Whether the document lets the page make a measured twin that follows another: TwinConfig has
// `source` with the value "measured" and a string `feed_from`.
export function canFollow(configFieldNames, sourceField) {
  return configFieldNames.includes('feed_from') && configFieldNames.includes('source') &&
    !!sourceField && Array.isArray(sourceField.options) && sourceField.options.includes('measured');
}

// "−2.1° · advised −3.4°": a measured actuator and the controller's advice beside it.
export function advisedText(measured, advised, format) {
  return `${format(measured)} · advised ${format(advised)}`;
}

// The measured twin's panel above the charts: tracking badge, NIS, the estimator's counters
// (twin view `estimate`), the advised rudder and fin beside the measured ones. Hidden for a
// simulated twin.
export class MeasuredPanel {
  constructor() {
    this.panel = $('measured-panel');
  }

  // view: the twin view (or null); frame: the newest telemetry frame (or null).
  update(view, frame) {
    const on = isMeasured(view);
    this.panel.classList.toggle('hidden', !on);
    if (!on) return;
    const f = frame || {};
    const est = view.estimate || {};
    const status = typeof f[MEASURED.tracking] === 'string' ? f[MEASURED.tracking] : est.tracking;
    const badge = trackingBadge(status);
    const el = $('m-tracking');
    setText(el, badge ? badge.label : '—');
    el.className = `badge tracking ${badge ? badge.cls : ''}`;
    el.title = badge ? badge.hint : '';
    setText($('m-tracking-hint'), badge && badge.hint ? `${badge.hint}.` : '');
    const nis = Number.isFinite(f[MEASURED.nis]) ? f[MEASURED.nis] : est.nis;
    const dof = Number.isInteger(f[MEASURED.nisDof]) ? f[MEASURED.nisDof] : est.nis_dof;
    setText($('m-nis'), nisText(nis, dof));
    setText($('m-nis-inside'), Number.isFinite(est.nis_inside) ? `Recent updates with the NIS inside its 95 % band: ${fmt(100 * est.nis_inside, 0)} %.` : '');
    const count = v => (Number.isFinite(v) ? String(v) : '—');
    setText($('m-counts'), `${count(est.updates)} · ${count(est.gated)} · ${count(est.resets)}`);
    setText($('m-age'), Number.isFinite(est.last_item_age_s) ? `${fmt(est.last_item_age_s, 1)} s` : '—');
    setText($('m-feed'), view.config && view.config.feed_from ? `Following ${view.config.feed_from}` : 'Fed by the ship');
    setText($('m-rudder'), advisedText(f.delta_deg, f[MEASURED.advisedDelta], v => fmt(v, 1, '°')));
    setText($('m-fin'), advisedText(f.fin_force_n, f[MEASURED.advisedFin], fmtKn));
  }
}

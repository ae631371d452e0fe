// Small formatting and DOM helpers shared by the dashboard modules.

// Sea-state presets come from the server (GET /api/v1/sea-states, js/contract.js): a list of
// {sea_state, hs_m, t1_s}; the helpers below take that list.

export const $ = id => document.getElementById(id);

export function fmt(v, digits = 1, unit = '') {
  if (v === null || v === undefined || !Number.isFinite(v)) return '—';
  let t = v.toFixed(digits);
  if (/^-0(\.0*)?$/.test(t)) t = t.slice(1);   // no "-0" for a value that rounds to zero
  return `${t}${unit}`;
}
export function fmtPct(v) { return fmt(v, 1, ' %'); }
export function fmtKn(n) { return Number.isFinite(n) ? `${(n / 1000).toFixed(1)} kN` : '—'; }

// A number as short text: 2.5 -> "2.5", 6 -> "6", 0.30000000000000004 -> "0.3".
export function short(v, digits = 3) {
  return Number.isFinite(v) ? String(+v.toFixed(digits)) : '—';
}

// "SS3 · Hs 0.3 m · T1 6 s"; a preset without waves (hs_m 0) is "SS0 calm (no waves)".
export function presetLabel(p) {
  if (!(p.hs_m > 0)) return `SS${p.sea_state} calm (no waves)`;
  return `SS${p.sea_state} · Hs ${short(p.hs_m)} m · T1 ${short(p.t1_s)} s`;
}

export function presetFor(presets, seaState) {
  return presets.find(p => p.sea_state === seaState) || null;
}

// "SS5", or "Hs 2.1/7" when the configuration gives its own Hs and T1 (a twin view's
// config.sea: sea_state, hs_m, t1_s) that differ from its preset's.
export function seaLabel(sea, presets) {
  if (!sea) return '—';
  const p = presetFor(presets, sea.sea_state);
  const custom = Number.isFinite(sea.hs_m) && Number.isFinite(sea.t1_s) &&
    (!p || Math.abs(p.hs_m - sea.hs_m) > 1e-9 || Math.abs(p.t1_s - sea.t1_s) > 1e-9);
  if (custom) return `Hs ${short(sea.hs_m, 2)}/${short(sea.t1_s, 1)}`;
  return Number.isInteger(sea.sea_state) ? `SS${sea.sea_state}` : '—';
}
export function isCustomSea(sea, presets) { return seaLabel(sea, presets).startsWith('Hs'); }

// How the page names the values of two enums of the document (the values come from it; a value
// without a name here is shown as it is).
export const MODE_LABELS = { vsc: 'VSC', baseline: 'PD baseline', off: 'Off' };
export const ENCOUNTER_MODE_LABELS = { fixed: 'fixed to ship (paper)', follows_heading: 'waves fixed in space' };

// The short name of a controller mode (fleet table).
export function modeLabel(mode) {
  return { vsc: 'VSC', baseline: 'PD', off: 'off' }[mode] || (mode ?? '—');
}

export function setText(el, text) { if (el.textContent !== text) el.textContent = text; }

// Options of a sea-state <select>: `extra` [value, label] pairs first, then every preset, then
// (custom) an entry for a sea given by Hs and T1.
export function fillSeaSelect(select, presets, { custom = false, extra = [] } = {}) {
  select.textContent = '';
  for (const [value, label] of extra) select.append(new Option(label, value));
  for (const p of presets) select.append(new Option(presetLabel(p), String(p.sea_state)));
  if (custom) select.append(new Option('custom Hs / T1…', 'custom'));
}

// Angle in degrees wrapped to (-180, 180].
export function wrap180(deg) {
  const w = ((deg % 360) + 360) % 360;
  return w > 180 ? w - 360 : w;
}
export function wrap360(deg) { return ((deg % 360) + 360) % 360; }

// Shows a message in a message line; ok=true for confirmations. Clears after a while.
export function say(el, text, ok = false) {
  el.textContent = text;
  el.classList.toggle('ok', ok);
  clearTimeout(el._sayTimer);
  if (text) el._sayTimer = setTimeout(() => { el.textContent = ''; }, ok ? 4000 : 12000);
}

// Two-click confirmation for destructive buttons (no window.confirm: it blocks the page).
export function armed(button, label = 'Sure?') {
  if (button.classList.contains('armed')) {
    button.classList.remove('armed');
    button.textContent = button.dataset.label;
    clearTimeout(button._armTimer);
    return true;
  }
  button.dataset.label = button.textContent;
  button.textContent = label;
  button.classList.add('armed');
  button._armTimer = setTimeout(() => {
    button.classList.remove('armed');
    button.textContent = button.dataset.label;
  }, 3000);
  return false;
}

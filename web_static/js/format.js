// Small formatting and DOM helpers shared by the dashboard modules.

// Sea-state presets of docs/model.md §5.2 (Hs m, T1 s); 3 and 5 are the paper's.
export const SEA_PRESETS = [
  { state: 0, hs: 0, t1: 0, name: 'calm (no waves)' },
  { state: 1, hs: 0.05, t1: 3.5 },
  { state: 2, hs: 0.15, t1: 5.0 },
  { state: 3, hs: 0.3, t1: 6.0 },
  { state: 4, hs: 1.2, t1: 6.8 },
  { state: 5, hs: 2.5, t1: 7.5 },
  { state: 6, hs: 4.0, t1: 8.5 },
];

export const $ = id => document.getElementById(id);

export function fmt(v, digits = 1, unit = '') {
  if (v === null || v === undefined || !Number.isFinite(v)) return '—';
  let t = v.toFixed(digits);
  if (/^-0(\.0*)?$/.test(t)) t = t.slice(1);   // no "-0" for a value that rounds to zero
  return `${t}${unit}`;
}
export function fmtPct(v) { return fmt(v, 1, ' %'); }
export function fmtKn(n) { return Number.isFinite(n) ? `${(n / 1000).toFixed(1)} kN` : '—'; }

export function presetLabel(p) {
  return p.state === 0 ? `SS0 ${p.name}` : `SS${p.state} · Hs ${p.hs} m · T1 ${p.t1} s`;
}

// "SS5", or "Hs 2.1 m / T1 7 s" when the twin overrides the preset.
export function seaLabel(sea) {
  if (!sea) return '—';
  const p = SEA_PRESETS.find(x => x.state === sea.sea_state);
  const custom = Number.isFinite(sea.hs_m) && Number.isFinite(sea.t1_s) &&
    (!p || Math.abs(p.hs - sea.hs_m) > 1e-9 || Math.abs(p.t1 - sea.t1_s) > 1e-9);
  if (custom) return `Hs ${+sea.hs_m.toFixed(2)}/${+sea.t1_s.toFixed(1)}`;
  return Number.isInteger(sea.sea_state) ? `SS${sea.sea_state}` : '—';
}
export function isCustomSea(sea) { return seaLabel(sea).startsWith('Hs'); }

export function modeLabel(mode) {
  return { vsc: 'VSC', baseline: 'PD', off: 'off' }[mode] || (mode ?? '—');
}

export function setText(el, text) { if (el.textContent !== text) el.textContent = text; }

export function fillSeaSelect(select, { custom = false, extra = [] } = {}) {
  select.textContent = '';
  for (const [value, label] of extra) select.append(new Option(label, value));
  for (const p of SEA_PRESETS) select.append(new Option(presetLabel(p), String(p.state)));
  if (custom) select.append(new Option('custom Hs / T1…', 'custom'));
}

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

// Formatting helpers of web_static/js/format.js and the sea-state labels made from the
// server's presets (GET /api/v1/sea-states).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  fmt, fmtPct, fmtKn, short, presetLabel, presetFor, seaLabel, isCustomSea, modeLabel, wrap180, wrap360,
} from '../../../web_static/js/format.js';

// The shape the server answers; the numbers are made up on purpose, so nothing here depends on
// the real presets.
const presets = [
  { sea_state: 0, hs_m: 0, t1_s: 7.5 },
  { sea_state: 1, hs_m: 0.1, t1_s: 4 },
  { sea_state: 2, hs_m: 2.25, t1_s: 7.125 },
];

test('fmt rounds, adds the unit and never shows -0', () => {
  assert.equal(fmt(1.25, 1, '°'), '1.3°');
  assert.equal(fmt(-0.04, 1), '0.0');
  assert.equal(fmt(-0.0, 0), '0');
  assert.equal(fmt(-0.6, 0), '-1');
  assert.equal(fmt(12.345, 2, ' m'), '12.35 m');
  for (const v of [null, undefined, NaN, Infinity, '3']) assert.equal(fmt(v), '—');
  assert.equal(fmtPct(55.55), '55.5 %');
  assert.equal(fmtKn(123456), '123.5 kN');
  assert.equal(fmtKn(null), '—');
});

test('short drops trailing zeros and float noise', () => {
  assert.equal(short(0.30000000000000004), '0.3');
  assert.equal(short(6), '6');
  assert.equal(short(7.125, 2), '7.13');
  assert.equal(short(-0.0001), '0');
  assert.equal(short(NaN), '—');
});

test('preset labels come from the server\'s numbers', () => {
  assert.equal(presetLabel(presets[0]), 'SS0 calm (no waves)');
  assert.equal(presetLabel(presets[1]), 'SS1 · Hs 0.1 m · T1 4 s');
  assert.equal(presetLabel(presets[2]), 'SS2 · Hs 2.25 m · T1 7.125 s');
  assert.equal(presetFor(presets, 2), presets[2]);
  assert.equal(presetFor(presets, 9), null);
});

test('seaLabel names the preset, or Hs/T1 when the configuration overrides it', () => {
  assert.equal(seaLabel({ sea_state: 2 }, presets), 'SS2');
  assert.equal(seaLabel({ sea_state: 2, hs_m: 2.25, t1_s: 7.125 }, presets), 'SS2');   // the preset's own values
  assert.equal(seaLabel({ sea_state: 2, hs_m: 2.1, t1_s: 7.125 }, presets), 'Hs 2.1/7.1');
  assert.equal(seaLabel({ sea_state: 1, hs_m: 0.1, t1_s: 4.5 }, presets), 'Hs 0.1/4.5');
  assert.equal(seaLabel({ sea_state: 9, hs_m: 1, t1_s: 5 }, presets), 'Hs 1/5');        // no such preset
  assert.equal(seaLabel({ sea_state: 9 }, presets), 'SS9');
  assert.equal(seaLabel(null, presets), '—');
  assert.equal(isCustomSea({ sea_state: 2, hs_m: 3, t1_s: 7 }, presets), true);
  assert.equal(isCustomSea({ sea_state: 2 }, presets), false);
});

test('mode labels, and the raw value for a mode the page does not know', () => {
  assert.equal(modeLabel('vsc'), 'VSC');
  assert.equal(modeLabel('baseline'), 'PD');
  assert.equal(modeLabel('mpc'), 'mpc');
  assert.equal(modeLabel(undefined), '—');
});

test('angles wrap to (-180, 180] and [0, 360)', () => {
  const cases = [[0, 0], [180, 180], [-180, 180], [181, -179], [-181, 179], [540, 180], [359.5, -0.5], [-720.25, -0.25]];
  for (const [x, want] of cases) assert.ok(Math.abs(wrap180(x) - want) < 1e-9, `wrap180(${x}) = ${wrap180(x)}`);
  for (const [x, want] of [[0, 0], [360, 0], [-90, 270], [725, 5], [-0.5, 359.5]]) {
    assert.ok(Math.abs(wrap360(x) - want) < 1e-9, `wrap360(${x}) = ${wrap360(x)}`);
  }
  for (let x = -1000; x <= 1000; x += 7.3) {
    const w = wrap180(x);
    assert.ok(w > -180 && w <= 180, `${x} -> ${w}`);
    assert.ok(Math.abs(((x - w) / 360) - Math.round((x - w) / 360)) < 1e-9, `${x} -> ${w} is not a whole turn away`);
  }
});

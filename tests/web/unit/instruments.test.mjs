// The wave arrow of the top view (web_static/js/instruments.js): drawn from the twin view's
// sea_effective — β (wave_direction_deg) when the waves are fixed in space, else ψ + χ — and
// χ named as the encounter angle, β as the wave direction (docs/api.md "Twin view").
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { waveArrow, waveText } from '../../../web_static/js/instruments.js';

const near = (a, b) => Math.abs(a - b) < 1e-9;

test('follows_heading: the arrow stays on β while the ship turns; χ = β − ψ from the frame', () => {
  const eff = { hs_m: 2.5, encounter_angle_deg: 135, wave_direction_deg: 135 };   // read at ψ = 0
  for (const psi of [0, 10, 45, 90, 180, 270, -30, 400, -725]) {
    const a = waveArrow(psi, eff);
    assert.equal(a.toDeg, 135, `ψ ${psi}`);
    assert.equal(a.betaDeg, 135);
    const chi = ((((135 - psi) % 360) + 540) % 360) - 180;
    assert.ok(near(a.chiDeg, chi === -180 ? 180 : chi), `ψ ${psi}: χ ${a.chiDeg}`);
    assert.ok(a.chiDeg > -180 && a.chiDeg <= 180);
  }
  assert.equal(waveArrow(90, eff).chiDeg, 45);
  assert.equal(waveArrow(-45, eff).chiDeg, 180);
  assert.equal(waveArrow(300, eff).chiDeg, -165);
  assert.equal(waveArrow(0, { ...eff, wave_direction_deg: 370 }).toDeg, 10);
});

test('fixed: the sea turns with the ship, the arrow at ψ + χ', () => {
  const eff = { hs_m: 0.3, encounter_angle_deg: 90, wave_direction_deg: null };
  for (const [psi, to] of [[0, 90], [45, 135], [300, 30], [-100, 350], [720, 90]]) {
    const a = waveArrow(psi, eff);
    assert.ok(near(a.toDeg, to), `ψ ${psi}: ${a.toDeg}`);
    assert.equal(a.chiDeg, 90);
    assert.equal(a.betaDeg, null);
  }
  assert.equal(waveArrow(10, { ...eff, encounter_angle_deg: -45 }).toDeg, 325);
});

test('no arrow in a calm sea, without a heading or without sea_effective', () => {
  assert.equal(waveArrow(10, { hs_m: 0, encounter_angle_deg: 90, wave_direction_deg: 100 }), null);
  assert.equal(waveArrow(NaN, { hs_m: 1, encounter_angle_deg: 90, wave_direction_deg: null }), null);
  assert.equal(waveArrow(10, null), null);
  assert.equal(waveArrow(10, { hs_m: 1, encounter_angle_deg: null, wave_direction_deg: null }), null);
});

test('the read-out names χ the encounter angle and β the wave direction', () => {
  assert.equal(waveText(null), 'calm');
  assert.equal(waveText(waveArrow(90, { hs_m: 2.5, encounter_angle_deg: 135, wave_direction_deg: 135 })),
    'β 135.0° (wave direction) · χ 45.0° (encounter)');
  assert.equal(waveText(waveArrow(90, { hs_m: 2.5, encounter_angle_deg: 135, wave_direction_deg: null })),
    'χ 135.0° (encounter), turning with the ship');
});

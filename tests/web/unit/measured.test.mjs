// A measured twin on the dashboard (web_static/js/measured.js): the ±2 sd band around the
// estimate, the measured heading at the estimate's turn, the tracking badge and the NIS text,
// the body that makes a measured twin follow another, and whether the document allows it.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  BAND_SD, MEASURED, advisedText, alignTurns, bandColumns, canFollow, followRequest, isMeasured,
  nearestTurn, nisText, sourceOf, trackingBadge,
} from '../../../web_static/js/measured.js';
import { FIELDS } from '../../../web_static/js/series.js';

test('the band is the estimate ± 2 sd, and absent where there is no estimate or no positive sd', () => {
  assert.equal(BAND_SD, 2);
  const [up, lo] = bandColumns([1, -2, null, 3, 4, 5, 0], [0.5, 0.25, 0.1, null, 0, -1, Infinity]);
  assert.deepEqual(up, [2, -1.5, null, null, null, null, null]);
  assert.deepEqual(lo, [0, -2.5, null, null, null, null, null]);
  // any k, and many values: symmetric about the center, width 2·k·sd
  for (const k of [1, 2, 3]) {
    const c = [], sd = [];
    for (let i = 0; i < 200; i++) { c.push(Math.sin(i) * 7); sd.push(0.01 + (i % 13) / 50); }
    const [u, l] = bandColumns(c, sd, k);
    for (let i = 0; i < c.length; i++) {
      assert.ok(Math.abs((u[i] + l[i]) / 2 - c[i]) < 1e-12, `center at ${i}`);
      assert.ok(Math.abs(u[i] - l[i] - 2 * k * sd[i]) < 1e-12, `width at ${i}`);
    }
  }
  assert.deepEqual(bandColumns([1, 2], null), [[null, null], [null, null]], 'a buffer without the sd column');
  assert.deepEqual(bandColumns([], []), [[], []]);
});

test('a measured heading is drawn at the turn nearest to the unwrapped estimate', () => {
  assert.equal(nearestTurn(350, -10), -10);
  assert.equal(nearestTurn(10, 370), 370);
  assert.equal(nearestTurn(179, -179), -181);
  assert.equal(nearestTurn(5, null), 5, 'no reference: unchanged');
  assert.equal(nearestTurn(null, 10), null);
  assert.equal(nearestTurn(NaN, 10), null);
  for (let ref = -1000; ref <= 1000; ref += 37.3) {
    for (let v = 0; v < 360; v += 23.9) {
      const w = nearestTurn(v, ref);
      assert.ok(Math.abs(w - ref) <= 180 + 1e-9, `${v} near ${ref} -> ${w}`);
      const turns = (w - v) / 360;
      assert.ok(Math.abs(turns - Math.round(turns)) < 1e-9, `${v} -> ${w} is not whole turns away`);
    }
  }
  assert.deepEqual(alignTurns([359, null, 1, 90], [0, 5, null, 720]), [-1, null, 1, 810]);
});

test('the tracking badge: a class per documented status, words for each, none for a simulated twin', () => {
  for (const s of ['converging', 'tracking', 'degraded', 'stale']) {
    const b = trackingBadge(s);
    assert.equal(b.cls, `tracking-${s}`);
    assert.equal(b.label, s);
    assert.ok(b.hint.length > 20, `${s} has an explanation`);
  }
  assert.match(trackingBadge('stale').hint, /stale_after_s/);
  assert.match(trackingBadge('tracking').hint, /95 %/);
  const other = trackingBadge('diverged');
  assert.deepEqual(other, { cls: 'tracking-other', label: 'diverged', hint: '' }, 'a value the page has no words for is shown as it is');
  assert.equal(trackingBadge('constructor').cls, 'tracking-other', 'not a property of every object');
  for (const none of [null, undefined, '', 'none', 3]) assert.equal(trackingBadge(none), null, String(none));
});

test('the NIS is shown with its degrees of freedom', () => {
  assert.equal(nisText(2.314, 3), '2.31 (3 dof)');
  assert.equal(nisText(0, 1), '0.00 (1 dof)');
  assert.equal(nisText(null, 2), '— (2 dof)');
  assert.equal(nisText(7.5, 0), '7.50');
  assert.equal(nisText(7.5, null), '7.50');
  assert.equal(nisText(7.5, 2.5), '7.50', 'a dof is a whole number');
  assert.equal(nisText(undefined, undefined), '—');
});

test('the source of a twin view; a view without one is a simulated twin', () => {
  assert.equal(sourceOf({ config: { source: 'measured' } }), 'measured');
  assert.equal(sourceOf({ config: { source: 'simulated' } }), 'simulated');
  assert.equal(sourceOf({ config: {} }), 'simulated');
  assert.equal(sourceOf(null), 'simulated');
  assert.equal(isMeasured({ config: { source: 'measured' } }), true);
  assert.equal(isMeasured({ config: { source: 'simulated' } }), false);
  assert.equal(isMeasured({}), false);
});

test('following a twin: source measured, feed_from its id, its sea and speed as the document has them', () => {
  const view = {
    id: 'demo', name: 'Demo SS5 90°',
    config: { speed_mps: 7.5, sea: { sea_state: 5, hs_m: 3.25, t1_s: 9.7, encounter_angle_deg: 90, encounter_mode: 'fixed', derived_x: 1 }, vessel: { scale: { roll_damping: 1.2 } } },
  };
  const body = followRequest(view, { nameMaxLength: 64, seaFields: ['sea_state', 'hs_m', 't1_s', 'encounter_angle_deg', 'encounter_mode'], hasSpeed: true });
  assert.deepEqual(body, {
    name: 'Demo SS5 90° · measured', source: 'measured', feed_from: 'demo',
    sea: { sea_state: 5, hs_m: 3.25, t1_s: 9.7, encounter_angle_deg: 90, encounter_mode: 'fixed' }, speed_mps: 7.5,
  });
  assert.equal(body.vessel, undefined, 'the followed twin\'s model mismatch is the ship\'s, not the estimator\'s');
  // only what the document lists
  assert.deepEqual(followRequest(view, { seaFields: ['hs_m'] }), { name: 'Demo SS5 90° · measured', source: 'measured', feed_from: 'demo', sea: { hs_m: 3.25 } });
  assert.deepEqual(followRequest({ id: 'x', name: 'x', config: {} }), { name: 'x · measured', source: 'measured', feed_from: 'x' });
  assert.deepEqual(followRequest({ id: 'x' }), { name: 'x · measured', source: 'measured', feed_from: 'x' });
  // the name is cut to the document's length in code points
  for (const max of [1, 5, 12, 40]) {
    const b = followRequest({ id: 'long', name: 'Ωmega ship with a long name', config: {} }, { nameMaxLength: max });
    assert.ok([...b.name].length <= max, `${max}: ${b.name}`);
    assert.ok(b.name.length > 0);
  }
  assert.throws(() => followRequest(null), /no twin/);
});

test('the page offers to follow a twin only when the document has source measured and feed_from', () => {
  const src = { options: ['simulated', 'measured'] };
  assert.equal(canFollow(['name', 'source', 'feed_from', 'sea'], src), true);
  assert.equal(canFollow(['name', 'source', 'sea'], src), false);
  assert.equal(canFollow(['name', 'feed_from'], null), false);
  assert.equal(canFollow(['name', 'source', 'feed_from'], { options: ['simulated'] }), false);
  assert.equal(canFollow(['name', 'source', 'feed_from'], { options: null }), false);
});

test('the advice is shown beside the measured value', () => {
  const f = v => (Number.isFinite(v) ? `${v.toFixed(1)}°` : '—');
  assert.equal(advisedText(-2.1, -3.44, f), '-2.1° · advised -3.4°');
  assert.equal(advisedText(null, 1, f), '— · advised 1.0°');
});

test('the telemetry buffer keeps every numeric field the overlay draws', () => {
  for (const k of ['phiMeas', 'psiMeas', 'sdPhi', 'sdPsi', 'advisedDelta', 'advisedFin', 'nis']) {
    assert.ok(FIELDS.includes(MEASURED[k]), `${MEASURED[k]} is a buffer column`);
  }
});

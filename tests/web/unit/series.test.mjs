// The telemetry column store of web_static/js/series.js: ordered by seq, no duplicates, late
// frames merged in order, a reset (t_s going back) starts a fresh record, trimming to a window.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { TelemetryBuffer, FIELDS } from '../../../web_static/js/series.js';

const frame = (seq, t, extra = {}) => ({ seq, t_s: t, phi_deg: seq / 10, psi_deg: -seq, ...extra });

test('push appends in seq order and refuses duplicates and older frames', () => {
  const b = new TelemetryBuffer();
  assert.equal(b.lastSeq, null);
  assert.equal(b.push(frame(1, 0.1)), true);
  assert.equal(b.push(frame(2, 0.2)), true);
  assert.equal(b.push(frame(2, 0.2)), false);
  assert.equal(b.push(frame(1, 0.1)), false);
  assert.equal(b.push({ seq: 3 }), false, 'no t_s');
  assert.equal(b.push(null), false);
  assert.deepEqual(b.seq, [1, 2]);
  assert.deepEqual(b.cols.phi_deg, [0.1, 0.2]);
  assert.equal(b.lastT, 0.2);
  assert.equal(b.firstSeq, 1);
  assert.equal(b.length, 2);
});

test('a missing or non-numeric field is a gap (null), not a number', () => {
  const b = new TelemetryBuffer();
  b.push({ seq: 1, t_s: 0, phi_deg: 'x', psi_deg: null });
  assert.equal(b.cols.phi_deg[0], null);
  assert.equal(b.cols.psi_deg[0], null);
  assert.equal(b.cols.eta[0], null);
  for (const f of FIELDS) assert.equal(b.cols[f].length, 1, f);
});

test('merge puts frames in any order into seq order, once each', () => {
  const b = new TelemetryBuffer();
  for (const s of [10, 11, 12]) b.push(frame(s, s / 10));
  const added = b.merge([frame(5, 0.5), frame(11, 1.1), frame(7, 0.7), frame(13, 1.3), frame(6, 0.6), frame(7, 0.7)]);
  assert.equal(added, 4);
  assert.deepEqual(b.seq, [5, 6, 7, 10, 11, 12, 13]);
  assert.deepEqual(b.cols.t_s, [0.5, 0.6, 0.7, 1.0, 1.1, 1.2, 1.3]);
  assert.deepEqual(b.cols.psi_deg, [-5, -6, -7, -10, -11, -12, -13]);
  assert.equal(b.merge([frame(6, 0.6)]), 0);
  assert.equal(b.merge([]), 0);
});

test('a reset (t_s back while seq goes on) keeps only the new run, pushed or merged', () => {
  const b = new TelemetryBuffer();
  for (let s = 1; s <= 5; s++) b.push(frame(s, s));
  const v = b.version;
  assert.equal(b.push(frame(6, 0.1)), true);
  assert.deepEqual(b.seq, [6]);
  assert.ok(b.version > v);
  const m = new TelemetryBuffer();
  m.merge([frame(1, 1), frame(2, 2), frame(3, 0.1), frame(4, 0.2)]);
  assert.deepEqual(m.seq, [3, 4]);
});

test('trim drops what is older than the window before the newest frame, in chunks', () => {
  const b = new TelemetryBuffer();
  for (let s = 0; s < 1000; s++) b.push(frame(s, s * 0.1));   // 0 .. 99.9 s
  b.trim(60);
  const first = b.cols.t_s[0];
  assert.ok(first >= 99.9 - 60 * 1.02 - 1e-9, `kept from ${first}`);
  assert.ok(first <= 99.9 - 60, `dropped too much: from ${first}`);
  assert.equal(b.lastSeq, 999);
  assert.equal(b.seq.length, b.cols.phi_deg.length);
  const n = b.length;
  b.push(frame(1000, 100));
  b.trim(60);
  assert.equal(b.length, n + 1, 'a few stale frames are kept until a chunk is worth splicing');
});

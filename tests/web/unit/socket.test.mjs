// The reconnect back-off of web_static/js/socket.js (pure functions; the socket itself is
// exercised by the browser test).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { backoffDelay, attemptsAfterClose, BASE_DELAY_MS, MAX_DELAY_MS, STABLE_AFTER_MS } from '../../../web_static/js/socket.js';

test('the delay doubles from the base up to the cap (no jitter at random() = 0.5)', () => {
  const mid = () => 0.5;
  const got = [0, 1, 2, 3, 4, 5, 6, 10, 50, 1e6].map(a => backoffDelay(a, mid));
  assert.deepEqual(got, [500, 1000, 2000, 4000, 8000, 15000, 15000, 15000, 15000, 15000]);
  assert.equal(BASE_DELAY_MS, 500);
  assert.equal(MAX_DELAY_MS, 15000);
});

test('jitter stays within ±25 % of the step and covers it', () => {
  let seed = 12345;
  const lcg = () => { seed = (seed * 1103515245 + 12345) % 2147483648; return seed / 2147483648; };
  for (let attempt = 0; attempt < 12; attempt++) {
    const step = Math.min(MAX_DELAY_MS, BASE_DELAY_MS * 2 ** attempt);
    let lo = Infinity, hi = -Infinity;
    for (let i = 0; i < 400; i++) {
      const d = backoffDelay(attempt, lcg);
      lo = Math.min(lo, d); hi = Math.max(hi, d);
      assert.ok(d >= Math.round(step * 0.75) && d <= Math.round(step * 1.25), `attempt ${attempt}: ${d}`);
      assert.ok(Number.isInteger(d));
    }
    assert.ok(lo < step * 0.8 && hi > step * 1.2, `attempt ${attempt}: jitter only in [${lo}, ${hi}]`);
  }
  assert.equal(backoffDelay(0, () => 0), 375);
  assert.equal(backoffDelay(5, () => 0.999999), 18750);
});

test('odd attempt counts are treated as the nearest sensible step', () => {
  assert.equal(backoffDelay(-3, () => 0.5), 500);
  assert.equal(backoffDelay(1.9, () => 0.5), 1000);
});

test('a connection that stayed up resets the back-off; a short one keeps counting', () => {
  const now = 1_000_000;
  assert.equal(attemptsAfterClose(4, now - STABLE_AFTER_MS - 1, now), 0);
  assert.equal(attemptsAfterClose(4, now - STABLE_AFTER_MS, now), 4);
  assert.equal(attemptsAfterClose(4, now - 10, now), 4);
  assert.equal(attemptsAfterClose(4, 0, now), 4, 'never opened');
});

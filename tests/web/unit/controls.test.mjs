// The heading wrap of web_static/js/controls.js: a value typed outside a field whose range is
// one turn ([-180, 180) in the document) is sent as the same direction inside it.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { wrapTurn } from '../../../web_static/js/controls.js';

test('wrapTurn maps any angle into [min, min + 360)', () => {
  const cases = [[0, 0], [179.5, 179.5], [180, -180], [-180, -180], [190, -170], [-190, 170], [360, 0], [725, 5], [-540, -180]];
  for (const [x, want] of cases) assert.ok(Math.abs(wrapTurn(x, -180) - want) < 1e-9, `${x} -> ${wrapTurn(x, -180)}`);
  for (let x = -2000; x <= 2000; x += 13.7) {
    for (const min of [-180, 0, 90]) {
      const w = wrapTurn(x, min);
      assert.ok(w >= min && w < min + 360, `${x} (min ${min}) -> ${w}`);
      const turns = (x - w) / 360;
      assert.ok(Math.abs(turns - Math.round(turns)) < 1e-9, `${x} -> ${w} is not a whole turn away`);
    }
  }
});

// The roll polar's pure part (web_static/js/polar.js): the course sectors and speed rings, the
// compass orientation (0 at the top, clockwise; the lowest speed inside), the hit test, the
// criteria's boundary, the colour scale, the texts of a cell and the progress, and the drawing
// itself on a recording canvas context, with a result of the shape docs/api.md "Polar" gives.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  courseSectors, speedRings, polarLayout, cellAt, boundaryEdges, niceCeil, scaleRgb, rollScale,
  meanText, cellLines, progressFraction, progressText, drawPolar, angleForField,
} from '../../../web_static/js/polar.js';

const stat = (mean, se = 0.01) => ({ mean, se });
// headings × speeds cells, index = i_heading * len(speeds) + i_speed; roll(h, s) the mean roll
// RMS; a cell is feasible when it is ≤ limit.
function result(headings, speeds, roll, limit = 4) {
  const cells = [];
  for (const h of headings) {
    for (const s of speeds) {
      const r = roll(h, s);
      cells.push({
        course_deg: h, speed_mps: s, encounter_angle_deg: ((135 - h + 540) % 360) - 180, encounter_frequency_rad_s: 0.8,
        settle_s: [100], settled: true, roll_rms_deg: stat(r), roll_max_deg: stat(3 * r), roll_rms_uncontrolled_deg: stat(2 * r),
        rsr_roll_pct: stat(50), rudder_rms_deg: stat(2.5), rudder_max_deg: stat(9), fin_force_rms_n: stat(4e4),
        fin_force_max_n: stat(1.2e5), rudder_rate_limited_pct: stat(0), fin_rate_limited_pct: stat(1), heading_error_rms_deg: stat(0.5),
        feasible: r <= limit, violates: r <= limit ? [] : ['roll_rms_deg'],
      });
    }
  }
  const feasible = cells.map((c, i) => [c, i]).filter(([c]) => c.feasible);
  return {
    wave_direction_deg: 135, current: { course_deg: 0, speed_mps: 7 }, controller: 'vsc', horizon_s: 60, seeds: [11],
    criteria: { roll_rms_deg: limit, roll_max_deg: null, fin_force_max_n: null, rudder_rms_deg: null },
    headings_deg: headings, speeds_mps: speeds, cells,
    recommended: feasible.length ? { course_deg: feasible[0][0].course_deg, speed_mps: feasible[0][0].speed_mps, cell: feasible[0][1] } : null,
  };
}
const box = { cx: 200, cy: 200, rInner: 20, rOuter: 180 };
const near = (a, b, eps = 1e-9) => Math.abs(a - b) < eps;

test('course sectors: the arc nearer each course than its neighbours, across north', () => {
  const s = courseSectors([0, 90, 180, 270]);
  assert.deepEqual(s.map(x => [x.a0, x.a1]), [[-45, 45], [45, 135], [135, 225], [225, 315]]);
  const u = courseSectors([90, 0, 300]);   // any order; uneven gaps
  assert.deepEqual(u.map(x => [x.a0, x.a1]), [[45, 195], [-30, 45], [195, 330]]);
  assert.deepEqual(courseSectors([45]).map(x => [x.a0, x.a1]), [[-135, 225]]);
});

test('speed rings: midpoints between speeds, the outer ones as wide as their gap', () => {
  const { rings, lo, hi } = speedRings([4, 3, 6]);
  assert.deepEqual(rings.map(r => [r.s0, r.s1]), [[3.5, 5], [2.5, 3.5], [5, 7]]);
  assert.equal(lo, 2.5);
  assert.equal(hi, 7);
  assert.deepEqual(speedRings([5]).rings.map(r => [r.s0, r.s1]), [[4.5, 5.5]]);
});

test('layout: compass orientation, lowest speed inside, every probe and centre hits its own cell', () => {
  const r = result([0, 90, 180, 270], [3, 7], () => 2);
  const L = polarLayout(r, box);
  const cell = (h, s) => L.cells[r.cells.findIndex(c => c.course_deg === h && c.speed_mps === s)];
  assert.ok(cell(0, 7).centre.y < box.cy && near(cell(0, 7).centre.x, box.cx));       // north at the top
  assert.ok(cell(90, 7).centre.x > box.cx && near(cell(90, 7).centre.y, box.cy));     // east to the right
  assert.ok(cell(180, 3).centre.y > box.cy);
  assert.ok(cell(270, 3).centre.x < box.cx);
  assert.ok(cell(0, 3).r1 <= cell(0, 7).r0 + 1e-9, 'the lowest speed is inside');
  assert.equal(L.cells[0].r0, box.rInner);
  assert.equal(cell(0, 7).r1, box.rOuter);
  for (const c of L.cells) {
    assert.equal(cellAt(L, c.probe.x, c.probe.y), c.index, `probe of ${c.index}`);
    assert.equal(cellAt(L, c.centre.x, c.centre.y), c.index, `centre of ${c.index}`);
  }
  // 350° is the course-0 sector (it straddles north); outside the rings nothing
  const p = L.point(350, L.radiusOf(7));
  assert.equal(cellAt(L, p.x, p.y), r.cells.findIndex(c => c.course_deg === 0 && c.speed_mps === 7));
  assert.equal(cellAt(L, box.cx, box.cy), -1);
  assert.equal(cellAt(L, box.cx + box.rOuter + 1, box.cy), -1);
});

test('boundary: the edges between cells that meet the criteria and neighbours that do not', () => {
  // beam courses (90, 270) roll too much at 3 m/s only
  const r = result([0, 90, 180, 270], [3, 7], (h, s) => (h % 180 === 90 && s === 3 ? 5 : 2));
  const L = polarLayout(r, box);
  const e = boundaryEdges(r, L);
  const radial = e.filter(x => x.kind === 'radial').map(x => ((x.angle % 360) + 360) % 360).sort((a, b) => a - b);
  assert.deepEqual(radial, [45, 135, 225, 315]);   // both sides of each bad cell, inner ring only
  for (const x of e.filter(y => y.kind === 'radial')) assert.equal(x.r0, box.rInner);
  const arcs = e.filter(x => x.kind === 'arc');
  assert.equal(arcs.length, 2);                     // between 3 and 7 m/s on 90° and 270°
  for (const a of arcs) assert.ok(near(a.r, L.radiusOf(5)));
  assert.deepEqual(boundaryEdges(result([0, 90], [3, 7], () => 1), L), []);
});

test('colour scale: viridis, 0 to a nice value holding every mean and the limit', () => {
  assert.deepEqual(scaleRgb(0), [68, 1, 84]);
  assert.deepEqual(scaleRgb(1), [253, 231, 37]);
  assert.deepEqual(scaleRgb(2), [253, 231, 37]);
  assert.deepEqual([0.3, 1, 1.2, 4, 7, 11].map(niceCeil), [0.5, 1, 2, 5, 10, 20]);
  const s = rollScale(result([0, 90], [3, 7], h => (h ? 6.3 : 1.1)));
  assert.equal(s.max, 10);
  assert.equal(s.limit, 4);
  assert.deepEqual(s.ticks, [0, 2, 4, 6, 8, 10]);
  assert.notEqual(s.colour(1.1), s.colour(6.3));
  assert.equal(rollScale(result([0], [3], () => 0.4)).max, 5);   // the limit 4 is on the scale
});

test('the texts: mean ± se (none with one seed), a cell, the progress', () => {
  assert.equal(meanText({ mean: 2.3149, se: 0.0512 }), '2.31 ± 0.05°');
  assert.equal(meanText({ mean: 2.3149, se: null }), '2.31°');
  const r = result([0, 90], [3], h => (h ? 5 : 2));
  const lines = cellLines(r.cells[1]).join('\n');
  assert.match(lines, /course 90° · 3 m\/s · encounter angle χ 45°/);
  assert.match(lines, /roll RMS 5\.00 ± 0\.01° · max 15\.00° · RSR 50\.0 %/);
  assert.match(lines, /fin force max 120\.0 kN · breaks roll RMS/);
  assert.match(cellLines(r.cells[0]).join('\n'), /meets the criteria/);
  assert.equal(progressFraction({ cells_done: 3, cells_total: 8 }), 0.375);
  assert.equal(progressFraction({ cells_done: 0, cells_total: 0 }), null);
  assert.equal(progressFraction(null), null);
  assert.equal(progressText('running', { cells_done: 3, cells_total: 8, simulated_s: 2400.4, eta_s: 2.2 }), 'running · 3 / 8 cells · 2,400 s simulated · about 3 s left');
  assert.equal(progressText('done', { cells_done: 8, cells_total: 8, simulated_s: 6400, eta_s: 0 }), 'done · 8 / 8 cells · 6,400 s simulated');
});

// A 2D context that records what is filled, with which colour, and the paths' arcs.
function recordingContext() {
  const ops = [];
  let path = [];
  const ctx = {
    fillStyle: '', strokeStyle: '', lineWidth: 1, font: '', textAlign: '', textBaseline: '', lineCap: '',
    clearRect() {}, save() {}, restore() {}, clip() {}, setTransform() {},
    beginPath() { path = []; }, closePath() {}, moveTo(x, y) { path.push(['m', x, y]); }, lineTo(x, y) { path.push(['l', x, y]); },
    arc(x, y, r, a0, a1, ccw) { path.push(['a', x, y, r, a0, a1, !!ccw]); },
    fill() { ops.push({ op: 'fill', style: ctx.fillStyle, path }); },
    stroke() { ops.push({ op: 'stroke', style: ctx.strokeStyle, width: ctx.lineWidth, path }); },
    fillRect() {}, strokeRect() {}, fillText(t) { ops.push({ op: 'text', text: t }); }, measureText(t) { return { width: 6 * t.length }; },
  };
  return { ctx, ops };
}

test('drawing: one wedge per cell in its colour, the bad cells outlined, boundary, markers, legend', () => {
  const r = result([0, 90, 180, 270], [3, 7], (h, s) => (h === 90 && s === 3 ? 5 : 1 + h / 200 + s / 10));
  const { ctx, ops } = recordingContext();
  const d = drawPolar(ctx, 700, 460, r, -1);
  const wedges = ops.filter(o => o.op === 'fill' && o.path.length === 2 && o.path.every(p => p[0] === 'a'));
  assert.equal(wedges.length, r.cells.length);
  wedges.forEach((w, k) => {
    assert.equal(w.style, d.scale.colour(r.cells[k].roll_rms_deg.mean), `cell ${k}`);
    const g = d.layout.cells[k];
    assert.ok(near(w.path[0][3], g.r1) && near(w.path[1][3], g.r0));
    assert.ok(near(w.path[0][4], (g.a0 - 90) * Math.PI / 180) && near(w.path[0][5], (g.a1 - 90) * Math.PI / 180));
  });
  assert.equal(new Set(wedges.map(w => w.style)).size, r.cells.length);
  const red = ops.filter(o => o.op === 'stroke' && o.style === '#ff5d5d' && o.width === 1.5);
  assert.equal(red.length, 1);   // the one bad cell
  const boundary = ops.filter(o => o.op === 'stroke' && o.style === '#ffffff' && o.width === 3);
  assert.equal(boundary.length, boundaryEdges(r, d.layout).length);
  assert.equal(boundary.length, 3);   // its two radial edges and the arc to 7 m/s
  // the current course and speed (0°, 7 m/s) and the recommended cell, at their places
  assert.ok(near(d.curAt.x, d.layout.cx) && near(d.curAt.y, d.layout.cy - d.layout.radiusOf(7)));
  assert.deepEqual(d.recAt, d.layout.cells[r.recommended.cell].centre);
  // the wave arrow crosses the centre towards β = 135° (lower right), inside the hole
  assert.ok(d.waveTip.x > d.layout.cx && d.waveTip.y > d.layout.cy);
  assert.ok(near(Math.atan2(d.waveTip.x - d.layout.cx, d.layout.cy - d.waveTip.y) * 180 / Math.PI, 135));
  assert.ok(Math.hypot(d.waveTip.x - d.layout.cx, d.waveTip.y - d.layout.cy) < d.layout.rInner);
  const texts = ops.filter(o => o.op === 'text').map(o => o.text);
  for (const t of ['N', 'E', 'S', 'W', '3', '7 m/s', 'roll RMS', '0°', '4°', 'waves → 135°']) assert.ok(texts.includes(t), `text ${t}: ${texts}`);
});

test('a course as a heading setpoint: whole turns into the field\'s range', () => {
  const sp = { min: -180, max: 180, minExclusive: false, maxExclusive: true };
  assert.deepEqual([0, 90, 179.5, 180, 270, 359, -30].map(c => angleForField(c, sp)), [0, 90, 179.5, -180, -90, -1, -30]);
  const compass = { min: 0, max: 360, minExclusive: false, maxExclusive: true };
  assert.deepEqual([-90, 360, 45].map(c => angleForField(c, compass)), [270, 0, 45]);
  assert.equal(angleForField(400, { min: null, max: null }), 400);
});

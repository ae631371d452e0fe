// "Roll polar": for the watched twin, POST /twins/{id}/polar runs every course × speed from the
// twin's exact state on the server (a job: 202, Location /api/v1/jobs/{job}); its progress comes
// as `job` messages on the twin's stream (GET polled when none came for a while), and the result
// (GET /jobs/{job}, status done) is drawn as a polar diagram on a canvas: angle = course (compass:
// 0 at the top, clockwise), radius = speed (lowest inside), each cell a wedge coloured by its mean
// roll RMS, cells that break the criteria hatched and outlined, the criteria's boundary, the
// current and the recommended course and speed, and the wave direction β (where the waves travel
// to). Hovering a cell shows its numbers; a click runs the "What if…?" forecast for its course and
// speed (docs/dashboard.md "Roll polar", docs/api.md "Polar").
//
// The pure part (layout, colours, hit test, boundary, texts) has no DOM and is unit-tested
// (tests/web/unit/polar.test.mjs); the Polar class wires it to the page.

import { request } from './api.js';
import { $, fmt, fmtPct, fmtKn, say, setText, short, wrap360, MODE_LABELS } from './format.js';
import { applyNumberField, buildFields, fillEnumSelect, firstInvalid, readFields } from './forms.js';
import { checkNumber, parseInput, parseNumberList, rangeText } from './schema.js';

const DEG = Math.PI / 180;
export const POLAR_PATH = '/api/v1/twins/{id}/polar';
export const JOB_PATH = '/api/v1/jobs/{job}';
const FINAL = new Set(['done', 'failed', 'cancelled']);
// The roll RMS limit the form starts with when the document gives none: the server has no
// default criteria (docs/api.md "Polar jobs": the 4° RMS roll quoted for naval ships, STANAG
// 4154 and NORDFORSK 1987, could not be checked there), so this is the user's starting choice,
// shown as a value they can change, not a default of the server.
const ROLL_RMS_START_DEG = 4;
// A GET of the job when the stream said nothing of it for this long (the stream sends at least
// two messages a second while a job runs).
const POLL_AFTER_MS = 2000;
// The criteria's names in the result (`violates`) as the plot says them.
const CRITERION_TEXT = {
  roll_rms_deg: 'roll RMS', roll_max_deg: 'roll max', fin_force_max_n: 'fin force max', rudder_rms_deg: 'rudder RMS',
};

// ---------------------------------------------------------------------------------------------
// Pure functions

// Sectors of a circular list of courses (degrees, any order): for each course the arc of
// compass directions nearer to it than to its neighbours, {a0, a1} with a0 < course < a1
// (degrees, a1 − a0 ≤ 360). A single course has the whole circle.
export function courseSectors(headings) {
  const n = headings.length;
  const order = headings.map((h, i) => [wrap360(h), i]).sort((a, b) => a[0] - b[0]);
  const out = new Array(n);
  for (let k = 0; k < n; k++) {
    const [h, i] = order[k];
    if (n === 1) { out[i] = { course: h, a0: h - 180, a1: h + 180 }; continue; }
    const prev = order[(k + n - 1) % n][0], next = order[(k + 1) % n][0];
    const gp = wrap360(h - prev) || 360, gn = wrap360(next - h) || 360;
    out[i] = { course: h, a0: h - gp / 2, a1: h + gn / 2 };
  }
  return out;
}

// Rings of a list of speeds (any order): the inner and outer speed of each, at the midpoints to
// its neighbours (the lowest reaches as far below as its gap to the next, the highest as far
// above); one speed spans ±0.5 m/s. Also the speed range drawn, [lo, hi].
export function speedRings(speeds) {
  const order = speeds.map((s, i) => [s, i]).sort((a, b) => a[0] - b[0]);
  const n = order.length;
  const rings = new Array(n);
  for (let k = 0; k < n; k++) {
    const [s, i] = order[k];
    const below = k > 0 ? (s - order[k - 1][0]) / 2 : n > 1 ? (order[1][0] - s) / 2 : 0.5;
    const above = k < n - 1 ? (order[k + 1][0] - s) / 2 : n > 1 ? (s - order[k - 1][0]) / 2 : 0.5;
    rings[i] = { speed: s, s0: s - below, s1: s + above };
  }
  const lo = Math.min(...rings.map(r => r.s0)), hi = Math.max(...rings.map(r => r.s1));
  return { rings, lo, hi };
}

// The geometry of a result drawn in a circle of centre (cx, cy) between radii rInner (the
// lowest speed's inner edge) and rOuter (the highest's outer edge). Canvas coordinates: x to the
// right, y down; a compass course a is the direction (sin a, −cos a).
export function polarLayout(result, { cx, cy, rInner, rOuter }) {
  const sectors = courseSectors(result.headings_deg);
  const { rings, lo, hi } = speedRings(result.speeds_mps);
  const radiusOf = s => rInner + (Math.min(Math.max(s, lo), hi) - lo) / (hi - lo) * (rOuter - rInner);
  const point = (courseDeg, r) => ({ x: cx + r * Math.sin(courseDeg * DEG), y: cy - r * Math.cos(courseDeg * DEG) });
  const ns = result.speeds_mps.length;
  const cells = result.cells.map((c, index) => {
    const ih = Math.floor(index / ns), is = index % ns;
    const sec = sectors[ih], ring = rings[is];
    const r0 = radiusOf(ring.s0), r1 = radiusOf(ring.s1);
    // a point well inside the wedge, away from its edges and from the markers at its centre
    const probe = point(sec.a0 + 0.3 * (sec.a1 - sec.a0), r0 + 0.3 * (r1 - r0));
    return { index, ih, is, a0: sec.a0, a1: sec.a1, r0, r1, centre: point(sec.course, radiusOf(ring.speed)), probe };
  });
  return { cx, cy, rInner, rOuter, lo, hi, sectors, rings, cells, radiusOf, point };
}

// The cell under canvas point (x, y), or −1.
export function cellAt(layout, x, y) {
  const dx = x - layout.cx, dy = y - layout.cy;
  const r = Math.hypot(dx, dy);
  if (r < layout.rInner || r > layout.rOuter) return -1;
  const a = wrap360(Math.atan2(dx, -dy) / DEG);
  for (const c of layout.cells) {
    if (r < c.r0 || r > c.r1) continue;
    // the course sector may straddle north: test a, a − 360 and a + 360
    if ([a, a - 360, a + 360].some(v => v >= c.a0 && v < c.a1)) return c.index;
  }
  return -1;
}

// The edges between a cell that meets the criteria and a neighbour that does not: radial edges
// between neighbouring courses at one speed ({kind: 'radial', angle, r0, r1}) and arcs between
// neighbouring speeds on one course ({kind: 'arc', r, a0, a1}), in the layout's coordinates.
export function boundaryEdges(result, layout) {
  const nh = result.headings_deg.length, ns = result.speeds_mps.length;
  const ok = (ih, is) => result.cells[ih * ns + is].feasible === true;
  const edges = [];
  // neighbouring courses: each sector's clockwise edge a1 is the next sector's a0
  if (nh > 1) {
    const byAngle = layout.sectors.map((s, i) => [s.course, i]).sort((a, b) => a[0] - b[0]).map(x => x[1]);
    for (let k = 0; k < nh; k++) {
      const ih = byAngle[k], jh = byAngle[(k + 1) % nh];
      for (let is = 0; is < ns; is++) {
        if (ok(ih, is) === ok(jh, is)) continue;
        const c = layout.cells[ih * ns + is];
        edges.push({ kind: 'radial', angle: layout.sectors[ih].a1, r0: c.r0, r1: c.r1 });
      }
    }
  }
  // neighbouring speeds: the ring edge between them
  const bySpeed = layout.rings.map((r, i) => [r.speed, i]).sort((a, b) => a[0] - b[0]).map(x => x[1]);
  for (let ih = 0; ih < nh; ih++) {
    for (let k = 0; k + 1 < ns; k++) {
      const is = bySpeed[k], js = bySpeed[k + 1];
      if (ok(ih, is) === ok(ih, js)) continue;
      const c = layout.cells[ih * ns + is];
      edges.push({ kind: 'arc', r: c.r1, a0: layout.sectors[ih].a0, a1: layout.sectors[ih].a1 });
    }
  }
  return edges;
}

// A "nice" upper end for a colour scale holding `v`: 1, 2, 2.5, 5 × 10^k.
export function niceCeil(v) {
  if (!(v > 0)) return 1;
  const p = 10 ** Math.floor(Math.log10(v));
  for (const m of [1, 2, 2.5, 5, 10]) if (m * p >= v - 1e-12) return m * p;
  return 10 * p;
}

// Colour stops of the scale (viridis, matplotlib's perceptually uniform map: dark blue low,
// yellow high), sampled at 0, 1/8, …, 1.
const STOPS = [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
  [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]];

// [r, g, b] (0..255 integers) of a fraction t of the scale (clamped to [0, 1]).
export function scaleRgb(t) {
  const x = Math.min(Math.max(Number.isFinite(t) ? t : 0, 0), 1) * (STOPS.length - 1);
  const k = Math.min(Math.floor(x), STOPS.length - 2), f = x - k;
  return STOPS[k].map((v, j) => Math.round(v + f * (STOPS[k + 1][j] - v)));
}

// The colour scale of a result: 0 to a nice value holding every cell's mean roll RMS and the
// roll RMS limit (so the limit is on the legend); {max, ticks, limit, colour(v) -> "rgb(…)"}.
export function rollScale(result) {
  const means = result.cells.map(c => c.roll_rms_deg && c.roll_rms_deg.mean).filter(Number.isFinite);
  const limit = result.criteria && Number.isFinite(result.criteria.roll_rms_deg) ? result.criteria.roll_rms_deg : null;
  const max = niceCeil(Math.max(0, ...means, limit ?? 0));
  const step = niceCeil(max / 5);
  const ticks = [];
  for (let v = 0; v <= max + 1e-9; v += step) ticks.push(+v.toFixed(6));
  return { max, ticks, limit, rgb: v => scaleRgb(v / max), colour: v => `rgb(${scaleRgb(v / max).join(',')})` };
}

// "2.31 ± 0.05°" (se null with one seed: "2.31°").
export function meanText(stat, digits = 2, unit = '°') {
  if (!stat || !Number.isFinite(stat.mean)) return '—';
  return Number.isFinite(stat.se) ? `${fmt(stat.mean, digits)} ± ${fmt(stat.se, digits)}${unit}` : fmt(stat.mean, digits, unit);
}

// The lines the plot shows for a cell (hover, or the recommended one).
export function cellLines(cell) {
  const m = s => (s ? s.mean : null);
  const verdict = cell.feasible ? 'meets the criteria' : `breaks ${(cell.violates || []).map(v => CRITERION_TEXT[v] || v).join(', ') || 'the criteria'}`;
  return [
    `course ${fmt(cell.course_deg, 0)}° · ${short(cell.speed_mps, 2)} m/s · encounter angle χ ${fmt(cell.encounter_angle_deg, 0)}°${cell.settled === false ? ' · not settled' : ''}${cell.faulted ? ' · faulted' : ''}`,
    `roll RMS ${meanText(cell.roll_rms_deg)} · max ${fmt(m(cell.roll_max_deg), 2, '°')} · RSR ${fmtPct(m(cell.rsr_roll_pct))}`,
    `rudder RMS ${meanText(cell.rudder_rms_deg)} · fin force max ${fmtKn(m(cell.fin_force_max_n))} · ${verdict}`,
  ];
}

// A compass course as the value a field of angles takes (the heading setpoint's range is
// [−180, 180): 270° is sent as −90°): shifted by whole turns into the field's range.
export function angleForField(deg, field) {
  let v = deg;
  const below = x => field.min !== null && (field.minExclusive ? x <= field.min : x < field.min);
  const above = x => field.max !== null && (field.maxExclusive ? x >= field.max : x > field.max);
  for (let k = 0; k < 4 && below(v); k++) v += 360;
  for (let k = 0; k < 4 && above(v); k++) v -= 360;
  return v;
}

// The fraction of a job done (0..1) from its progress, or null.
export function progressFraction(p) {
  if (!p || !Number.isFinite(p.cells_total) || p.cells_total <= 0 || !Number.isFinite(p.cells_done)) return null;
  return Math.min(1, Math.max(0, p.cells_done / p.cells_total));
}

// "5 / 8 cells · 2,400 s simulated · about 3 s left"
export function progressText(status, p) {
  if (!p) return status || '';
  const parts = [`${p.cells_done} / ${p.cells_total} cells`];
  if (Number.isFinite(p.simulated_s)) parts.push(`${Math.round(p.simulated_s).toLocaleString('en')} s simulated`);
  if (!FINAL.has(status) && Number.isFinite(p.eta_s)) parts.push(`about ${Math.ceil(p.eta_s)} s left`);
  return `${status} · ${parts.join(' · ')}`;
}

// ---------------------------------------------------------------------------------------------
// Drawing (a 2D canvas context; sizes in CSS pixels)

function wedgePath(ctx, L, c) {
  const a0 = (c.a0 - 90) * DEG, a1 = (c.a1 - 90) * DEG;
  ctx.beginPath();
  ctx.arc(L.cx, L.cy, c.r1, a0, a1, false);
  ctx.arc(L.cx, L.cy, c.r0, a1, a0, true);
  ctx.closePath();
}

function css(name, fallback) {
  if (typeof document === 'undefined') return fallback;   // under node --test
  const v = getComputedStyle(document.documentElement).getPropertyValue(name).trim();
  return v || fallback;
}

// Draws `result` on ctx (w × h CSS pixels); `hover` is the index of the cell under the mouse.
// Returns what was drawn (layout, scale) for the hit test and the test hook.
export function drawPolar(ctx, w, h, result, hover = -1) {
  const colours = {
    text: css('--text', '#d8e6f3'), muted: css('--muted', '#7f98b2'), line: css('--line', '#1f3a57'),
    bad: css('--bad', '#ff5d5d'), ok: css('--ok', '#3ddc97'), accent: css('--accent', '#4fd1ff'),
    wave: css('--shadow', '#ffb347'), bg: css('--panel', '#0d1b2a'),
  };
  ctx.clearRect(0, 0, w, h);
  const legendW = 112;
  const rOuter = Math.max(40, Math.min(h / 2 - 34, (w - legendW) / 2 - 34));
  const cx = Math.min((w - legendW) / 2, rOuter + 40), cy = h / 2;
  const L = polarLayout(result, { cx, cy, rInner: rOuter * 0.16, rOuter });
  const scale = rollScale(result);
  ctx.font = '11px system-ui, sans-serif';
  ctx.textAlign = 'center';
  ctx.textBaseline = 'middle';

  // the cells
  for (const c of L.cells) {
    const cell = result.cells[c.index];
    wedgePath(ctx, L, c);
    ctx.fillStyle = Number.isFinite(cell.roll_rms_deg && cell.roll_rms_deg.mean) ? scale.colour(cell.roll_rms_deg.mean) : colours.line;
    ctx.fill();
    ctx.strokeStyle = colours.bg;
    ctx.lineWidth = 1;
    ctx.stroke();
  }
  // cells that break the criteria: hatched and outlined
  for (const c of L.cells) {
    const cell = result.cells[c.index];
    if (cell.feasible) continue;
    // light hatching on dark colours, dark on light ones (the top of the scale is yellow)
    const m = cell.roll_rms_deg && Number.isFinite(cell.roll_rms_deg.mean) ? scale.rgb(cell.roll_rms_deg.mean) : [0, 0, 0];
    const light = 0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2] > 140;
    ctx.save();
    wedgePath(ctx, L, c);
    ctx.clip();
    ctx.strokeStyle = light ? 'rgba(0,0,0,0.5)' : 'rgba(255,255,255,0.45)';
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (let d = -2 * rOuter; d < 2 * rOuter; d += 7) {
      ctx.moveTo(cx + d - rOuter, cy - rOuter);
      ctx.lineTo(cx + d + rOuter, cy + rOuter);
    }
    ctx.stroke();
    ctx.restore();
    wedgePath(ctx, L, c);
    ctx.strokeStyle = colours.bad;
    ctx.lineWidth = 1.5;
    ctx.stroke();
  }
  // the criteria's boundary
  ctx.strokeStyle = '#ffffff';
  ctx.lineWidth = 3;
  ctx.lineCap = 'round';
  for (const e of boundaryEdges(result, L)) {
    ctx.beginPath();
    if (e.kind === 'radial') {
      const p0 = L.point(e.angle, e.r0), p1 = L.point(e.angle, e.r1);
      ctx.moveTo(p0.x, p0.y);
      ctx.lineTo(p1.x, p1.y);
    } else {
      ctx.arc(cx, cy, e.r, (e.a0 - 90) * DEG, (e.a1 - 90) * DEG, false);
    }
    ctx.stroke();
  }
  ctx.lineCap = 'butt';
  // the hovered cell
  if (hover >= 0 && L.cells[hover]) {
    wedgePath(ctx, L, L.cells[hover]);
    ctx.strokeStyle = colours.accent;
    ctx.lineWidth = 2.5;
    ctx.stroke();
  }

  // compass: ticks every 30°, N E S W, the speeds on the rings
  ctx.strokeStyle = colours.muted;
  ctx.fillStyle = colours.muted;
  ctx.lineWidth = 1;
  for (let a = 0; a < 360; a += 30) {
    const p0 = L.point(a, rOuter + 2), p1 = L.point(a, rOuter + (a % 90 ? 6 : 10));
    ctx.beginPath(); ctx.moveTo(p0.x, p0.y); ctx.lineTo(p1.x, p1.y); ctx.stroke();
    const t = L.point(a, rOuter + 20);
    ctx.fillText(a % 90 ? `${a}°` : ['N', 'E', 'S', 'W'][a / 90], t.x, t.y);
  }
  // the speeds, on a dark label each, along the clockwise edge of the sector holding north (a
  // marker sits at a course, not between two)
  ctx.textAlign = 'center';
  const top = Math.max(...L.rings.map(x => x.speed));
  const north = L.sectors.find(x => [0, 360, -360].some(v => v >= x.a0 && v < x.a1)) || L.sectors[0];
  const labelAt = L.sectors.length > 1 ? north.a1 : 0;
  for (const ring of L.rings) {
    const p = L.point(labelAt, L.radiusOf(ring.speed));
    const text = `${short(ring.speed, 2)}${ring.speed === top ? ' m/s' : ''}`;
    const tw = ctx.measureText(text).width + 6;
    ctx.fillStyle = 'rgba(7,17,28,0.75)';
    ctx.fillRect(p.x - tw / 2, p.y - 7, tw, 14);
    ctx.fillStyle = colours.text;
    ctx.fillText(text, p.x, p.y);
  }

  // the wave direction β: an arrow across the centre, pointing where the waves travel to
  const beta = result.wave_direction_deg;
  let waveTip = null;
  if (Number.isFinite(beta)) {
    const half = Math.max(8, L.rInner - 5);
    const tail = L.point(beta + 180, half), tip = L.point(beta, half);
    const ux = Math.sin(beta * DEG), uy = -Math.cos(beta * DEG);
    ctx.strokeStyle = colours.wave;
    ctx.fillStyle = colours.wave;
    ctx.lineWidth = 3;
    ctx.beginPath(); ctx.moveTo(tail.x, tail.y); ctx.lineTo(tip.x - ux * 6, tip.y - uy * 6); ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(tip.x, tip.y);
    ctx.lineTo(tip.x - ux * 10 - uy * 6, tip.y - uy * 10 + ux * 6);
    ctx.lineTo(tip.x - ux * 10 + uy * 6, tip.y - uy * 10 - ux * 6);
    ctx.closePath();
    ctx.fill();
    waveTip = tip;
  }

  // markers: the recommended cell (green diamond) and the current course and speed (ring)
  const rec = result.recommended;
  let recAt = null, curAt = null;
  if (rec && Number.isFinite(rec.course_deg) && Number.isFinite(rec.speed_mps)) {
    recAt = L.point(rec.course_deg, L.radiusOf(rec.speed_mps));
    ctx.beginPath();
    ctx.moveTo(recAt.x, recAt.y - 8); ctx.lineTo(recAt.x + 8, recAt.y); ctx.lineTo(recAt.x, recAt.y + 8); ctx.lineTo(recAt.x - 8, recAt.y);
    ctx.closePath();
    ctx.fillStyle = colours.ok;
    ctx.fill();
    ctx.strokeStyle = '#000';
    ctx.lineWidth = 1.5;
    ctx.stroke();
  }
  const cur = result.current;
  if (cur && Number.isFinite(cur.course_deg) && Number.isFinite(cur.speed_mps)) {
    curAt = L.point(wrap360(cur.course_deg), L.radiusOf(cur.speed_mps));
    ctx.beginPath();
    ctx.arc(curAt.x, curAt.y, 7, 0, 2 * Math.PI);
    ctx.strokeStyle = '#000';
    ctx.lineWidth = 4;
    ctx.stroke();
    ctx.strokeStyle = colours.accent;
    ctx.lineWidth = 2.5;
    ctx.stroke();
  }

  // the legend: the colour bar in degrees with the roll RMS limit
  const lx = w - legendW + 16, barTop = cy - rOuter, bottom = cy + rOuter * 0.55, barW = 14;
  for (let y = barTop; y < bottom; y++) {
    ctx.fillStyle = `rgb(${scaleRgb(1 - (y - barTop) / (bottom - barTop)).join(',')})`;
    ctx.fillRect(lx, y, barW, 1.5);
  }
  ctx.strokeStyle = colours.muted;
  ctx.lineWidth = 1;
  ctx.strokeRect(lx, barTop, barW, bottom - barTop);
  ctx.fillStyle = colours.text;
  ctx.textAlign = 'left';
  const yOf = v => bottom - (v / scale.max) * (bottom - barTop);
  for (const v of scale.ticks) {
    ctx.fillRect(lx + barW, yOf(v), 4, 1);
    ctx.fillText(`${short(v, 2)}°`, lx + barW + 7, yOf(v));
  }
  if (scale.limit !== null) {
    ctx.strokeStyle = '#ffffff';
    ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(lx - 4, yOf(scale.limit)); ctx.lineTo(lx + barW + 4, yOf(scale.limit)); ctx.stroke();
  }
  ctx.fillStyle = colours.muted;
  ctx.fillText('roll RMS', lx - 4, barTop - 14);
  let ly = bottom + 18;
  const key = (draw, text) => { draw(lx + 6, ly); ctx.fillStyle = colours.text; ctx.fillText(text, lx + 18, ly); ly += 18; };
  key((x, y) => { ctx.strokeStyle = colours.accent; ctx.lineWidth = 2.5; ctx.beginPath(); ctx.arc(x, y, 5, 0, 2 * Math.PI); ctx.stroke(); }, 'now');
  key((x, y) => { ctx.fillStyle = colours.ok; ctx.beginPath(); ctx.moveTo(x, y - 6); ctx.lineTo(x + 6, y); ctx.lineTo(x, y + 6); ctx.lineTo(x - 6, y); ctx.closePath(); ctx.fill(); }, 'advised');
  key((x, y) => { ctx.strokeStyle = colours.bad; ctx.lineWidth = 1.5; ctx.strokeRect(x - 5, y - 5, 10, 10); }, 'breaks');
  key((x, y) => { ctx.strokeStyle = colours.wave; ctx.lineWidth = 3; ctx.beginPath(); ctx.moveTo(x - 6, y); ctx.lineTo(x + 5, y); ctx.stroke(); }, `waves ${Number.isFinite(beta) ? `→ ${fmt(wrap360(beta), 0)}°` : ''}`);

  return { layout: L, scale, recAt, curAt, waveTip };
}

// ---------------------------------------------------------------------------------------------
// The panel

export class Polar {
  constructor(app) {
    this.app = app;
    this.contract = app.contract;
    this.doc = app.contract.doc;
    this.panel = $('polar');
    this.msg = $('polar-msg');
    this.canvas = $('polar-canvas');
    this.available = !!(this.doc.paths && this.doc.paths[POLAR_PATH] && this.doc.paths[POLAR_PATH].post &&
      this.doc.components.schemas.PolarRequest);
    this.panel.classList.toggle('hidden', !this.available);
    this.twin = null;
    this.job = null;        // {id, location, twin, status, progress}
    this.result = null;     // the result drawn, with its job id
    this.drawn = null;
    this.hover = -1;
    this.lastJobMessageAt = 0;
    this.early = new Map(); // job messages that came before the POST answered
    if (!this.available) return;
    try {
      this.buildForm();
    } catch (e) {
      // a document whose PolarRequest lacks a field the form needs: no panel rather than no page
      this.available = false;
      this.panel.classList.add('hidden');
      console.warn(`roll polar: ${e.message}`);
      return;
    }
    $('polar-start').addEventListener('click', () => this.start());
    $('polar-cancel').addEventListener('click', () => this.cancel());
    this.canvas.addEventListener('mousemove', ev => this.onHover(ev));
    this.canvas.addEventListener('mouseleave', () => { this.hover = -1; this.redraw(); this.showCell(-1); });
    this.canvas.addEventListener('click', ev => this.onClick(ev));
    new ResizeObserver(() => this.redraw()).observe(this.canvas);
    this.pollTimer = setInterval(() => this.pollIfQuiet(), 1000);
    this.setBusy(false);
  }

  // The form from the document's PolarRequest: ranges, defaults, the controller enum.
  buildForm() {
    const f = p => this.contract.field('PolarRequest', p);
    this.fields = {
      step: f('/heading_step_deg'), headings: f('/headings_deg'), speeds: f('/speeds_mps'),
      horizon: f('/horizon_s'), seeds: f('/seeds'), controller: f('/controller'), rollRms: f('/criteria/roll_rms_deg'),
    };
    const F = this.fields;
    applyNumberField($('polar-step'), F.step).placeholder = F.step.default ?? '';
    applyNumberField($('polar-horizon'), F.horizon).placeholder = F.horizon.default ?? '';
    applyNumberField($('polar-seeds'), F.seeds).placeholder = F.seeds.default ?? '';
    applyNumberField($('polar-roll-rms'), F.rollRms).placeholder = F.rollRms.default ?? '';
    if (F.rollRms.default === undefined || F.rollRms.default === null) $('polar-roll-rms').value = String(ROLL_RMS_START_DEG);
    // the other limits of the document's criteria, empty (not applied) unless filled in
    this.moreCriteria = buildFields($('polar-criteria'),
      this.contract.fields('PolarRequest', '/criteria').filter(x => x.pointer !== F.rollRms.pointer), { idPrefix: 'polar' });
    fillEnumSelect($('polar-controller'), F.controller, { labels: { ...MODE_LABELS, rudder_only: 'rudder only (fins off)' } });
    if (F.controller.default) $('polar-controller').value = F.controller.default;
    for (const [id, field] of [['polar-headings', F.headings], ['polar-speeds', F.speeds]]) {
      const el = $(id);
      el.dataset.pointer = field.pointer;
      el.title = `${field.description}${field.items ? ` Each ${rangeText(field.items)}.` : ''}`;
      if (Array.isArray(field.default)) el.placeholder = field.default.join(', ');
      el.addEventListener('input', () => el.setCustomValidity(parseNumberList(field, el.value).error || ''));
    }
    // a list of courses replaces the step (the server refuses both)
    $('polar-headings').addEventListener('input', () => { $('polar-step').disabled = $('polar-headings').value.trim() !== ''; });
    setText($('polar-roll-rms-label'), `Roll RMS ≤${F.rollRms.unit ? ` [${F.rollRms.unit}]` : ''}`);
  }

  // The request body from the form: only what was filled in (the rest: the server's defaults),
  // or {error} naming the first bad input.
  readForm() {
    const F = this.fields, body = {};
    const list = (id, field, key) => {
      const r = parseNumberList(field, $(id).value);
      if (r.error) return `${key}: ${r.error}`;
      if (r.values !== undefined) body[key] = r.values;
      return null;
    };
    const num = (id, field, set) => {
      const el = $(id);
      if (el.disabled) return null;
      const v = parseInput(field, el.value);
      if (v === undefined) return null;
      const why = checkNumber(field, v);
      if (why) return `${field.pointer.slice(1)}: ${why}`;
      set(v);
      return null;
    };
    const problems = [
      list('polar-headings', F.headings, 'headings_deg'),
      num('polar-step', F.step, v => { body.heading_step_deg = v; }),
      list('polar-speeds', F.speeds, 'speeds_mps'),
      num('polar-horizon', F.horizon, v => { body.horizon_s = v; }),
      num('polar-seeds', F.seeds, v => { body.seeds = v; }),
      num('polar-roll-rms', F.rollRms, v => { body.criteria = { roll_rms_deg: v }; }),
    ].filter(Boolean);
    const bad = firstInvalid(this.moreCriteria);
    if (bad) problems.push(`${bad.el.dataset.pointer.slice(1)}: ${bad.message}`);
    if (problems.length) return { error: problems.join('\n') };
    const more = readFields(this.moreCriteria).criteria;
    if (more) body.criteria = { ...(body.criteria || {}), ...more };
    const ctl = $('polar-controller').value;
    if (ctl) body.controller = ctl;
    return { body };
  }

  // The watched twin changed (or its view was read again).
  sync(view) {
    if (!this.available) return;
    const id = view ? view.id : null;
    if (id === this.twin) { this.setBusy(this.busy); return; }
    this.twin = id;
    this.job = null;
    this.result = null;
    this.drawn = null;
    this.canvas.dataset.job = '';
    this.renderJob();
    this.redraw();
    this.showCell(-1);
    this.setBusy(false);
    if (id) this.findJob(id);
  }

  // A job of this twin the server still holds (the newest running one, else the last done one),
  // so a twin watched again shows its polar.
  async findJob(id) {
    if (!(this.doc.paths['/api/v1/jobs'] && this.doc.paths['/api/v1/jobs'].get)) return;
    try {
      const { data } = await request('GET', '/api/v1/jobs');
      if (this.twin !== id || this.job) return;
      const mine = (data.items || []).filter(j => j.twin === id && j.kind === 'polar');
      const pick = mine.filter(j => !FINAL.has(j.status)).pop() || mine.filter(j => j.status === 'done').pop();
      if (!pick) return;
      this.job = { id: pick.id, location: JOB_PATH.replace('{job}', encodeURIComponent(pick.id)), twin: id, status: pick.status, progress: pick.progress };
      this.renderJob();
      this.setBusy(!FINAL.has(pick.status));
      if (pick.status === 'done') this.fetchJob();
    } catch { /* the list is a convenience */ }
  }

  setBusy(busy) {
    this.busy = busy;
    const on = !!this.twin;
    $('polar-start').disabled = !on || busy;
    $('polar-cancel').disabled = !on || !busy;
  }

  async start() {
    const id = this.twin;
    if (!id || this.busy) return;
    const form = this.readForm();
    if (form.error) { say(this.msg, form.error); return; }
    this.setBusy(true);
    this.job = null;
    this.early.clear();
    this.result = null;
    this.drawn = null;
    this.renderJob();
    this.redraw();
    say(this.msg, 'Starting the polar on the server…', true);
    try {
      const res = await request('POST', POLAR_PATH.replace('{id}', encodeURIComponent(id)), form.body);
      if (this.twin !== id) return;
      const view = res.data;
      const location = res.headers.get('Location') || JOB_PATH.replace('{job}', encodeURIComponent(view.id));
      this.job = { id: view.id, location, twin: id, status: view.status, progress: view.progress };
      this.canvas.dataset.job = view.id;
      this.lastJobMessageAt = Date.now();
      this.renderJob();
      say(this.msg, `Job ${view.id} ${view.status}: ${view.request ? `${view.request.headings_deg.length} courses × ${view.request.speeds_mps.length} speeds × ${view.request.seeds} seeds` : ''}`, true);
      const early = this.early.get(view.id);
      this.early.clear();
      if (early) this.onJobMessage(early);
      else if (FINAL.has(view.status)) this.fetchJob();
    } catch (e) {
      this.setBusy(false);
      const retry = e.status === 429 ? ' (too many jobs: try again shortly)' : '';
      say(this.msg, `Polar refused${retry}: ${e.describe ? e.describe() : e}`);
    }
  }

  async cancel() {
    if (!this.job || FINAL.has(this.job.status)) return;
    try {
      const res = await request('DELETE', this.job.location);
      if (res.status === 200 && res.data) this.applyJobView(res.data);
      say(this.msg, `Job ${this.job.id} cancelled.`, true);
    } catch (e) {
      say(this.msg, `Cancel failed: ${e.describe ? e.describe() : e}`);
    }
  }

  // A `job` message of the watched twin's stream (docs/api.md "Stream").
  onJobMessage(m) {
    if (!this.available || !m || m.twin !== this.twin) return;
    if (!this.job) { if (m.kind === 'polar') this.early.set(m.job, m); return; }
    if (m.job !== this.job.id) return;
    this.lastJobMessageAt = Date.now();
    this.applyJobView({ id: m.job, status: m.status, progress: m.progress });
  }

  // While a job runs and the stream has been quiet, GET it.
  pollIfQuiet() {
    if (!this.job || FINAL.has(this.job.status) || this.fetching) return;
    if (Date.now() - this.lastJobMessageAt < POLL_AFTER_MS) return;
    this.fetchJob();
  }

  async fetchJob() {
    const job = this.job;
    if (!job) return;
    this.fetching = true;
    try {
      const { data } = await request('GET', job.location);
      if (this.job !== job) return;
      this.lastJobMessageAt = Date.now();
      this.applyJobView(data);
    } catch (e) {
      if (this.job === job && e.status === 404) {
        say(this.msg, `Job ${job.id} is no longer known to the server (jobs are not kept across a restart).`);
        this.job = null;
        this.setBusy(false);
        this.renderJob();
      }
    } finally {
      this.fetching = false;
    }
  }

  // A job view or message: progress, status; the result once done.
  applyJobView(v) {
    const job = this.job;
    if (!job || v.id !== job.id) return;
    const was = job.status;
    if (v.progress) job.progress = v.progress;
    if (v.status) job.status = v.status;
    this.renderJob();
    this.setBusy(!FINAL.has(job.status));
    if (job.status === 'done') {
      if (v.result) this.showResult(job.id, v.result);
      else if (was !== 'done' || !this.result) this.fetchJob();
    } else if (job.status === 'failed') {
      // the stream's message has no error text: the job view has
      if (v.error) say(this.msg, `Job ${job.id} failed: ${v.error}`);
      else if (was !== 'failed') this.fetchJob();
    }
    if (!this.result && was !== job.status) this.redraw();
  }

  renderJob() {
    const bar = $('polar-progress');
    const job = this.job;
    const f = job ? progressFraction(job.progress) : null;
    if (f === null) bar.removeAttribute('value');
    else bar.value = f;
    if (!job) bar.value = 0;
    bar.classList.toggle('done', !!job && job.status === 'done');
    setText($('polar-progress-text'), job ? `${job.id} · ${progressText(job.status, job.progress)}` : 'no job');
  }

  showResult(jobId, result) {
    if (this.result && this.result.job === jobId) return;
    this.result = { job: jobId, data: result };
    this.canvas.dataset.job = jobId;
    say(this.msg, `Job ${jobId} done: ${result.cells.length} cells.`, true);
    this.redraw();
    this.showCell(-1);
  }

  redraw() {
    const c = this.canvas;
    const w = c.clientWidth, h = c.clientHeight;
    if (!w || !h) return;
    const dpr = window.devicePixelRatio || 1;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr);
      c.height = Math.round(h * dpr);
    }
    const ctx = c.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    if (!this.result) {
      ctx.clearRect(0, 0, w, h);
      ctx.fillStyle = css('--muted', '#7f98b2');
      ctx.font = '12px system-ui, sans-serif';
      ctx.textAlign = 'center';
      ctx.fillText(this.job && !FINAL.has(this.job.status) ? 'computing…' : 'no polar yet: Start runs one', w / 2, h / 2);
      this.drawn = null;
      return;
    }
    const r = this.result.data;
    const d = drawPolar(ctx, w, h, r, this.hover);
    // what the plot drew, for the test (window.shiptwin.polar())
    this.drawn = {
      job: this.result.job,
      dpr,
      wave_direction_deg: r.wave_direction_deg,
      current: r.current,
      recommended: r.recommended,
      criteria: r.criteria,
      scale: { max: d.scale.max, ticks: d.scale.ticks, limit: d.scale.limit },
      currentAt: d.curAt,
      recommendedAt: d.recAt,
      cells: d.layout.cells.map(g => {
        const cell = r.cells[g.index];
        const mean = cell.roll_rms_deg ? cell.roll_rms_deg.mean : null;
        return {
          index: g.index, course_deg: cell.course_deg, speed_mps: cell.speed_mps, roll_rms_mean: mean,
          roll_rms_se: cell.roll_rms_deg ? cell.roll_rms_deg.se : null, feasible: cell.feasible,
          rgb: Number.isFinite(mean) ? d.scale.rgb(mean) : null, probe: g.probe, centre: g.centre,
        };
      }),
    };
    this.layout = d.layout;
  }

  cellIndexAt(ev) {
    if (!this.layout) return -1;
    const box = this.canvas.getBoundingClientRect();
    return cellAt(this.layout, ev.clientX - box.left, ev.clientY - box.top);
  }

  onHover(ev) {
    const k = this.cellIndexAt(ev);
    if (k === this.hover) return;
    this.hover = k;
    this.canvas.classList.toggle('pointing', k >= 0);
    this.redraw();
    this.showCell(k);
  }

  // The cell's numbers under the plot (the recommended cell when none is hovered).
  showCell(k) {
    const box = $('polar-cell');
    box.textContent = '';
    const r = this.result && this.result.data;
    if (!r) return;
    const rec = r.recommended;
    const index = k >= 0 ? k : rec ? rec.cell : -1;
    const head = document.createElement('b');
    head.textContent = k >= 0 ? 'Cell: ' : rec ? 'Advised (the nearest cell that meets the criteria): ' : 'No cell meets the criteria.';
    box.append(head);
    if (index < 0 || !r.cells[index]) return;
    for (const line of cellLines(r.cells[index])) {
      const p = document.createElement('div');
      p.textContent = line;
      box.append(p);
    }
    box.dataset.cell = String(index);
  }

  // A click on a cell: the "What if…?" forecast for its course and speed, in the sea now, with
  // the polar's controller when the forecast can set it.
  onClick(ev) {
    const k = this.cellIndexAt(ev);
    const r = this.result && this.result.data;
    if (k < 0 || !r || !this.app.forecast) return;
    const cell = r.cells[k];
    const fcMode = $('fc-mode');
    fcMode.value = [...fcMode.options].some(o => o.value === r.controller) ? r.controller : '';
    $('fc-sea').value = '';
    const setpoint = angleForField(cell.course_deg, this.contract.field('RuntimeChange', '/heading/setpoint_deg'));
    this.app.forecast.run({ heading: { setpoint_deg: setpoint }, speed_mps: cell.speed_mps },
      `course ${fmt(cell.course_deg, 0)}°, ${short(cell.speed_mps, 2)} m/s`);
    say(this.msg, `What if…? runs the course ${fmt(cell.course_deg, 0)}° at ${short(cell.speed_mps, 2)} m/s.`, true);
  }

  // A read-only copy of what the panel shows (the test hook).
  snapshot() {
    const bar = $('polar-progress');
    return JSON.parse(JSON.stringify({
      twin: this.twin,
      job: this.job ? { id: this.job.id, status: this.job.status, progress: this.job.progress } : null,
      bar: { value: bar.hasAttribute('value') ? bar.value : null, max: bar.max, text: $('polar-progress-text').textContent },
      drawn: this.drawn,
      cellText: $('polar-cell').textContent,
    }));
  }
}

// The live charts, all drawn by uPlot (vendor/uPlot.iife.min.js, pinned in package.json).
// This module only configures uPlot and hands it columns from the TelemetryBuffer; limits are
// ordinary dashed series at the actuator limits. x = simulated time t_s, shown as min:s.
// A measured twin's charts add the measured roll and heading (dots) over the estimate with the
// estimate's ±2 sd band, and the controller's advice beside the measured rudder and fin; those
// series are hidden for a simulated twin (setMeasured).

import { BAND_SD, alignTurns, bandColumns } from './measured.js';

const C = {
  axis: '#7f98b2', grid: '#172c42',
  ship: '#4fd1ff', shadow: '#ffb347', setpoint: '#ff5fa2',
  rudder: '#3ddc97', fin: '#b78cff', cmd: '#5d7894', limit: '#ff5d5d', eta: '#ffd84d',
  meas: '#f4f7fb', band: 'rgba(79, 209, 255, 0.16)', bandEdge: 'rgba(79, 209, 255, 0.35)', advised: '#ffd84d',
};
// Measured values as dots, no line: they are samples, the estimate is the line through them.
const dots = { paths: () => null, points: { show: true, size: 3, width: 0, fill: C.meas, stroke: C.meas } };
const edge = { stroke: C.bandEdge, width: 0.6 };
const REDRAW_MIN_MS = 80;   // at most ~12 redraws per second, whatever the frame rate

export function fmtClock(t) {
  if (t === null || !Number.isFinite(t)) return '—';
  const neg = t < 0; t = Math.abs(t);
  const h = Math.floor(t / 3600), m = Math.floor((t % 3600) / 60), s = Math.floor(t % 60);
  const mm = h ? String(m).padStart(2, '0') : String(m);
  return `${neg ? '-' : ''}${h ? h + ':' : ''}${mm}:${String(s).padStart(2, '0')}`;
}

function axes(yLabel, yValues) {
  return [
    { stroke: C.axis, grid: { stroke: C.grid, width: 1 }, ticks: { stroke: C.grid, width: 1 },
      values: (u, splits) => splits.map(fmtClock), size: 28, font: '11px system-ui, sans-serif' },
    { stroke: C.axis, grid: { stroke: C.grid, width: 1 }, ticks: { stroke: C.grid, width: 1 },
      label: yLabel, labelSize: 14, labelFont: '11px system-ui, sans-serif', size: 46, space: 22,
      font: '11px system-ui, sans-serif', values: yValues },
  ];
}

const symmetric = floor => (u, min, max) => {
  const m = Math.max(floor, Math.abs(min ?? 0), Math.abs(max ?? 0)) * 1.1;
  return [-m, m];
};
const padded = pad => (u, min, max) => {
  if (min === null || max === null || !Number.isFinite(min) || !Number.isFinite(max)) return [-pad, pad];
  const mid = (min + max) / 2, half = Math.max(max - min, pad) * 0.6;
  return [mid - half, mid + half];
};

// Chart specifications: which buffer columns go where.
const SPECS = {
  roll: {
    height: 150,
    series: [
      { label: 'φ controlled', stroke: C.ship, width: 1.6 },
      { label: 'φ uncontrolled shadow', stroke: C.shadow, width: 1.2, dash: [5, 3] },
      { label: 'φ measured', stroke: C.meas, measured: true, ...dots },
      { label: `φ + ${BAND_SD} sd`, measured: true, ...edge },
      { label: `φ − ${BAND_SD} sd`, measured: true, ...edge },
    ],
    bands: [{ series: [4, 5], fill: C.band }],
    y: symmetric(1), yLabel: '°',
    columns: b => [b.cols.phi_deg, b.cols.phi_shadow_deg, b.cols.phi_meas_deg, ...bandColumns(b.cols.phi_deg, b.cols.sd_phi_deg)],
  },
  yaw: {
    height: 115,
    series: [
      { label: 'ψ heading', stroke: C.ship, width: 1.6 },
      { label: 'ψd setpoint (from the server)', stroke: C.setpoint, width: 1.4, dash: [6, 4] },
      { label: 'ψ measured', stroke: C.meas, measured: true, ...dots },
      { label: `ψ + ${BAND_SD} sd`, measured: true, ...edge },
      { label: `ψ − ${BAND_SD} sd`, measured: true, ...edge },
    ],
    bands: [{ series: [4, 5], fill: C.band }],
    y: padded(4), yLabel: '°',
    // psi is unwrapped; psi_d and the measured heading are drawn at the turn (multiple of 360°)
    // nearest to psi.
    columns: b => {
      const psi = b.cols.psi_deg;
      return [psi, alignTurns(b.cols.psi_d_deg, psi), alignTurns(b.cols.psi_meas_deg, psi), ...bandColumns(psi, b.cols.sd_psi_deg)];
    },
  },
  rudder: {
    height: 105,
    series: [
      { label: 'δ', stroke: C.rudder, width: 1.5 },
      { label: 'δ cmd', stroke: C.cmd, width: 1 },
      { label: 'limit', stroke: C.limit, width: 1, dash: [4, 4] },
      { label: '−limit', stroke: C.limit, width: 1, dash: [4, 4] },
      { label: 'δ advised', stroke: C.advised, width: 1.2, dash: [3, 2], measured: true },
    ],
    y: symmetric(1), yLabel: '°',
    columns: (b, lim) => [b.cols.delta_deg, b.cols.delta_cmd_deg,
      constant(b.length, lim.rudderMaxDeg), constant(b.length, lim.rudderMaxDeg === null ? null : -lim.rudderMaxDeg),
      b.cols.advised_delta_deg],
  },
  fin: {
    height: 105,
    series: [
      { label: 'fin force', stroke: C.fin, width: 1.5 },
      { label: 'cmd', stroke: C.cmd, width: 1 },
      { label: 'limit', stroke: C.limit, width: 1, dash: [4, 4] },
      { label: '−limit', stroke: C.limit, width: 1, dash: [4, 4] },
      { label: 'advised', stroke: C.advised, width: 1.2, dash: [3, 2], measured: true },
    ],
    y: symmetric(1), yLabel: 'kN',
    columns: (b, lim) => {
      const kn = col => col.map(v => (v === null ? null : v / 1000));
      const l = lim.finMaxN === null ? null : lim.finMaxN / 1000;
      return [kn(b.cols.fin_force_n), kn(b.cols.fin_force_cmd_n), constant(b.length, l), constant(b.length, l === null ? null : -l),
        kn(b.cols.advised_fin_force_n)];
    },
  },
  eta: {
    height: 85,
    series: [{ label: 'η (10⁻³ rad/s)', stroke: C.eta, width: 1.4 }],
    y: padded(2), yLabel: '10⁻³ rad/s',
    columns: b => [b.cols.eta.map(v => (v === null ? null : v * 1000))],
  },
};

// The captions of a measured twin's charts (a simulated twin's are the page's own, index.html).
const MEASURED_CAPTIONS = {
  roll: `Roll φ (°): the estimate (line, ±${BAND_SD} sd band) over the measured roll (dots); the shadow is the estimated ship without stabiliser`,
  yaw: `Heading ψ (°): the estimate (±${BAND_SD} sd band) over the measured heading (dots), and the setpoint ψd`,
  rudder: 'Rudder δ (°): measured, the servo command, and the controller\'s advice, with its limits',
  fin: 'Fin force (kN): measured (or estimated), the command, and the controller\'s advice, with its limits',
};

function constant(n, v) { return new Array(n).fill(v); }

export class Charts {
  // figures: {roll: HTMLElement, yaw, rudder, fin, eta}
  constructor(figures) {
    if (typeof window.uPlot !== 'function') throw new Error('uPlot did not load (vendor/uPlot.iife.min.js)');
    this.windowS = 60;
    this.measured = false;
    this.limits = { rudderMaxDeg: null, finMaxN: null };
    this.buffer = null;
    this.plots = {};
    this.captions = {};
    this.lastDraw = 0;
    this.pending = false;
    for (const [name, spec] of Object.entries(SPECS)) {
      const el = figures[name];
      const cap = el.querySelector('figcaption');
      if (cap) this.captions[name] = { el: cap, simulated: cap.textContent };
      const opts = {
        width: Math.max(200, el.clientWidth),
        height: spec.height,
        pxAlign: false,
        cursor: { sync: { key: 'shiptwin-x' }, drag: { x: false, y: false } },
        legend: { live: true },
        scales: { x: { time: false, range: () => this.xRange() }, y: { range: spec.y } },
        axes: axes(spec.yLabel, spec.yValues),
        series: [{ label: 't', value: (u, v) => fmtClock(v) },
          ...spec.series.map(({ measured, ...s }) => ({ spanGaps: false, points: { show: false }, ...s, show: !measured }))],
        bands: (spec.bands || []).map(b => ({ ...b })),
      };
      const empty = [[], ...spec.series.map(() => [])];
      this.plots[name] = new window.uPlot(opts, empty, el);
    }
    this.resizer = new ResizeObserver(entries => {
      for (const e of entries) {
        const name = e.target.dataset.chart;
        const plot = this.plots[name];
        const w = Math.floor(e.contentRect.width);
        if (plot && w > 0 && Math.abs(plot.width - w) > 1) plot.setSize({ width: w, height: SPECS[name].height });
      }
    });
    for (const [name, el] of Object.entries(figures)) { el.dataset.chart = name; this.resizer.observe(el); }
  }

  xRange() {
    const b = this.buffer;
    const end = b && b.length ? b.lastT : 0;
    if (end < this.windowS) return [Math.min(0, end), this.windowS];
    return [end - this.windowS, end];
  }

  setWindow(seconds) { this.windowS = seconds; this.requestDraw(true); }
  // Shows the measured twin's series (measured values, ±2 sd bands, advice) or hides them.
  setMeasured(on) {
    if (this.measured === on) return;
    this.measured = on;
    for (const [name, spec] of Object.entries(SPECS)) {
      spec.series.forEach((s, i) => { if (s.measured) this.plots[name].setSeries(i + 1, { show: on }); });
      const cap = this.captions[name];
      if (cap) cap.el.textContent = on && MEASURED_CAPTIONS[name] ? MEASURED_CAPTIONS[name] : cap.simulated;
    }
    this.requestDraw(true);
  }
  setLimits(l) { this.limits = { ...this.limits, ...l }; this.requestDraw(true); }
  attach(buffer) { this.buffer = buffer; this.requestDraw(true); }

  // Coalesces redraws to at most one per REDRAW_MIN_MS, on an animation frame.
  requestDraw(now = false) {
    if (this.pending) return;
    this.pending = true;
    const wait = now ? 0 : Math.max(0, REDRAW_MIN_MS - (performance.now() - this.lastDraw));
    setTimeout(() => requestAnimationFrame(() => { this.pending = false; this.draw(); }), wait);
  }

  draw() {
    this.lastDraw = performance.now();
    const b = this.buffer;
    for (const [name, spec] of Object.entries(SPECS)) {
      const plot = this.plots[name];
      if (!b) { plot.setData([[], ...spec.series.map(() => [])]); continue; }
      // Copies: the buffer's columns grow and are trimmed in place between draws, and a chart
      // holding them would pair the x values of later frames with the derived series (ψd, kN)
      // computed at this draw.
      plot.setData([b.cols.t_s, ...spec.columns(b, this.limits)].map(col => col.slice()));
    }
  }

  // Read-only view of what a chart currently holds (used by the end-to-end test).
  data(name) {
    const p = this.plots[name];
    return p ? p.data.map(col => Array.from(col)) : null;
  }

  // The labels of a chart's series and whether each is shown (the end-to-end test).
  seriesOf(name) {
    const p = this.plots[name];
    return p ? p.series.slice(1).map(s => ({ label: s.label, show: s.show })) : null;
  }
}

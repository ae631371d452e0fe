// The two instruments: a top view (north up: ship heading ψ, setpoint ψd on the rim, the waves)
// and a heel indicator seen from astern (controlled φ and the uncontrolled shadow).
// Plain SVG in index.html; this module only moves its parts with the transform attribute.
//
// The waves are drawn from the twin view's `sea_effective` (docs/api.md "Twin view"), named as
// the API names them: β = `wave_direction_deg`, where the waves travel to (clockwise from north;
// in follows_heading, fixed in space) and χ = `encounter_angle_deg`, the encounter angle
// (0 following, 180 head seas), with χ = β − ψ. With β the arrow points to β and χ is worked out
// from each frame's ψ, so both follow a turn at once; in fixed mode (β null) the sea turns with
// the ship and the arrow points to ψ + χ.

import { wrap180, wrap360 } from './format.js';

const SVGNS = 'http://www.w3.org/2000/svg';

function el(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}
const f1 = v => (Number.isFinite(v) ? v.toFixed(1) : '—');

// Where the wave arrow points and what the read-out says, from a frame's ψ (deg, unwrapped) and
// the twin view's sea_effective; null when there are no waves to draw (calm, or no ψ yet).
// {toDeg: bearing the waves travel to, chiDeg: encounter angle now, betaDeg: β or null}.
export function waveArrow(psiDeg, seaEffective) {
  const e = seaEffective;
  if (!e || !(e.hs_m > 0) || !Number.isFinite(psiDeg)) return null;
  if (Number.isFinite(e.wave_direction_deg)) {
    const beta = e.wave_direction_deg;
    return { toDeg: wrap360(beta), chiDeg: wrap180(beta - psiDeg), betaDeg: wrap360(beta) };
  }
  if (!Number.isFinite(e.encounter_angle_deg)) return null;
  return { toDeg: wrap360(psiDeg + e.encounter_angle_deg), chiDeg: wrap180(e.encounter_angle_deg), betaDeg: null };
}

export function waveText(arrow) {
  if (!arrow) return 'calm';
  const chi = `χ ${f1(arrow.chiDeg)}° (encounter)`;
  return arrow.betaDeg === null ? `${chi}, turning with the ship` : `β ${f1(arrow.betaDeg)}° (wave direction) · ${chi}`;
}

export class Instruments {
  constructor() {
    this.ship = document.getElementById('tv-ship');
    this.setpoint = document.getElementById('tv-setpoint');
    this.waves = document.getElementById('tv-waves');
    this.tvValues = document.getElementById('tv-values');
    this.heelShip = document.getElementById('heel-ship');
    this.heelShadow = document.getElementById('heel-shadow');
    this.heelValues = document.getElementById('heel-values');
    this.drawDialTicks(document.getElementById('tv-ticks'));
    this.drawHeelScale(document.getElementById('heel-ticks'));
    this.drawWaves();
  }

  drawDialTicks(g) {
    for (let a = 0; a < 360; a += 10) {
      const major = a % 90 === 0, mid = a % 30 === 0;
      const r0 = major ? 80 : mid ? 84 : 88;
      const t = a * Math.PI / 180;
      el('line', { x1: r0 * Math.sin(t), y1: -r0 * Math.cos(t), x2: 92 * Math.sin(t), y2: -92 * Math.cos(t),
        class: major || mid ? 'dial-tick major' : 'dial-tick' }, g);
    }
  }

  drawHeelScale(g) {
    el('path', { d: 'M -62 0 A 62 62 0 0 1 62 0', class: 'heel-arc' }, g);
    for (let a = -40; a <= 40; a += 10) {
      const t = a * Math.PI / 180;
      el('line', { x1: 56 * Math.sin(t), y1: -56 * Math.cos(t), x2: 62 * Math.sin(t), y2: -62 * Math.cos(t), class: 'heel-tick' }, g);
      if (a % 20 === 0) {
        const lab = el('text', { x: 70 * Math.sin(t), y: -70 * Math.cos(t) + 3, class: 'heel-label' }, g);
        lab.textContent = `${Math.abs(a)}`;
      }
    }
  }

  // Local frame: waves travel toward -y (up); crests upstream (below the ship), arrow at the side.
  drawWaves() {
    const g = this.waves;
    for (const y of [58, 68, 78]) {
      el('path', { d: `M -34 ${y} q 8.5 -5 17 0 t 17 0 t 17 0 t 17 0` }, g);
    }
    el('path', { d: 'M 0 52 L 0 34', class: 'wave-shaft' }, g);
    el('path', { d: 'M 0 26 l -6 10 h 12 z', class: 'arrow' }, g);
    this.waves.classList.add('hidden');
  }

  // frame: telemetry (psi_deg, psi_d_deg, phi_deg, phi_shadow_deg); seaEffective: the twin
  // view's sea_effective.
  update(frame, seaEffective) {
    if (!frame) return;
    const psi = frame.psi_deg, psiD = frame.psi_d_deg;
    if (Number.isFinite(psi)) this.ship.setAttribute('transform', `rotate(${psi})`);
    if (Number.isFinite(psiD)) this.setpoint.setAttribute('transform', `rotate(${psiD})`);
    const arrow = waveArrow(psi, seaEffective);
    if (arrow) {
      this.waves.setAttribute('transform', `rotate(${arrow.toDeg})`);
      this.waves.classList.remove('hidden');
    } else {
      this.waves.classList.add('hidden');
    }
    this.tvValues.textContent = `ψ ${f1(wrap360(psi))}° · ψd ${f1(psiD)}° · waves ${waveText(arrow)}`;
    const phi = frame.phi_deg, sh = frame.phi_shadow_deg;
    if (Number.isFinite(phi)) this.heelShip.setAttribute('transform', `rotate(${phi})`);
    if (Number.isFinite(sh)) this.heelShadow.setAttribute('transform', `rotate(${sh})`);
    this.heelValues.textContent = `φ ${sign(phi)}° · shadow ${sign(sh)}°`;
  }

  clear() {
    this.ship.removeAttribute('transform');
    this.setpoint.removeAttribute('transform');
    this.waves.classList.add('hidden');
    this.heelShip.removeAttribute('transform');
    this.heelShadow.removeAttribute('transform');
    this.tvValues.textContent = 'ψ — · ψd — · waves —';
    this.heelValues.textContent = 'φ — · shadow —';
  }
}

function sign(v) {
  if (!Number.isFinite(v)) return '—';
  return `${v >= 0 ? '+' : '−'}${Math.abs(v).toFixed(1)}`;
}

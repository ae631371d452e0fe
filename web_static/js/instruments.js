// The two instruments: a top view (north up: ship heading ψ, setpoint ψd on the rim, wave
// direction) and a heel indicator seen from astern (controlled φ and the uncontrolled shadow).
// Plain SVG in index.html; this module only moves its parts with the transform attribute.

const SVGNS = 'http://www.w3.org/2000/svg';

function el(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}
const f1 = v => (Number.isFinite(v) ? v.toFixed(1) : '—');
const wrap360 = d => ((d % 360) + 360) % 360;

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
    this.encounterDeg = null;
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

  // frame: telemetry (psi_deg, psi_d_deg, phi_deg, phi_shadow_deg); sea: effective sea config.
  update(frame, sea) {
    if (!frame) return;
    const psi = frame.psi_deg, psiD = frame.psi_d_deg;
    if (Number.isFinite(psi)) this.ship.setAttribute('transform', `rotate(${psi})`);
    if (Number.isFinite(psiD)) this.setpoint.setAttribute('transform', `rotate(${psiD})`);
    let waveText = 'calm';
    if (sea && Number.isFinite(sea.encounter_angle_deg) && sea.sea_state !== 0 && Number.isFinite(psi)) {
      // Encounter angle beta: 0 = following, 180 = head seas; propagation bearing = psi + beta
      // (docs/physics.md, follows_heading: angle = wave direction - psi).
      const chi = psi + sea.encounter_angle_deg;
      this.waves.setAttribute('transform', `rotate(${chi})`);
      this.waves.classList.remove('hidden');
      waveText = `to ${wrap360(chi).toFixed(0)}° (β ${f1(sea.encounter_angle_deg)}°)`;
    } else {
      this.waves.classList.add('hidden');
    }
    this.tvValues.textContent = `ψ ${f1(wrap360(psi))}° · ψd ${f1(psiD)}° · waves ${waveText}`;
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

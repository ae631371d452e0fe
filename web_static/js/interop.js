// The watched twin's position (dead-reckoned lat/lon, course and speed over ground, from its
// telemetry frames) and how other software connects to it: the Signal K stream and discovery
// URLs, the NMEA 0183 HTTP stream and, when the server has one, the NMEA TCP port
// (docs/api.md "Signal K", "NMEA 0183"; docs/dashboard.md).
//
// The pure helpers (formatting, the twin's Signal K identity, the connection lines) are exported
// for the unit tests; ConnectPanel puts them on the page.

import { request, getKey } from './api.js';
import { $, fmt, setText, wrap360 } from './format.js';

const KNOT_MPS = 1852 / 3600;

// One coordinate in degrees and decimal minutes: 54.5 -> "54° 30.000′ N" (latitude, two degree
// digits) or "010° 05.500′ E" (longitude, three); 0.001′ is about 1.9 m. Rounding that reaches
// 60′ carries into the degrees. null/NaN -> "—".
export function formatDegMin(value, isLat, minuteDigits = 3) {
  if (value === null || value === undefined || !Number.isFinite(value)) return '—';
  const hemi = isLat ? (value < 0 ? 'S' : 'N') : (value < 0 ? 'W' : 'E');
  const abs = Math.abs(value);
  let deg = Math.floor(abs);
  const scale = 10 ** minuteDigits;
  let minutes = Math.round((abs - deg) * 60 * scale) / scale;
  if (minutes >= 60) { deg += 1; minutes = 0; }
  const d = String(deg).padStart(isLat ? 2 : 3, '0');
  const m = minutes.toFixed(minuteDigits).padStart(minuteDigits + 3, '0');
  // A value that rounds to 0°00.000′ shows no hemisphere sign flip: it is N / E.
  const zero = deg === 0 && minutes === 0;
  return `${d}° ${m}′ ${zero ? (isLat ? 'N' : 'E') : hemi}`;
}
export const formatLat = v => formatDegMin(v, true);
export const formatLon = v => formatDegMin(v, false);

// Course over ground as a three-digit bearing: 5.04 -> "005.0°", 359.97 -> "000.0°".
export function formatCourse(deg) {
  if (!Number.isFinite(deg)) return '—';
  let t = wrap360(deg).toFixed(1);
  if (t === '360.0') t = '0.0';
  return `${t.padStart(5, '0')}°`;
}

// Speed over ground in m/s and knots: 7 -> "7.0 m/s · 13.6 kn".
export function formatSpeed(mps) {
  if (!Number.isFinite(mps)) return '—';
  return `${fmt(mps, 1)} m/s · ${fmt(mps / KNOT_MPS, 1)} kn`;
}

// SHA-1 (FIPS 180-4) of a byte array -> 20 bytes.
export function sha1(bytes) {
  const ml = bytes.length;
  const withPad = ((ml + 9 + 63) >> 6) << 6;
  const m = new Uint8Array(withPad);
  m.set(bytes);
  m[ml] = 0x80;
  const dv = new DataView(m.buffer);
  dv.setUint32(withPad - 8, Math.floor(ml / 0x20000000), false);
  dv.setUint32(withPad - 4, (ml * 8) >>> 0, false);
  let h0 = 0x67452301, h1 = 0xefcdab89, h2 = 0x98badcfe, h3 = 0x10325476, h4 = 0xc3d2e1f0;
  const w = new Uint32Array(80);
  for (let off = 0; off < withPad; off += 64) {
    for (let i = 0; i < 16; i++) w[i] = dv.getUint32(off + 4 * i, false);
    for (let i = 16; i < 80; i++) {
      const x = w[i - 3] ^ w[i - 8] ^ w[i - 14] ^ w[i - 16];
      w[i] = (x << 1) | (x >>> 31);
    }
    let a = h0, b = h1, c = h2, d = h3, e = h4;
    for (let i = 0; i < 80; i++) {
      let f, k;
      if (i < 20) { f = (b & c) | (~b & d); k = 0x5a827999; }
      else if (i < 40) { f = b ^ c ^ d; k = 0x6ed9eba1; }
      else if (i < 60) { f = (b & c) | (b & d) | (c & d); k = 0x8f1bbcdc; }
      else { f = b ^ c ^ d; k = 0xca62c1d6; }
      const t = (((a << 5) | (a >>> 27)) + f + e + k + w[i]) >>> 0;
      e = d; d = c; c = (b << 30) | (b >>> 2); b = a; a = t;
    }
    h0 = (h0 + a) >>> 0; h1 = (h1 + b) >>> 0; h2 = (h2 + c) >>> 0; h3 = (h3 + d) >>> 0; h4 = (h4 + e) >>> 0;
  }
  const out = new Uint8Array(20);
  const ov = new DataView(out.buffer);
  [h0, h1, h2, h3, h4].forEach((h, i) => ov.setUint32(4 * i, h, false));
  return out;
}

// A name-based UUID, version 5 (RFC 9562 §5.5): SHA-1 of the namespace's 16 bytes then the
// name's UTF-8, truncated to 16 bytes, version nibble 5, variant 10; lower-case text.
export function uuidV5(namespace, name) {
  const hex = namespace.replace(/-/g, '');
  if (!/^[0-9a-fA-F]{32}$/.test(hex)) throw new Error(`not a UUID: ${namespace}`);
  const ns = new Uint8Array(16);
  for (let i = 0; i < 16; i++) ns[i] = parseInt(hex.slice(2 * i, 2 * i + 2), 16);
  const nameBytes = new TextEncoder().encode(name);
  const buf = new Uint8Array(16 + nameBytes.length);
  buf.set(ns);
  buf.set(nameBytes, 16);
  const h = sha1(buf).slice(0, 16);
  h[6] = (h[6] & 0x0f) | 0x50;
  h[8] = (h[8] & 0x3f) | 0x80;
  const s = Array.from(h, b => b.toString(16).padStart(2, '0')).join('');
  return `${s.slice(0, 8)}-${s.slice(8, 12)}-${s.slice(12, 16)}-${s.slice(16, 20)}-${s.slice(20)}`;
}

// The namespace of shiptwin's twin UUIDs (docs/api.md "Signal K": a twin's vessel key is
// urn:mrn:signalk:uuid:<UUID v5 of its id in this namespace>). The page checks the key it
// derives against the server's vessel list before it shows it.
export const TWIN_UUID_NAMESPACE = 'a1f0c4d2-5e3b-4c7a-9b1d-2f6e8a0c3d57';
export function vesselKey(twinId) { return `urn:mrn:signalk:uuid:${uuidV5(TWIN_UUID_NAMESPACE, twinId)}`; }

// http://h:p -> ws://h:p, https -> wss.
export function wsOrigin(origin) { return origin.replace(/^http(s?):/, 'ws$1:'); }

// The lines of the connect box for twin `id`:
//   origin   the page's origin (how this browser reaches the server; right behind a proxy too)
//   isSelf   whether the twin is the server's Signal K self (GET /signalk/v1/api/self)
//   key      vessel key of the twin under `vessels`, or null when the server does not list it
//   nmea     GET /api/v1/nmea's answer ({tcp: null | {host, port, twin}}), or null if unknown
//   hostname the page's host name, used when the TCP port is bound to every address
//   keyed    whether the page uses an access key (the commands then say where it goes)
export function connectLines({ origin, id, isSelf, key, nmea, hostname, keyed }) {
  const ws = wsOrigin(origin);
  const enc = encodeURIComponent(id);
  const lines = {
    signalkStream: `${ws}/signalk/v1/stream?subscribe=${isSelf ? 'self' : 'all'}`,
    signalkDiscovery: `${origin}/signalk`,
    signalkContext: key ? `vessels.${key}` : null,
    signalkNote: isSelf
      ? 'This twin is the server\u2019s Signal K self.'
      : 'Not the server\u2019s self: subscribe=all carries every twin; this one is the context below.',
    nmeaCurl: `curl -N${keyed ? ' -H "Authorization: Bearer $SHIPTWIN_READ_KEY"' : ''} ${origin}/api/v1/twins/${enc}/nmea`,
    nmeaTcp: null,
    nmeaTcpNote: '',
  };
  if (keyed) lines.signalkStream += '&access_token=$SHIPTWIN_READ_KEY';
  if (!nmea) {
    lines.nmeaTcpNote = 'This server does not say whether it has an NMEA TCP port.';
  } else if (!nmea.tcp) {
    lines.nmeaTcpNote = 'No NMEA TCP port (the server runs without --nmea-port).';
  } else {
    const anyAddress = ['0.0.0.0', '::', ''].includes(nmea.tcp.host ?? '');
    const host = anyAddress ? hostname : nmea.tcp.host;
    const hostPort = `${host.includes(':') ? `[${host}]` : host}:${nmea.tcp.port}`;
    if (nmea.tcp.twin === id) {
      lines.nmeaTcp = `nc ${host} ${nmea.tcp.port}`;
      lines.nmeaTcpNote = `TCP ${hostPort} streams this twin${anyAddress ? '' : ` (bound to ${nmea.tcp.host})`}.`;
    } else {
      lines.nmeaTcpNote = `The TCP port ${hostPort} streams twin ${nmea.tcp.twin}, not this one.`;
    }
  }
  return lines;
}

// What the served OpenAPI document says the server offers (the page asks only for what is there,
// so a server without one of the interfaces costs no failed request).
export function offered(doc) {
  const paths = Object.keys((doc && doc.paths) || {});
  return {
    signalk: paths.some(p => p === '/signalk' || p.startsWith('/signalk/')),
    nmeaHttp: paths.includes('/api/v1/twins/{id}/nmea'),
    nmeaInfo: paths.includes('/api/v1/nmea'),
  };
}

// The "Position & connect" panel of the watched twin.
export class ConnectPanel {
  constructor(contract) {
    this.has = offered(contract && contract.doc);
    this.id = null;
    this.key = null;
    this.generation = 0;
    this.self = null;
    this.nmea = null;
    this.keys = new Map();
  }

  // A twin was picked (null: none): fetch what the connect lines need, then draw them.
  async setTwin(id) {
    const gen = ++this.generation;
    this.id = id;
    this.key = null;
    $('ix-panel').classList.toggle('hidden', !id);
    this.update(null);
    if (!id) return;
    this.render();
    const none = Promise.resolve(null);
    const [self, nmea, key] = await Promise.all([
      this.has.signalk
        ? request('GET', '/signalk/v1/api/self').then(r => (typeof r.data === 'string' ? r.data : null), () => null)
        : none,
      this.has.nmeaInfo
        ? request('GET', '/api/v1/nmea').then(r => (r.data && typeof r.data === 'object' ? r.data : null), () => null)
        : none,
      this.has.signalk ? this.confirmedKey(id) : none,
    ]);
    if (gen !== this.generation) return;
    this.self = self;
    this.nmea = nmea;
    this.key = key;
    this.render();
  }

  // The derived vessel key when the server has that vessel, else null.
  async confirmedKey(id) {
    if (this.keys.has(id)) return this.keys.get(id);
    const key = vesselKey(id);   // letters, digits, ':' and '-': nothing to escape in a path
    const answer = await request('GET', `/signalk/v1/api/vessels/${key}/uuid`).then(r => r.data, () => null);
    const known = answer === key ? key : null;
    if (known) this.keys.set(id, known);
    return known;
  }

  render() {
    if (!this.id) return;
    const l = connectLines({
      origin: location.origin, id: this.id, key: this.key, nmea: this.nmea,
      isSelf: Boolean(this.key) && this.self === `vessels.${this.key}`,
      hostname: location.hostname, keyed: Boolean(getKey()),
    });
    const sk = this.has.signalk;
    for (const el of ['ix-sk-stream', 'ix-sk-discovery', 'ix-sk-context']) {
      $(el).parentElement.classList.toggle('hidden', !sk);
      $(el).parentElement.previousElementSibling.classList.toggle('hidden', !sk);
    }
    setText($('ix-sk-stream'), l.signalkStream);
    setText($('ix-sk-discovery'), l.signalkDiscovery);
    setText($('ix-sk-context'), l.signalkContext ?? '(not confirmed by the server)');
    setText($('ix-sk-note'), sk ? l.signalkNote : '');
    $('ix-nmea-curl').parentElement.classList.toggle('hidden', !this.has.nmeaHttp);
    $('ix-nmea-curl').parentElement.previousElementSibling.classList.toggle('hidden', !this.has.nmeaHttp);
    setText($('ix-nmea-curl'), l.nmeaCurl);
    $('ix-nmea-tcp-row').classList.toggle('hidden', !l.nmeaTcp);
    setText($('ix-nmea-tcp'), l.nmeaTcp ?? '');
    setText($('ix-nmea-note'), this.has.nmeaInfo ? l.nmeaTcpNote : '');
    setText($('ix-none'), sk || this.has.nmeaHttp ? '' : 'This server offers neither Signal K nor NMEA 0183.');
  }

  // A telemetry frame (or the twin view's state): the position read-outs.
  update(f) {
    setText($('ix-lat'), formatLat(f ? f.lat_deg : null));
    setText($('ix-lon'), formatLon(f ? f.lon_deg : null));
    setText($('ix-cog'), formatCourse(f ? f.cog_deg : null));
    setText($('ix-sog'), formatSpeed(f ? f.sog_mps : null));
  }
}

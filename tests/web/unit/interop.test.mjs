// The position read-outs and the connect box of web_static/js/interop.js: degrees-minutes,
// course and speed formatting, SHA-1 / UUID v5 (a twin's Signal K vessel key), and the
// connection lines for each kind of server answer.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createHash } from 'node:crypto';
import {
  formatDegMin, formatLat, formatLon, formatCourse, formatSpeed, sha1, uuidV5, vesselKey,
  TWIN_UUID_NAMESPACE, wsOrigin, connectLines, offered,
} from '../../../web_static/js/interop.js';

// Parses "DD° MM.mmm′ H" back to signed degrees.
function parseDegMin(text) {
  const m = /^(\d{2,3})° (\d{2}\.\d{3})′ ([NSEW])$/.exec(text);
  assert.ok(m, `bad format: ${text}`);
  const v = Number(m[1]) + Number(m[2]) / 60;
  return m[3] === 'S' || m[3] === 'W' ? -v : v;
}

test('latitude and longitude in degrees and decimal minutes, hemisphere letters', () => {
  assert.equal(formatLat(54.5), '54° 30.000′ N');
  assert.equal(formatLat(-33.8568), '33° 51.408′ S');
  assert.equal(formatLon(10.0916667), '010° 05.500′ E');
  assert.equal(formatLon(-70.25), '070° 15.000′ W');
  assert.equal(formatLon(-180), '180° 00.000′ W');
  assert.equal(formatLat(0), '00° 00.000′ N');
  assert.equal(formatLon(-0.0000001), '000° 00.000′ E');  // rounds to zero: no "W" for nothing
  for (const v of [null, undefined, NaN, Infinity]) assert.equal(formatLat(v), '—');
});

test('minutes that round to 60 carry into the degrees', () => {
  assert.equal(formatLat(54.99999999), '55° 00.000′ N');
  assert.equal(formatLon(-9.9999999), '010° 00.000′ W');
  assert.equal(formatDegMin(1.99999, true, 1), '02° 00.0′ N');
});

test('degrees-minutes round-trip within half a thousandth of a minute over the globe', () => {
  let seed = 12345;
  const rnd = () => { seed = (seed * 1103515245 + 12345) % 2147483648; return seed / 2147483648; };
  for (let i = 0; i < 2000; i++) {
    const lat = -90 + 180 * rnd(), lon = -180 + 360 * rnd();
    const bl = parseDegMin(formatLat(lat)), bo = parseDegMin(formatLon(lon));
    assert.ok(Math.abs(bl - lat) <= 0.0005 / 60 + 1e-12, `${lat} -> ${formatLat(lat)}`);
    assert.ok(Math.abs(bo - lon) <= 0.0005 / 60 + 1e-12, `${lon} -> ${formatLon(lon)}`);
  }
});

test('course over ground as a three-digit bearing in [0, 360)', () => {
  assert.equal(formatCourse(5.04), '005.0°');
  assert.equal(formatCourse(359.97), '000.0°');
  assert.equal(formatCourse(-90), '270.0°');
  assert.equal(formatCourse(725), '005.0°');
  assert.equal(formatCourse(123.456), '123.5°');
  assert.equal(formatCourse(null), '—');
  for (let d = -720; d <= 720; d += 13.37) {
    const t = formatCourse(d);
    const v = Number(t.slice(0, -1));
    assert.ok(/^\d{3}\.\d°$/.test(t) && v >= 0 && v < 360, `${d} -> ${t}`);
  }
});

test('speed over ground in m/s and knots', () => {
  assert.equal(formatSpeed(7), '7.0 m/s · 13.6 kn');
  assert.equal(formatSpeed(0), '0.0 m/s · 0.0 kn');
  assert.equal(formatSpeed(1852 / 3600), '0.5 m/s · 1.0 kn');
  assert.equal(formatSpeed(undefined), '—');
});

test('SHA-1 agrees with node:crypto on every length around the padding boundaries', () => {
  let seed = 7;
  const byte = () => { seed = (seed * 1103515245 + 12345) % 2147483648; return seed & 0xff; };
  for (const n of [0, 1, 3, 55, 56, 57, 63, 64, 65, 119, 120, 127, 128, 1000, 4099]) {
    const data = Uint8Array.from({ length: n }, byte);
    const want = createHash('sha1').update(data).digest('hex');
    const got = Buffer.from(sha1(data)).toString('hex');
    assert.equal(got, want, `length ${n}`);
  }
  assert.equal(Buffer.from(sha1(new TextEncoder().encode('abc'))).toString('hex'),
    'a9993e364706816aba3e25717850c26c9cd0d89d');  // FIPS 180-4 example
});

test('UUID v5: the RFC example and the twin keys', () => {
  // RFC 9562 / Python's uuid.uuid5(NAMESPACE_DNS, 'python.org')
  assert.equal(uuidV5('6ba7b810-9dad-11d1-80b4-00c04fd430c8', 'python.org'), '886313e1-3b8a-5372-9b90-0c9aee199e5d');
  // uuid.uuid5(UUID('a1f0c4d2-5e3b-4c7a-9b1d-2f6e8a0c3d57'), name) in Python
  assert.equal(uuidV5(TWIN_UUID_NAMESPACE, 'demo'), 'c5bb16c7-132d-58e4-9151-d5dbcfb0cd5e');
  assert.equal(uuidV5(TWIN_UUID_NAMESPACE, 'my-ship'), 'c0c9508a-f0fe-52bd-a1e6-15a6de786bd8');
  assert.equal(uuidV5(TWIN_UUID_NAMESPACE, 'ü'), '6971b2ce-851a-585c-ba11-e622b49d25ab');   // UTF-8
  assert.equal(vesselKey('demo'), 'urn:mrn:signalk:uuid:c5bb16c7-132d-58e4-9151-d5dbcfb0cd5e');
  for (const id of ['a', 'twin-1', 'x'.repeat(100)]) {
    const u = uuidV5(TWIN_UUID_NAMESPACE, id);
    assert.match(u, /^[0-9a-f]{8}-[0-9a-f]{4}-5[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}$/);
  }
  assert.throws(() => uuidV5('not-a-uuid', 'x'));
});

test('ws origin from the page origin', () => {
  assert.equal(wsOrigin('http://localhost:8080'), 'ws://localhost:8080');
  assert.equal(wsOrigin('https://ship.example'), 'wss://ship.example');
});

const base = { origin: 'http://localhost:8080', hostname: 'localhost', keyed: false };
const key = 'urn:mrn:signalk:uuid:c5bb16c7-132d-58e4-9151-d5dbcfb0cd5e';

test('the self twin gets subscribe=self; another twin subscribe=all and its context', () => {
  const self = connectLines({ ...base, id: 'demo', isSelf: true, key, nmea: { tcp: null } });
  assert.equal(self.signalkStream, 'ws://localhost:8080/signalk/v1/stream?subscribe=self');
  assert.equal(self.signalkDiscovery, 'http://localhost:8080/signalk');
  assert.equal(self.signalkContext, `vessels.${key}`);
  assert.match(self.signalkNote, /self/);
  const other = connectLines({ ...base, id: 'other', isSelf: false, key: null, nmea: null });
  assert.equal(other.signalkStream, 'ws://localhost:8080/signalk/v1/stream?subscribe=all');
  assert.equal(other.signalkContext, null);
  const https = connectLines({ ...base, origin: 'https://ship.example', id: 'a', isSelf: false, key: null, nmea: null });
  assert.equal(https.signalkStream, 'wss://ship.example/signalk/v1/stream?subscribe=all');
});

test('the NMEA HTTP stream command escapes the id and says where a key goes', () => {
  const l = connectLines({ ...base, id: 'my ship/1', isSelf: false, key: null, nmea: null });
  assert.equal(l.nmeaCurl, 'curl -N http://localhost:8080/api/v1/twins/my%20ship%2F1/nmea');
  const k = connectLines({ ...base, keyed: true, id: 'demo', isSelf: true, key, nmea: null });
  assert.equal(k.nmeaCurl, 'curl -N -H "Authorization: Bearer $SHIPTWIN_READ_KEY" http://localhost:8080/api/v1/twins/demo/nmea');
  assert.match(k.signalkStream, /\?subscribe=self&access_token=\$SHIPTWIN_READ_KEY$/);
});

test('the TCP port: unknown, off, this twin, another twin, any-address and IPv6 binds', () => {
  const unknown = connectLines({ ...base, id: 'demo', isSelf: true, key, nmea: null });
  assert.equal(unknown.nmeaTcp, null);
  assert.match(unknown.nmeaTcpNote, /does not say/);
  const off = connectLines({ ...base, id: 'demo', isSelf: true, key, nmea: { tcp: null } });
  assert.equal(off.nmeaTcp, null);
  assert.match(off.nmeaTcpNote, /--nmea-port/);
  const mine = connectLines({ ...base, id: 'demo', isSelf: true, key, nmea: { tcp: { host: '127.0.0.1', port: 10110, twin: 'demo' } } });
  assert.equal(mine.nmeaTcp, 'nc 127.0.0.1 10110');
  assert.match(mine.nmeaTcpNote, /127\.0\.0\.1:10110 streams this twin/);
  const theirs = connectLines({ ...base, id: 'b', isSelf: false, key: null, nmea: { tcp: { host: '127.0.0.1', port: 10110, twin: 'demo' } } });
  assert.equal(theirs.nmeaTcp, null);
  assert.match(theirs.nmeaTcpNote, /streams twin demo, not this one/);
  const any = connectLines({ ...base, hostname: 'bridge.local', id: 'demo', isSelf: true, key, nmea: { tcp: { host: '0.0.0.0', port: 10110, twin: 'demo' } } });
  assert.equal(any.nmeaTcp, 'nc bridge.local 10110');
  const v6 = connectLines({ ...base, id: 'demo', isSelf: true, key, nmea: { tcp: { host: '::1', port: 10110, twin: 'demo' } } });
  assert.equal(v6.nmeaTcp, 'nc ::1 10110');
  assert.match(v6.nmeaTcpNote, /\[::1\]:10110/);
});

test('the panel asks only for what the served document lists', () => {
  assert.deepEqual(offered(null), { signalk: false, nmeaHttp: false, nmeaInfo: false });
  assert.deepEqual(offered({ paths: { '/api/v1/twins': {}, '/api/v1/twins/{id}/stream': {} } }),
    { signalk: false, nmeaHttp: false, nmeaInfo: false });
  assert.deepEqual(offered({ paths: { '/signalk': {}, '/api/v1/twins/{id}/nmea': {} } }),
    { signalk: true, nmeaHttp: true, nmeaInfo: false });
  assert.deepEqual(offered({ paths: { '/signalk/v1/api/self': {}, '/api/v1/nmea': {} } }),
    { signalk: true, nmeaHttp: false, nmeaInfo: true });
  assert.equal(offered({ paths: { '/signalkx': {} } }).signalk, false);
});

// The OpenAPI -> form-field mapping of web_static/js/schema.js, on a document of the shape
// api/openapi.cpp serves (OpenAPI 3.0: boolean exclusive bounds, units in the descriptions).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  resolve, schemaAt, fieldAt, fieldsOf, unitOf, summaryOf, checkNumber, checkString, rangeText,
  numberInputAttributes, parseInput, setAt, getAt, allowedChoices, queryField, sourcesOf, forSource,
} from '../../../web_static/js/schema.js';

const doc = {
  openapi: '3.0.3',
  paths: {
    '/api/v1/twins': {
      get: {
        parameters: [
          { name: 'limit', in: 'query', description: 'Page size. Range: [1, 500].', schema: { type: 'integer', minimum: 1, maximum: 500, default: 100 } },
          { name: 'X-Twin-Id', in: 'header', schema: { type: 'string' } },
        ],
      },
    },
  },
  components: {
    schemas: {
      TwinConfig: {
        type: 'object',
        properties: {
          controller: {
            type: 'object',
            description: 'Fins-rudder controller. Changeable while running (PUT /api/v1/twins/{id}/controller).',
            properties: {
              mode: { type: 'string', enum: ['vsc', 'baseline', 'off'], default: 'vsc' },
              vsc: { $ref: '#/components/schemas/Vsc' },
            },
          },
          heading: {
            type: 'object',
            properties: {
              setpoint_deg: {
                type: 'number', minimum: -180, maximum: 180, exclusiveMaximum: true, default: 0,
                description: 'Heading setpoint psi_d. Unit: deg. Range: [-180, 180) deg. Changeable while running (PUT /api/v1/twins/{id}/heading).',
              },
            },
          },
          id: { type: 'string', pattern: '^[a-z0-9][a-z0-9-]{0,35}$', minLength: 1, maxLength: 36 },
          sea: {
            type: 'object',
            properties: {
              hs_m: { type: 'number', minimum: 0, exclusiveMinimum: true, maximum: 14, description: 'Significant wave height. Unit: m. Range: (0, 14] m. Default: the preset\'s.' },
              sea_state: { type: 'integer', format: 'int64', minimum: 0, maximum: 6, default: 5 },
            },
          },
          time_scale: { type: 'number', minimum: 0.001, maximum: 100, default: 1, description: 'Simulated seconds per wall-clock second. Range: [0.001, 100].' },
        },
      },
      Vsc: {
        type: 'object',
        description: 'VSC gains.',
        properties: {
          k_roll_rad_s2: { type: 'number', minimum: 0, exclusiveMinimum: true, default: 0.2, description: 'Roll switching gain k_1. Unit: rad/s^2. Range: > 0 rad/s^2.' },
          k_p_n_s_per_rad: { type: 'number', minimum: 0, description: 'Fin force per roll rate. Unit: N s/rad. Range: >= 0 N s/rad.' },
          actuator_time_constant_s: { type: 'number', minimum: 0.01, maximum: 1, default: 0.1, description: 'A field the page has never heard of. Unit: s.' },
        },
      },
      Loop: { $ref: '#/components/schemas/Loop' },
    },
  },
};

test('resolve follows $ref chains and refuses loops and outside references', () => {
  assert.equal(resolve(doc, { $ref: '#/components/schemas/Vsc' }), doc.components.schemas.Vsc);
  assert.throws(() => resolve(doc, { $ref: '#/components/schemas/Loop' }), /loop/);
  assert.throws(() => resolve(doc, { $ref: 'other.json#/x' }), /unsupported/);
  assert.throws(() => resolve(doc, { $ref: '#/components/schemas/Nope' }), /not in the document/);
});

test('schemaAt walks properties through references', () => {
  assert.equal(schemaAt(doc, 'TwinConfig', '/controller/vsc'), doc.components.schemas.Vsc);
  assert.equal(schemaAt(doc, 'TwinConfig').type, 'object');
  assert.throws(() => schemaAt(doc, 'TwinConfig', '/controller/pid'), /no TwinConfig\/controller\/pid/);
  assert.throws(() => schemaAt(doc, 'Nothing'), /no schema Nothing/);
});

test('units and summaries come out of the descriptions', () => {
  assert.equal(unitOf('Roll switching gain k_1. Unit: rad/s^2. Range: > 0 rad/s^2.'), 'rad/s^2');
  assert.equal(unitOf('Fin force per roll rate. Unit: N s/rad. Range: >= 0 N s/rad.'), 'N s/rad');
  assert.equal(unitOf('Unit: 1/s.'), '1/s');
  assert.equal(unitOf('Simulated seconds per wall-clock second. Range: [0.001, 100].'), '');
  assert.equal(unitOf(undefined), '');
  assert.equal(summaryOf('Heading setpoint psi_d. Unit: deg. Range: [-180, 180) deg. Changeable while running (PUT x).'), 'Heading setpoint psi_d.');
  assert.equal(summaryOf('Twin id. Range: matching x. Default: y'), 'Twin id.');
  assert.equal(summaryOf('Only words.'), 'Only words.');
});

test('a numeric field carries its bounds, exclusivity, default and unit', () => {
  const sp = fieldAt(doc, 'TwinConfig', '/heading/setpoint_deg');
  assert.deepEqual(
    { name: sp.name, pointer: sp.pointer, kind: sp.kind, min: sp.min, max: sp.max, minExclusive: sp.minExclusive, maxExclusive: sp.maxExclusive, default: sp.default, unit: sp.unit },
    { name: 'setpoint_deg', pointer: '/heading/setpoint_deg', kind: 'number', min: -180, max: 180, minExclusive: false, maxExclusive: true, default: 0, unit: 'deg' });
  const hs = fieldAt(doc, 'TwinConfig', '/sea/hs_m');
  assert.equal(hs.minExclusive, true);
  assert.equal(hs.default, undefined);
  const ss = fieldAt(doc, 'TwinConfig', '/sea/sea_state');
  assert.equal(ss.kind, 'integer');
  const mode = fieldAt(doc, 'TwinConfig', '/controller/mode');
  assert.deepEqual(mode.options, ['vsc', 'baseline', 'off']);
  assert.equal(mode.min, null);
  const id = fieldAt(doc, 'TwinConfig', '/id');
  assert.equal(id.kind, 'string');
  assert.equal(id.maxLength, 36);
  assert.equal(id.min, null, 'a string length is not a numeric bound');
});

test('fieldsOf lists every property, so a field the server adds is a field of the form', () => {
  const gains = fieldsOf(doc, schemaAt(doc, 'TwinConfig', '/controller/vsc'), '/controller/vsc');
  assert.deepEqual(gains.map(f => f.name), ['k_roll_rad_s2', 'k_p_n_s_per_rad', 'actuator_time_constant_s']);
  assert.deepEqual(gains.map(f => f.pointer), ['/controller/vsc/k_roll_rad_s2', '/controller/vsc/k_p_n_s_per_rad', '/controller/vsc/actuator_time_constant_s']);
  const added = gains[2];
  assert.deepEqual([added.min, added.max, added.default, added.unit], [0.01, 1, 0.1, 's']);
  const top = fieldsOf(doc, schemaAt(doc, 'TwinConfig'));
  assert.deepEqual(top.map(f => f.kind), ['object', 'object', 'string', 'object', 'number']);
  const ctl = top[0];
  assert.deepEqual(ctl.fields.map(f => f.pointer), ['/controller/mode', '/controller/vsc']);
  assert.deepEqual(ctl.fields[1].fields.map(f => f.name), gains.map(f => f.name));
});

test('checkNumber applies inclusive and exclusive bounds and integrality', () => {
  const sp = fieldAt(doc, 'TwinConfig', '/heading/setpoint_deg');
  for (const ok of [-180, -179.5, 0, 179.999]) assert.equal(checkNumber(sp, ok), null, String(ok));
  for (const bad of [180, 180.1, -180.001, 1e9]) assert.match(checkNumber(sp, bad), /must be/, String(bad));
  assert.equal(checkNumber(sp, 180), 'must be < 180');
  assert.equal(checkNumber(sp, -181), 'must be ≥ -180');
  const k = fieldAt(doc, 'Vsc', '/k_roll_rad_s2');
  assert.equal(checkNumber(k, 0), 'must be > 0');
  assert.equal(checkNumber(k, 1e-12), null);
  assert.equal(checkNumber(fieldAt(doc, 'Vsc', '/k_p_n_s_per_rad'), 0), null);
  const ss = fieldAt(doc, 'TwinConfig', '/sea/sea_state');
  assert.equal(checkNumber(ss, 2.5), 'a whole number is needed');
  assert.equal(checkNumber(ss, 7), 'must be ≤ 6');
  for (const v of [NaN, Infinity, '3', null]) assert.equal(checkNumber(ss, v), 'a number is needed');
});

test('checkString matches the whole string against the pattern and counts code points', () => {
  const id = fieldAt(doc, 'TwinConfig', '/id');
  for (const ok of ['a', 'twin-1', 'a'.repeat(36)]) assert.equal(checkString(id, ok), null, ok);
  assert.match(checkString(id, 'Twin'), /must match/);
  assert.match(checkString(id, 'a b'), /must match/);
  assert.match(checkString(id, '-a'), /must match/);
  assert.match(checkString(id, 'a'.repeat(37)), /at most 36/);
  const name = { kind: 'string', pattern: '^[^\\u0000-\\u001f\\u007f]*$', minLength: null, maxLength: 3 };
  assert.equal(checkString(name, 'Ωßé'), null);
  assert.match(checkString(name, 'a\tb'), /must match/);
  assert.match(checkString(name, 'abcd'), /at most 3/);
});

test('rangeText writes the interval the document gives', () => {
  assert.equal(rangeText(fieldAt(doc, 'TwinConfig', '/heading/setpoint_deg')), '[-180, 180) deg');
  assert.equal(rangeText(fieldAt(doc, 'TwinConfig', '/sea/hs_m')), '(0, 14] m');
  assert.equal(rangeText(fieldAt(doc, 'Vsc', '/k_roll_rad_s2')), '> 0 rad/s^2');
  assert.equal(rangeText(fieldAt(doc, 'Vsc', '/k_p_n_s_per_rad')), '≥ 0 N s/rad');
  assert.equal(rangeText({ min: null, max: 5, maxExclusive: false, unit: '' }), '≤ 5');
  assert.equal(rangeText({ min: null, max: null, unit: 'm' }), '');
});

test('number inputs get the bounds, an integer step and the default as placeholder', () => {
  assert.deepEqual(numberInputAttributes(fieldAt(doc, 'TwinConfig', '/heading/setpoint_deg')),
    { type: 'number', step: 'any', min: '-180', max: '180', placeholder: '0' });
  assert.deepEqual(numberInputAttributes(fieldAt(doc, 'TwinConfig', '/sea/sea_state')),
    { type: 'number', step: '1', min: '0', max: '6', placeholder: '5' });
  assert.deepEqual(numberInputAttributes(fieldAt(doc, 'TwinConfig', '/sea/hs_m')),
    { type: 'number', step: 'any', min: '0', max: '14' });
});

test('form text becomes a request body holding only what was filled in', () => {
  const num = { kind: 'number' }, bool = { kind: 'boolean' }, str = { kind: 'string' };
  assert.equal(parseInput(num, ''), undefined);
  assert.equal(parseInput(num, '  '), undefined);
  assert.equal(parseInput(num, ' 2.5 '), 2.5);
  assert.equal(parseInput(bool, 'false'), false);
  assert.equal(parseInput(bool, 'true'), true);
  assert.equal(parseInput(str, ' x '), 'x');
  const body = {};
  setAt(body, '/sea/hs_m', 2);
  setAt(body, '/sea/t1_s', 7);
  setAt(body, '/controller/vsc/k_roll_rad_s2', 0.3);
  setAt(body, '/name', 'n');
  assert.deepEqual(body, { sea: { hs_m: 2, t1_s: 7 }, controller: { vsc: { k_roll_rad_s2: 0.3 } }, name: 'n' });
  assert.equal(getAt(body, '/controller/vsc/k_roll_rad_s2'), 0.3);
  assert.equal(getAt(body, '/controller/baseline/k_psi'), undefined);
  assert.equal(getAt(body, '/name/x'), undefined);
});

test('allowedChoices keeps the offered values the field allows', () => {
  const ts = fieldAt(doc, 'TwinConfig', '/time_scale');
  assert.deepEqual(allowedChoices(ts, [0.0001, 0.5, 1, 100, 200]), [0.5, 1, 100]);
  const horizon = { kind: 'number', min: 0, minExclusive: true, max: 3600, maxExclusive: false };
  assert.deepEqual(allowedChoices(horizon, [0, 120, 3600, 7200]), [120, 3600]);
});

test('queryField reads a query parameter of an operation', () => {
  const limit = queryField(doc, '/api/v1/twins', 'get', 'limit');
  assert.deepEqual([limit.kind, limit.min, limit.max, limit.default, limit.description], ['integer', 1, 500, 100, 'Page size. Range: [1, 500].']);
  assert.throws(() => queryField(doc, '/api/v1/twins', 'get', 'X-Twin-Id'), /no query parameter X-Twin-Id/);
  assert.throws(() => queryField(doc, '/api/v1/twins', 'post', 'limit'), /no query parameter limit on POST/);
  assert.throws(() => queryField(doc, '/nowhere', 'get', 'limit'), /no query parameter/);
});

// A measured twin's fields as the document may add them: a new enum (`source`), a string
// (`feed_from`), and objects only one source takes, marked by the extension or the sentence.
const measuredDoc = {
  openapi: '3.0.3',
  components: {
    schemas: {
      TwinConfig: {
        type: 'object',
        properties: {
          source: { type: 'string', enum: ['simulated', 'measured'], default: 'simulated', description: 'Where the state comes from.' },
          feed_from: { type: 'string', pattern: '^[a-z0-9][a-z0-9-]{0,35}$', maxLength: 36, description: 'Twin whose motion is the measurements. Only on a measured twin (422 on the other source).' },
          sensors: { $ref: '#/components/schemas/Sensors' },
          vessel: {
            type: 'object',
            properties: { scale: { type: 'object', 'x-shiptwin-source': 'simulated', properties: { roll_damping: { type: 'number', minimum: 0, exclusiveMinimum: true, default: 1 } } } },
          },
          name: { type: 'string', maxLength: 64 },
          both: { type: 'number', 'x-shiptwin-source': ['simulated', 'measured'] },
          odd: { type: 'number', 'x-shiptwin-source': [3] },
        },
      },
      Sensors: {
        type: 'object',
        'x-shiptwin-source': 'measured',
        properties: {
          phi_sigma_deg: { type: 'number', minimum: 0, exclusiveMinimum: true, default: 0.05, description: 'Roll sensor noise. Unit: deg.' },
          mode: { type: 'string', enum: ['gyro', 'inclinometer', 'fused'] },
        },
      },
    },
  },
};

test('sourcesOf reads the server\'s "Only on a … twin" sentence, the "… twins only." one and the extension', () => {
  assert.deepEqual(sourcesOf({ description: 'Roll noise. Unit: deg. Default: 0.05. Only on a measured twin (422 on the other source).' }), ['measured']);
  assert.deepEqual(sourcesOf({ description: 'Scale. Only on a simulated twin (422 on the other source). Changeable while running (x).' }), ['simulated']);
  assert.deepEqual(sourcesOf({ description: 'Only on an unusual twin.' }), ['unusual']);
  assert.equal(sourcesOf({ description: 'Works only on a measured twinkle.' }), null);
  assert.equal(summaryOf('Roll noise. Unit: deg. Only on a measured twin (422 on the other source).'), 'Roll noise.');
  assert.equal(summaryOf('Twin to follow. Only on a measured twin (422 on the other source).'), 'Twin to follow.');
  assert.deepEqual(sourcesOf({ 'x-shiptwin-source': 'measured' }), ['measured']);
  assert.deepEqual(sourcesOf({ 'x-shiptwin-source': ['simulated', 'measured'] }), ['simulated', 'measured']);
  assert.deepEqual(sourcesOf({ description: 'Noise. Measured twins only.' }), ['measured']);
  assert.deepEqual(sourcesOf({ description: 'Simulated twins only. Unit: 1.' }), ['simulated']);
  assert.equal(sourcesOf({ description: 'Works for measured twins only when fed' }), null, 'the sentence, not a phrase inside one');
  assert.equal(sourcesOf({ 'x-shiptwin-source': [] }), null);
  assert.equal(sourcesOf({ 'x-shiptwin-source': [3] }), null);
  assert.equal(sourcesOf({}), null);
  assert.equal(sourcesOf(undefined), null);
});

test('a new enum, a string and the fields of one source become fields with their sources', () => {
  const top = fieldsOf(measuredDoc, schemaAt(measuredDoc, 'TwinConfig'));
  const by = Object.fromEntries(top.map(f => [f.name, f]));
  assert.equal(by.source.kind, 'enum');
  assert.deepEqual(by.source.options, ['simulated', 'measured']);
  assert.equal(by.source.default, 'simulated');
  assert.equal(by.source.sources, null, 'the source itself is every twin\'s');
  assert.equal(by.feed_from.kind, 'string');
  assert.equal(by.feed_from.maxLength, 36);
  assert.deepEqual(by.feed_from.sources, ['measured']);
  assert.equal(by.name.sources, null);
  // an object marked through its component: its fields inherit the mark
  assert.deepEqual(by.sensors.sources, ['measured']);
  assert.deepEqual(by.sensors.fields.map(f => [f.pointer, f.kind, f.sources]),
    [['/sensors/phi_sigma_deg', 'number', ['measured']], ['/sensors/mode', 'enum', ['measured']]]);
  assert.deepEqual(by.sensors.fields[1].options, ['gyro', 'inclinometer', 'fused'], 'an enum the page has never seen');
  // a mark one level down
  assert.equal(by.vessel.sources, null);
  assert.deepEqual(by.vessel.fields[0].sources, ['simulated']);
  assert.deepEqual(by.vessel.fields[0].fields[0].sources, ['simulated']);
  // fieldAt finds the inherited mark too
  assert.deepEqual(fieldAt(measuredDoc, 'TwinConfig', '/sensors/phi_sigma_deg').sources, ['measured']);
  assert.deepEqual(fieldAt(measuredDoc, 'TwinConfig', '/vessel/scale/roll_damping').sources, ['simulated']);
  assert.equal(fieldAt(measuredDoc, 'TwinConfig', '/name').sources, null);
});

test('forSource: an unmarked field is every source\'s, a marked one only its own', () => {
  const f = p => fieldAt(measuredDoc, 'TwinConfig', p);
  for (const src of ['simulated', 'measured', 'replayed']) assert.equal(forSource(f('/name'), src), true, src);
  assert.equal(forSource(f('/feed_from'), 'measured'), true);
  assert.equal(forSource(f('/feed_from'), 'simulated'), false);
  assert.equal(forSource(f('/sensors/phi_sigma_deg'), 'simulated'), false);
  assert.equal(forSource(f('/vessel/scale/roll_damping'), 'simulated'), true);
  assert.equal(forSource(f('/vessel/scale/roll_damping'), 'measured'), false);
  assert.equal(forSource(f('/both'), 'measured'), true);
  assert.equal(forSource(f('/both'), 'simulated'), true);
  assert.equal(forSource(f('/odd'), 'measured'), true, 'a malformed mark is no mark');
});

// An array field (the polar's speeds_mps, headings_deg): its items' range, count and
// distinctness, and a list typed as text checked against them.
test('arrays: the items field, minItems / maxItems / uniqueItems, and a typed list', async () => {
  const { fieldOf, parseNumberList } = await import('../../../web_static/js/schema.js');
  const d = { components: { schemas: { Speed: { type: 'number', minimum: 3, maximum: 10, description: 'Unit: m/s.' } } } };
  const f = fieldOf(d, 'speeds_mps', { type: 'array', minItems: 1, maxItems: 3, uniqueItems: true, items: { $ref: '#/components/schemas/Speed' }, default: [3, 4] });
  assert.equal(f.kind, 'array');
  assert.deepEqual([f.minItems, f.maxItems, f.uniqueItems], [1, 3, true]);
  assert.deepEqual([f.items.kind, f.items.min, f.items.max, f.items.unit, f.items.pointer], ['number', 3, 10, 'm/s', '/speeds_mps/-']);
  assert.deepEqual(f.default, [3, 4]);
  assert.deepEqual(parseNumberList(f, ' 3, 5.5 7 '), { values: [3, 5.5, 7] });
  assert.deepEqual(parseNumberList(f, ''), { values: undefined });
  assert.equal(parseNumberList(f, '3, 11').error, '11: must be ≤ 10');
  assert.equal(parseNumberList(f, '3, x').error, 'x: a number is needed');
  assert.equal(parseNumberList(f, '3 4 5 6').error, 'at most 3 values');
  assert.equal(parseNumberList(f, '3 3').error, 'the values must be distinct');
  const open = fieldOf(d, 'h', { type: 'array', items: { type: 'number', minimum: 0, maximum: 360, exclusiveMaximum: true } });
  assert.equal(parseNumberList(open, '0 360').error, '360: must be < 360');
  assert.equal(fieldOf(d, 'x', { type: 'number' }).items, null);
});

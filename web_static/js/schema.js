// Reading the served OpenAPI 3.0 document (GET /api/v1/openapi.json): the dashboard's forms take
// their fields, ranges, defaults, units and descriptions from it, so a field the server adds or
// a range it changes reaches the page without a change here. Pure functions, no DOM (unit-tested
// under `node --test`, tests/web/unit/schema.test.mjs).
//
// What the document says and how it is read:
// - a component schema `#/components/schemas/<Name>` with `properties` (in the server's order);
// - numbers: `type` number / integer, `minimum` / `maximum`, and OpenAPI 3.0's boolean
//   `exclusiveMinimum` / `exclusiveMaximum` (true: the bound itself is not allowed);
// - `enum` (strings), `default`, `pattern`, `minLength` / `maxLength`;
// - the unit in the description's sentence "Unit: <unit>." (api/openapi.cpp writes it there);
// - the twin sources a field belongs to (a field only a measured or only a simulated twin takes):
//   the description's sentence "Only on a measured twin (422 on the other source)." (what
//   api/openapi.cpp writes), "Measured twins only." or the extension `x-shiptwin-source`
//   ("measured", or a list); a field inside an object takes the object's. A field without any
//   belongs to every source.

// The value at a local reference "#/a/b" (JSON Pointer, RFC 6901).
function lookup(doc, ref) {
  if (typeof ref !== 'string' || !ref.startsWith('#/')) throw new Error(`unsupported $ref ${ref}`);
  let node = doc;
  for (const raw of ref.slice(2).split('/')) {
    const key = raw.replace(/~1/g, '/').replace(/~0/g, '~');
    node = node !== null && typeof node === 'object' ? node[key] : undefined;
    if (node === undefined) throw new Error(`${ref}: not in the document`);
  }
  return node;
}

// A schema with its $ref chain followed.
export function resolve(doc, schema) {
  let s = schema;
  for (let hops = 0; s && typeof s === 'object' && typeof s.$ref === 'string'; hops++) {
    if (hops > 32) throw new Error(`$ref loop at ${s.$ref}`);
    s = lookup(doc, s.$ref);
  }
  return s;
}

// The schema of `pointer` ("/controller/vsc") inside component `name` ("TwinConfig").
export function schemaAt(doc, name, pointer = '') {
  const schemas = doc && doc.components && doc.components.schemas;
  if (!schemas || !schemas[name]) throw new Error(`the document has no schema ${name}`);
  let s = resolve(doc, schemas[name]);
  let at = name;
  for (const key of pointer.split('/').slice(1)) {
    at += `/${key}`;
    const props = s && s.properties;
    if (!props || !props[key]) throw new Error(`the document has no ${at}`);
    s = resolve(doc, props[key]);
  }
  return s;
}

// "Unit: m/s." in a description -> "m/s"; "" when it names none.
export function unitOf(description) {
  const m = /(?:^|\s)Unit: (.+?)\.(?=\s|$)/.exec(description || '');
  return m ? m[1] : '';
}

// The description without the sentences the document appends to it (unit, range, default,
// runtime route): the field's own words, for a label's tooltip.
export function summaryOf(description) {
  const d = description || '';
  const cut = d.search(/\s(?:Unit|Range|Default): |\sChangeable while running|\sOnly on an? \w+ twin/);
  return (cut < 0 ? d : d.slice(0, cut)).trim();
}

// The sources a schema is marked for (["measured"]), or null when it is not marked.
export function sourcesOf(schema) {
  const s = schema || {};
  const x = s['x-shiptwin-source'];
  if (typeof x === 'string' && x) return [x];
  if (Array.isArray(x) && x.length && x.every(v => typeof v === 'string')) return x.slice();
  const d = s.description || '';
  const m = /(?:^|\s)Only on an? (\w+) twin(?=[\s.(]|$)/.exec(d) || /(?:^|\s)(\w+) twins only\.(?=\s|$)/.exec(d);
  return m ? [m[1].toLowerCase()] : null;
}

// Whether a field is one a twin of `source` takes (unmarked fields: every source).
export function forSource(field, source) {
  return !field.sources || field.sources.includes(source);
}

function kindOf(s) {
  if (Array.isArray(s.enum)) return 'enum';
  if (s.type === 'object' || s.properties) return 'object';
  if (['number', 'integer', 'boolean', 'string', 'array'].includes(s.type)) return s.type;
  return 'unknown';
}

// One property as a form field:
// {name, pointer, kind, min, max, minExclusive, maxExclusive, default, unit, description,
//  summary, options (enum), pattern, minLength, maxLength, nullable, fields (objects),
//  items, minItems, maxItems, uniqueItems (arrays: items is the field of one element, its
//  pointer the array's with "/-")} (bounds absent -> null).
export function fieldOf(doc, name, schema, pointer = `/${name}`, inherited = null) {
  const s = resolve(doc, schema) || {};
  // a property's own schema may carry the mark beside a $ref
  const sources = sourcesOf(schema && schema.$ref ? { ...s, ...schema } : s) || inherited;
  const kind = kindOf(s);
  const numeric = kind === 'number' || kind === 'integer';
  const f = {
    name,
    pointer,
    kind,
    min: numeric && Number.isFinite(s.minimum) ? s.minimum : null,
    max: numeric && Number.isFinite(s.maximum) ? s.maximum : null,
    minExclusive: numeric && s.exclusiveMinimum === true,
    maxExclusive: numeric && s.exclusiveMaximum === true,
    default: s.default,
    description: s.description || '',
    summary: summaryOf(s.description),
    unit: unitOf(s.description),
    options: kind === 'enum' ? s.enum.slice() : null,
    pattern: typeof s.pattern === 'string' ? s.pattern : null,
    minLength: Number.isInteger(s.minLength) ? s.minLength : null,
    maxLength: Number.isInteger(s.maxLength) ? s.maxLength : null,
    nullable: s.nullable === true,
    sources,
    fields: null,
    items: null,
    minItems: kind === 'array' && Number.isInteger(s.minItems) ? s.minItems : null,
    maxItems: kind === 'array' && Number.isInteger(s.maxItems) ? s.maxItems : null,
    uniqueItems: kind === 'array' && s.uniqueItems === true,
  };
  if (kind === 'object') f.fields = fieldsOf(doc, s, pointer, sources);
  if (kind === 'array' && s.items && typeof s.items === 'object') f.items = fieldOf(doc, name, s.items, `${pointer}/-`, sources);
  return f;
}

// The properties of an object schema as fields, in the document's order.
export function fieldsOf(doc, objectSchema, pointer = '', inherited = null) {
  const s = resolve(doc, objectSchema) || {};
  return Object.entries(s.properties || {}).map(([k, v]) => fieldOf(doc, k, v, `${pointer}/${k}`, inherited));
}

// The field of `pointer` inside component `name`.
export function fieldAt(doc, name, pointer) {
  const keys = pointer.split('/').slice(1);
  let inherited = null;
  for (let i = 1; i < keys.length; i++) {
    inherited = sourcesOf(schemaAt(doc, name, `/${keys.slice(0, i).join('/')}`)) || inherited;
  }
  return fieldOf(doc, keys[keys.length - 1], schemaAt(doc, name, pointer), pointer, inherited);
}

// The query parameter `name` of the operation `method` ("get") on `path` ("/api/v1/twins") as a
// field (its range is the one the server checks, api/routes.cpp).
export function queryField(doc, path, method, name) {
  const op = doc.paths && doc.paths[path] && doc.paths[path][method];
  const p = op && (op.parameters || []).map(x => resolve(doc, x)).find(x => x.in === 'query' && x.name === name);
  if (!p) throw new Error(`the document has no query parameter ${name} on ${method.toUpperCase()} ${path}`);
  return { ...fieldOf(doc, name, p.schema, `/query/${name}`), description: p.description || '' };
}

// Why `value` is not allowed by `field` (a message), or null when it is. Numbers only: the
// other kinds come from controls (select, checkbox) that cannot hold a wrong value.
export function checkNumber(field, value) {
  if (typeof value !== 'number' || !Number.isFinite(value)) return 'a number is needed';
  if (field.kind === 'integer' && !Number.isInteger(value)) return 'a whole number is needed';
  if (field.min !== null && (field.minExclusive ? value <= field.min : value < field.min)) {
    return `must be ${field.minExclusive ? '>' : '≥'} ${field.min}`;
  }
  if (field.max !== null && (field.maxExclusive ? value >= field.max : value > field.max)) {
    return `must be ${field.maxExclusive ? '<' : '≤'} ${field.max}`;
  }
  return null;
}

// Why a string is not allowed by `field` (its pattern, an ECMA-262 regular expression matched
// against the whole string, and its length in code points), or null.
export function checkString(field, text) {
  const n = [...text].length;
  if (field.minLength !== null && n < field.minLength) return `at least ${field.minLength} characters`;
  if (field.maxLength !== null && n > field.maxLength) return `at most ${field.maxLength} characters`;
  if (field.pattern && !new RegExp(`^(?:${field.pattern})$`, 'u').test(text)) return `must match ${field.pattern}`;
  return null;
}

// A list typed as text ("0, 45, 90" or "3 5 7") for an array field of numbers -> {values} or
// {error}: each element checked against the items' field, the count against minItems /
// maxItems, and distinct values when the document says uniqueItems. Empty text -> {values:
// undefined} (the server's default applies).
export function parseNumberList(field, text) {
  const t = String(text ?? '').trim();
  if (t === '') return { values: undefined };
  const parts = t.split(/[\s,;]+/).filter(Boolean);
  const values = [];
  for (const p of parts) {
    const v = Number(p);
    const why = field.items ? checkNumber(field.items, v) : (Number.isFinite(v) ? null : 'a number is needed');
    if (why) return { error: `${p}: ${why}` };
    values.push(v);
  }
  if (field.minItems !== null && values.length < field.minItems) return { error: `at least ${field.minItems} values` };
  if (field.maxItems !== null && values.length > field.maxItems) return { error: `at most ${field.maxItems} values` };
  if (field.uniqueItems && new Set(values).size !== values.length) return { error: 'the values must be distinct' };
  return { values };
}

// "(0, 14] m", "[−180, 180) deg", "≥ 0", "" — the range as the page shows it.
export function rangeText(field) {
  const unit = field.unit ? ` ${field.unit}` : '';
  if (field.min !== null && field.max !== null) {
    return `${field.minExclusive ? '(' : '['}${field.min}, ${field.max}${field.maxExclusive ? ')' : ']'}${unit}`;
  }
  if (field.min !== null) return `${field.minExclusive ? '>' : '≥'} ${field.min}${unit}`;
  if (field.max !== null) return `${field.maxExclusive ? '<' : '≤'} ${field.max}${unit}`;
  return '';
}

// Attributes of an <input type="number"> for a numeric field. HTML's min/max are inclusive: an
// exclusive bound is set as the attribute too (the slider and the spinner stop there) and
// checkNumber refuses the bound itself.
export function numberInputAttributes(field) {
  const a = { type: 'number', step: field.kind === 'integer' ? '1' : 'any' };
  if (field.min !== null) a.min = String(field.min);
  if (field.max !== null) a.max = String(field.max);
  if (field.default !== undefined && field.default !== null) a.placeholder = String(field.default);
  return a;
}

// A form's text -> the value to send for `field`: undefined when left empty (the server's
// default applies), else a number / boolean / string by the field's kind.
export function parseInput(field, text) {
  const t = String(text ?? '').trim();
  if (t === '') return undefined;
  if (field.kind === 'number' || field.kind === 'integer') return Number(t);
  if (field.kind === 'boolean') return t === 'true';
  return t;
}

// Sets `value` at `pointer` ("/sea/hs_m") in `body`, making the objects on the way.
export function setAt(body, pointer, value) {
  const keys = pointer.split('/').slice(1);
  let o = body;
  for (const k of keys.slice(0, -1)) {
    if (!o[k] || typeof o[k] !== 'object') o[k] = {};
    o = o[k];
  }
  o[keys[keys.length - 1]] = value;
  return body;
}

// The value at `pointer` in `obj`, or undefined.
export function getAt(obj, pointer) {
  let o = obj;
  for (const k of pointer.split('/').slice(1)) {
    if (o === null || typeof o !== 'object') return undefined;
    o = o[k];
  }
  return o;
}

// Options of a choice the page offers (time scales, forecast horizons) that the field allows.
export function allowedChoices(field, values) {
  return values.filter(v => checkNumber(field, v) === null);
}

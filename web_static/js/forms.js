// Form controls made from the fields of the OpenAPI document (js/schema.js): the range, unit,
// default and description of each input come from the server, so a field it adds appears in
// the forms and a range it changes is the one the browser checks.
//
// Every control made here carries data-pointer (the field's JSON Pointer in its component) and
// remembers its field, so a form is read back with readFields() into a request body holding
// only what the user filled in (the rest takes the server's defaults).

import { checkNumber, checkString, forSource, numberInputAttributes, parseInput, rangeText, setAt } from './schema.js';

const fieldOfControl = new WeakMap();

// The tooltip of a field's control: its description as the document gives it.
function titleOf(field) {
  return field.description || field.name;
}

// "lambda_roll_per_s [1/s]": the wire name (what the API calls it) and the unit.
export function labelText(field) {
  return `${field.name}${field.unit ? ` [${field.unit}]` : ''}`;
}

// Re-checks a numeric control against its field (exclusive bounds are not HTML's) and answers
// whether it is valid; the browser's validationMessage then says why not.
export function validate(input) {
  const field = fieldOfControl.get(input);
  const t = input.value.trim();
  if (field && (field.kind === 'number' || field.kind === 'integer') && input.type !== 'range') {
    input.setCustomValidity(t === '' ? '' : checkNumber(field, Number(t)) || '');
  } else if (field && field.kind === 'string') {
    input.setCustomValidity(t === '' ? '' : checkString(field, t) || '');
  }
  return input.checkValidity();
}

// Gives an existing <input type="number"> or <input type="range"> the range of `field`
// (min / max; a number input also its step: whole numbers for integers) and its description.
export function applyNumberField(input, field) {
  const a = numberInputAttributes(field);
  for (const k of ['min', 'max']) {
    if (a[k] !== undefined) input.setAttribute(k, a[k]);
    else input.removeAttribute(k);
  }
  if (input.type === 'number') input.step = a.step;
  const range = rangeText(field);
  input.title = `${titleOf(field)}${range && !field.description.includes('Range:') ? ` Range: ${range}.` : ''}`;
  input.dataset.pointer = field.pointer;
  fieldOfControl.set(input, field);
  if (input.type === 'number') input.addEventListener('input', () => validate(input));
  return input;
}

// Fills a <select> with the values of an enum field; `labels` maps a value to the text shown
// (the value itself when it has none); `blank` adds a first option '' ("the server's default").
export function fillEnumSelect(select, field, { labels = {}, blank = null } = {}) {
  select.textContent = '';
  if (blank !== null) select.append(new Option(blank, ''));
  for (const v of field.options) select.append(new Option(labels[v] || v, v));
  select.title = titleOf(field);
  select.dataset.pointer = field.pointer;
  fieldOfControl.set(select, field);
  return select;
}

function defaultText(field) {
  return field.default === undefined || field.default === null ? '' : String(field.default);
}

// One control for a leaf field: number / integer -> number input, enum and boolean -> select
// (with a "default" first option), string -> text input with the field's pattern and length.
// Returns null for kinds a form cannot hold (arrays, free-form objects).
export function controlFor(field, id) {
  let el;
  if (field.kind === 'number' || field.kind === 'integer') {
    el = document.createElement('input');
    el.type = 'number';
    applyNumberField(el, field);
    el.placeholder = defaultText(field);
  } else if (field.kind === 'enum') {
    el = fillEnumSelect(document.createElement('select'), field,
      { blank: `(default${field.default !== undefined ? `: ${field.default}` : ''})` });
  } else if (field.kind === 'boolean') {
    el = fillEnumSelect(document.createElement('select'), { ...field, options: ['true', 'false'] },
      { blank: `(default${field.default !== undefined ? `: ${field.default}` : ''})` });
    fieldOfControl.set(el, field);
  } else if (field.kind === 'string') {
    el = document.createElement('input');
    el.type = 'text';
    el.spellcheck = false;
    if (field.maxLength !== null) el.maxLength = field.maxLength;
    el.placeholder = defaultText(field);
    el.addEventListener('input', () => validate(el));
    el.title = titleOf(field);
    el.dataset.pointer = field.pointer;
    fieldOfControl.set(el, field);
  } else {
    return null;
  }
  el.id = id;
  return el;
}

// Builds labelled controls for `fields` into `box` (a grid of label / control pairs); an object
// field becomes a collapsed <details> holding its own fields. `special(field, id)` may return a
// control of its own for a field (e.g. a preset list); `idPrefix` makes the ids unique.
// Returns the controls made.
export function buildFields(box, fields, { idPrefix, special = () => null, onInput = null } = {}) {
  const made = [];
  for (const field of fields) {
    const id = `${idPrefix}${field.pointer.replace(/\//g, '-')}`;
    if (field.kind === 'object') {
      if (!field.fields || !field.fields.length) continue;
      const d = document.createElement('details');
      d.className = 'field-group';
      if (field.sources) d.dataset.sources = field.sources.join(' ');
      const s = document.createElement('summary');
      s.textContent = field.name;
      s.title = titleOf(field);
      const inner = document.createElement('div');
      inner.className = box.className;
      d.append(s, inner);
      box.append(d);
      made.push(...buildFields(inner, field.fields, { idPrefix, special, onInput }));
      continue;
    }
    const el = special(field, id) || controlFor(field, id);
    if (!el) continue;
    el.id = id;
    if (!fieldOfControl.has(el)) fieldOfControl.set(el, field);
    el.dataset.pointer = field.pointer;
    const l = document.createElement('label');
    l.htmlFor = id;
    l.textContent = labelText(field);
    l.title = titleOf(field);
    if (field.sources) { l.dataset.sources = field.sources.join(' '); el.dataset.sources = l.dataset.sources; }
    if (onInput) el.addEventListener(el.tagName === 'SELECT' ? 'change' : 'input', () => onInput(el, field));
    box.append(l, el);
    made.push(el);
  }
  return made;
}

// The field a control was made for.
export function fieldOf(el) { return fieldOfControl.get(el) || null; }

// A request body from controls made by buildFields / applyNumberField: each control with a
// value sets its field (the pointer less `strip`, e.g. "/controller" for a controller body).
export function readFields(controls, { strip = '' } = {}) {
  const body = {};
  for (const el of controls) {
    const field = fieldOfControl.get(el);
    if (!field || el.disabled) continue;
    const v = parseInput(field, el.value);
    if (v === undefined) continue;
    const pointer = strip && el.dataset.pointer.startsWith(strip) ? el.dataset.pointer.slice(strip.length) : el.dataset.pointer;
    setAt(body, pointer, v);
  }
  return body;
}

// Shows the controls of fields a twin of `source` takes and hides (and disables, so readFields
// leaves them out) those the document marks for another source (schema.js sourcesOf).
export function showSource(box, controls, source) {
  for (const el of box.querySelectorAll('[data-sources]')) {
    el.classList.toggle('hidden', !el.dataset.sources.split(' ').includes(source));
  }
  for (const el of controls) {
    const field = fieldOfControl.get(el);
    if (field) el.disabled = !forSource(field, source);
  }
}

// The first control that does not hold a valid value, with the browser's message, or null.
export function firstInvalid(controls) {
  for (const el of controls) {
    if (el.disabled) continue;
    if (!validate(el)) return { el, message: el.validationMessage };
  }
  return null;
}

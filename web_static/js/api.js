// REST client for the public API (/api/v1, docs/api.md). Every request goes through here so the
// optional access key is attached in one place (Authorization: Bearer), and failures come back as
// ApiError carrying the RFC 9457 problem body (title, detail, errors[{pointer, detail}]).

export const API = '/api/v1';
const KEY_STORAGE = 'shiptwin.apiKey';

export class ApiError extends Error {
  // problem: the RFC 9457 body (docs/api.md "Conventions": type, title, status, detail,
  // errors?), or null when the answer was none (network error, a proxy's page).
  constructor(status, problem, fallback) {
    const p = problem && typeof problem === 'object' ? problem : null;
    super(p ? p.detail : fallback);
    this.status = status;
    this.problem = p;
  }
  // A one-paragraph explanation naming every bad field, for a message line in the UI.
  describe() {
    const p = this.problem;
    if (!p) return this.message;
    if (p.errors && p.errors.length) return `${p.title}\n${p.errors.map(e => `${e.pointer}: ${e.detail}`).join('\n')}`;
    return `${p.title}: ${p.detail}`;
  }
}

let accessKey = null;
try { accessKey = sessionStorage.getItem(KEY_STORAGE); } catch { accessKey = null; }
const authListeners = new Set();

export function getKey() { return accessKey; }
export function setKey(key) {
  accessKey = key ? String(key) : null;
  try {
    if (accessKey) sessionStorage.setItem(KEY_STORAGE, accessKey);
    else sessionStorage.removeItem(KEY_STORAGE);
  } catch { /* storage may be disabled: keep the key in memory only */ }
}
// Called with the status when the server answers 401/403 (a key is needed or wrong).
export function onAuthProblem(fn) { authListeners.add(fn); }

export async function request(method, path, body, { contentType = 'application/json', headers = {}, accept } = {}) {
  const h = { ...headers };
  if (accept) h.Accept = accept;
  if (accessKey) h.Authorization = `Bearer ${accessKey}`;
  const init = { method, headers: h, cache: 'no-store' };
  if (body !== undefined) {
    h['Content-Type'] = contentType;
    init.body = JSON.stringify(body);
  }
  let res;
  try {
    res = await fetch(path.startsWith('/') ? path : `${API}/${path}`, init);
  } catch (e) {
    throw new ApiError(0, null, `network error (${e.message || e})`);
  }
  if (res.status === 401 || res.status === 403) authListeners.forEach(fn => fn(res.status));
  const type = res.headers.get('Content-Type') || '';
  let data = null;
  if (res.status !== 204) {
    const text = await res.text();
    if (type.includes('json') && text) {
      try { data = JSON.parse(text); } catch { data = null; }
    } else {
      data = text;
    }
  }
  if (!res.ok) throw new ApiError(res.status, data, `${method} ${path}: HTTP ${res.status}`);
  return { status: res.status, data, headers: res.headers };
}

const enc = encodeURIComponent;
export const api = {
  listTwins: (limit, cursor) => request('GET', `${API}/twins?limit=${limit}${cursor ? '&cursor=' + enc(cursor) : ''}`),
  getTwin: id => request('GET', `${API}/twins/${enc(id)}`),
  createTwin: (config, id) => request('POST', `${API}/twins`, config, { headers: id ? { 'X-Twin-Id': id } : {} }),
  deleteTwin: id => request('DELETE', `${API}/twins/${enc(id)}`),
  patchTwin: (id, patch) => request('PATCH', `${API}/twins/${enc(id)}`, patch, { contentType: 'application/merge-patch+json' }),
  setHeading: (id, deg) => request('PUT', `${API}/twins/${enc(id)}/heading`, { setpoint_deg: deg }),
  setSea: (id, sea) => request('PUT', `${API}/twins/${enc(id)}/sea-state`, sea),
  setController: (id, ctrl) => request('PUT', `${API}/twins/${enc(id)}/controller`, ctrl),
  action: (id, what) => request('POST', `${API}/twins/${enc(id)}/${what}`),   // pause | resume | reset
  fork: (id, changes) => request('POST', `${API}/twins/${enc(id)}/fork`, changes || {}),
  forecast: (id, body) => request('POST', `${API}/twins/${enc(id)}/forecast`, body),
  telemetry: (id, lastS, pageSize) => telemetryPages(id, lastS, pageSize),
  events: id => request('GET', `${API}/twins/${enc(id)}/events`),
  version: () => request('GET', `${API}/version`),
  openapi: () => request('GET', `${API}/openapi.json`),
  seaStates: () => request('GET', `${API}/sea-states`),
};

// The telemetry history of the last `lastS` seconds: the server answers pages of at most `limit`
// frames (pageSize: the largest the document allows) and a `next_cursor` to continue after the
// last one; the pages are joined (at most kMaxTelemetryPages of them, newest frames last).
const kMaxTelemetryPages = 40;
async function telemetryPages(id, lastS, pageSize) {
  const base = `${API}/twins/${enc(id)}/telemetry?limit=${pageSize}`;
  const first = await request('GET', `${base}&last_s=${lastS}`, undefined, { accept: 'application/json' });
  const data = first.data;
  let cursor = data.next_cursor;
  for (let page = 1; cursor && page < kMaxTelemetryPages; page++) {
    const next = await request('GET', `${base}&cursor=${enc(cursor)}`, undefined, { accept: 'application/json' });
    data.items = data.items.concat(next.data.items);
    cursor = next.data.next_cursor;
  }
  data.next_cursor = cursor;
  return first;
}

// ws:// or wss:// URL for a stream path; the key travels as ?access_token= (browsers cannot set
// headers on a WebSocket upgrade; docs/api.md "Security").
export function wsUrl(path) {
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  const q = accessKey ? `${path.includes('?') ? '&' : '?'}access_token=${enc(accessKey)}` : '';
  return `${proto}//${location.host}${path}${q}`;
}

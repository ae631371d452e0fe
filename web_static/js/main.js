// shiptwin dashboard: wires the fleet list, the watched twin (charts, instruments, read-outs),
// the controls, the forecast and the connection badge together. Talks only to the public API
// (docs/api.md). No framework; charts by uPlot (vendor/, assembled by the web_static target).
// The forms are built from the server's OpenAPI document and sea-state presets (js/contract.js),
// read before anything else.

import { api, getKey, setKey, onAuthProblem } from './api.js';
import { Charts } from './charts.js';
import { Instruments } from './instruments.js';
import { Fleet } from './fleet.js';
import { Watch } from './watch.js';
import { Controls } from './controls.js';
import { Forecast } from './forecast.js';
import { Polar } from './polar.js';
import { ConnectPanel } from './interop.js';
import { ContractLoader } from './contract.js';
import { $, say, setText } from './format.js';
import { canFollow } from './measured.js';

const app = {
  sockets: { fleet: { state: 'idle' }, watch: { state: 'idle' } },
  restDown: null,
  contract: null,
  contractWait: null,
  watchedId: () => app.watch.id,
};

async function boot() {
  const figures = {};
  for (const n of ['roll', 'yaw', 'rudder', 'fin', 'eta']) figures[n] = $(`chart-${n}`);
  app.charts = new Charts(figures);
  app.instruments = new Instruments();
  setupKey();
  setInterval(renderConnection, 500);
  renderConnection();

  // 1. the contract (the forms need it): retried until the server answers
  app.contractLoader = new ContractLoader(st => { app.contractWait = { ...st, since: Date.now() }; renderConnection(); });
  app.contract = await app.contractLoader.load();
  app.contractWait = null;

  // 2. everything else
  const configNames = app.contract.configFields().map(f => f.name);
  app.canFollow = canFollow(configNames, configNames.includes('source') ? app.contract.config('/source') : null);
  app.watch = new Watch(app, app.charts, app.instruments);
  app.controls = new Controls(app);
  app.forecast = new Forecast(app);
  app.polar = new Polar(app);
  app.onJobMessage = m => app.polar.onJobMessage(m);
  app.connect = new ConnectPanel(app.contract);

  app.onSocketState = (name, st) => { app.sockets[name] = { ...st, since: Date.now() }; renderConnection(); };
  app.onRestOk = () => { if (app.restDown) { app.restDown = null; renderConnection(); } };
  app.onRestError = e => {
    if (e && e.status === 0) { app.restDown = e.message; renderConnection(); }
    else if (e) app.note(e.describe ? e.describe() : String(e));
  };
  app.note = text => say($('controls-msg'), text);
  app.onViewChanged = view => { app.controls.sync(view); app.polar.sync(view); app.fleet.markWatched(); };
  app.onWatchLost = (id, reason) => { if (app.watch.id === id) app.unwatch(reason); app.fleet.refresh(); };
  app.watchTwin = id => {
    if (!id || app.watch.id === id) return;
    history.replaceState(null, '', `#twin=${encodeURIComponent(id)}`);
    app.watch.start(id);
    app.polar.sync({ id });   // at once: the last twin's polar is not this one's
    app.connect.setTwin(id);
    app.fleet.markWatched();
  };
  app.unwatch = reason => {
    app.watch.stop();
    app.charts.attach(null);
    app.instruments.clear();
    app.controls.sync(null);
    app.forecast.sync(null);
    app.polar.sync(null);
    app.connect.setTwin(null);
    setText($('w-name'), 'No twin selected');
    setText($('w-status'), '—');
    $('w-status').className = 'badge';
    setText($('w-id'), '');
    setText($('w-sea'), reason || '');
    setText($('w-t'), '—');
    for (const id of ['r-rsr', 'r-rsr-rate', 'r-rms', 'r-max', 'r-ratelim', 'r-rt']) setText($(id), '—');
    setText($('rsr-now'), '');
    for (const b of ['b-pause', 'b-resume', 'b-reset', 'b-fork', 'b-delete', 'b-follow']) $(b).disabled = true;
    history.replaceState(null, '', location.pathname);
    if (app.fleet) app.fleet.markWatched();
  };

  // The fleet calls app.watch(id) to pick a twin; keep the Watch object reachable as well.
  const fleetApp = Object.create(app);
  fleetApp.watch = id => app.watchTwin(id);
  app.fleet = new Fleet(fleetApp);

  for (const b of $('window-seg').querySelectorAll('button')) {
    b.addEventListener('click', () => {
      for (const o of $('window-seg').querySelectorAll('button')) o.classList.toggle('on', o === b);
      app.watch.setWindow(Number(b.dataset.window));
    });
  }

  api.version().then(({ data }) => {
    const build = `${data.build.type}, gcc ${data.build.compiler}`;
    setText($('version'), `${data.version} · ${build} · schema ${data.schema_version}`);
  }).catch(() => {});

  // First view: the twin named in the URL, else the first twin of the fleet (the demo twin).
  app.fleet.refresh().then(() => {
    const m = /twin=([^&]+)/.exec(location.hash);
    const wanted = m ? decodeURIComponent(m[1]) : null;
    if (wanted && app.fleet.twins.has(wanted)) app.watchTwin(wanted);
    else if (!app.watch.id && app.fleet.twins.size) {
      const first = app.fleet.body.querySelector('tr');
      app.watchTwin(first ? first.dataset.twin : [...app.fleet.twins.keys()][0]);
    }
  });

  // Test and debugging hook (read-only views of what the page shows).
  window.shiptwin = Object.freeze({
    chartData: name => app.charts.data(name),
    chartSeries: name => app.charts.seriesOf(name),
    watchedId: () => app.watch.id,
    connection: () => $('conn-text').textContent,
    polar: () => app.polar.snapshot(),
  });
}

function renderConnection() {
  const el = $('conn'), text = $('conn-text');
  const f = app.sockets.fleet, w = app.sockets.watch;
  let cls = 'conn-live', msg;
  const waiting = [f, w].find(s => s.state === 'waiting');
  const cw = app.contractWait;
  if (!app.contract) {
    const down = cw !== null && cw !== undefined && cw.error.status === 0;
    cls = down ? 'conn-down' : 'conn-connecting';
    if (!cw) msg = 'Reading the API description…';
    else msg = `${down ? 'Server unreachable' : `Cannot read the API description (${cw.error.describe ? cw.error.describe() : cw.error.message})`} — retrying in ${retryIn(cw)} (attempt ${cw.attempt})`;
  } else if (app.restDown && waiting) {
    cls = 'conn-down';
    msg = `Server unreachable — retrying in ${retryIn(waiting)} (attempt ${waiting.attempt})`;
  } else if (waiting) {
    cls = 'conn-connecting';
    msg = `Reconnecting in ${retryIn(waiting)} (attempt ${waiting.attempt})${waiting.code ? ` · closed ${waiting.code}` : ''}`;
  } else if (f.state === 'connecting' || w.state === 'connecting') {
    cls = 'conn-connecting';
    msg = 'Connecting…';
  } else if (app.restDown) {
    cls = 'conn-down';
    msg = 'Server unreachable';
  } else if (f.state === 'open') {
    const fps = app.watch && app.watch.id && w.state === 'open' ? app.watch.framesPerSecond() : null;
    msg = fps !== null ? `Live · ${fps.toFixed(0)} frames/s` : 'Live';
    if (app.watch && app.watch.reconnects > 1 && w.state === 'open') msg += ' · resumed';
  } else {
    cls = 'conn-connecting';
    msg = 'Starting…';
  }
  el.className = `conn ${cls}`;
  setText(text, msg);
}

function retryIn(st) {
  const ms = Math.max(0, (st.retryInMs || 0) - (Date.now() - (st.since || Date.now())));
  return `${Math.ceil(ms / 1000)} s`;
}

function setupKey() {
  const details = $('access'), input = $('key-input'), msg = $('key-msg');
  if (getKey()) { input.value = getKey(); msg.textContent = 'A key is set for this tab.'; }
  onAuthProblem(status => {
    details.classList.add('needed');
    details.open = true;
    msg.textContent = status === 401 ? 'This server requires an API key.' : 'The key was refused (no permission for this action).';
  });
  $('key-form').addEventListener('submit', ev => {
    ev.preventDefault();
    setKey(input.value.trim());
    msg.textContent = getKey() ? 'Key set; reconnecting.' : 'No key.';
    details.classList.remove('needed');
    reconnectAll();
  });
  $('key-clear').addEventListener('click', () => {
    setKey(null);
    input.value = '';
    msg.textContent = 'Key forgotten.';
    reconnectAll();
  });
}

function reconnectAll() {
  if (!app.contract) { app.contractLoader.retryNow(); return; }
  app.fleet.socket.reconnectNow();
  if (app.watch.socket) app.watch.socket.reconnectNow();
  app.fleet.refresh();
}

if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', boot);
else boot();
